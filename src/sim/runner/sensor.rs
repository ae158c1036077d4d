//! The sensor model, the one place where what the control law sees of the
//! plant is made: per state field a latency, a constant bias and white
//! Gaussian noise, on a seeded ChaCha8 (Box–Muller), so a run is
//! reproducible bit for bit. The log records both the true and the
//! measured state (log schema 1.2, `/plant/measured`).
//!
//! # Model
//!
//! For a state field `x` with latency `L`, bias `b` and noise `σ`, the
//! measurement of frame `k` (time `t = k dt`) is
//!
//!   `x_meas[k] = x(t − L) + b + σ z_k`,  `z_k ~ N(0, 1)` independent,
//!
//! where `x(t − L)` interpolates the true state linearly between the two
//! frames around `t − L` (a latency of a whole number of frames is a pure
//! frame shift). Before the run has that much history the oldest frame
//! (the initial state) stands in. The draws are made in the channels'
//! order, one per channel with `σ > 0`, every frame including the final
//! record. `σ` is the standard deviation of one sample at the frame rate:
//! the datasheets below give the RMS noise over the sensor's own filter
//! bandwidth, which is what a flight computer reading it once a frame gets.
//!
//! # Bases
//!
//! [`SensorBase::Imu`] is the IMU-class default (the table; the aircraft
//! README has the same with the reasoning), the base of a `realistic`
//! JSBSim plant. [`SensorBase::None`] has no channel: the measured state is
//! the true state, the base of the `ideal` profile and of linear plants
//! (the paper's behaviour). A scenario's `[noise]` section
//! ([`NoiseSpec`]) overrides the base per state: `std`, `bias`,
//! `latency_s` replace the base's value for that state (the other two
//! stay), and `model` chooses the base. Base channels whose state the
//! plant does not have are skipped; an override's state must exist.
//!
//! | states | σ | bias | latency | source |
//! |---|---|---|---|---|
//! | `p q r` | 0.05 deg/s | 0.1 deg/s | 2.8 ms | σ: InvenSense MPU-6000 product specification PS-MPU-6000A-00 rev. 3.4, §6.1, total RMS noise at DLPF_CFG = 2 (98 Hz); latency: its register map RM-MPU-6000A-00 rev. 4.2, register 26, gyro delay at DLPF_CFG = 2; bias: estimate, the residual of a power-on zero-rate calibration (the datasheet's ±20 deg/s is the uncalibrated tolerance) |
//! | `phi theta psi` | 0.1 deg | 0.2 deg | 2.8 ms | estimate: an attitude filter on the same IMU, levelled by its accelerometers; latency of its gyro samples |
//! | `u v w vt` | 0.05 m/s | 0 | 2.8 ms | σ: u-blox M8 GNSS module data sheets, velocity accuracy 0.05 m/s; bias 0 (Doppler velocity has none); latency: estimate, a GNSS-aided INS propagates the velocity with the IMU between fixes, so its output lags by the IMU's latency |
//! | `a1 b1` and the rest | — | — | — | no sensor: the flapping is not measured on this aircraft class; the state feedback gets the true value (an observer's error is not modelled) |

use super::lockstep::RunError;
use super::setup::bind;
use crate::sim::fields::parse_field;
use crate::units::{Dimension, Quantity};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::VecDeque;
use std::fmt;
use std::str::FromStr;
use thiserror::Error;

/// The longest latency a channel takes, s: a sensor a second late is not a
/// feedback sensor, and the history kept grows with it.
pub const MAX_LATENCY_S: f64 = 1.0;

/// The IMU-class latency, s: the MPU-6000's gyro delay at DLPF_CFG = 2
/// (register map RM-MPU-6000A-00 rev. 4.2, register 26).
pub const IMU_LATENCY_S: f64 = 2.8e-3;

/// The seed of a sensor model that no `[noise].seed` sets.
pub const DEFAULT_SEED: u64 = 1;

/// The sensor model a run starts from, before `[noise]` overrides it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SensorBase {
    /// No sensor error: the law sees the true state.
    None,
    /// The IMU-class defaults of the module doc's table.
    Imu,
}

impl SensorBase {
    pub fn as_str(self) -> &'static str {
        match self {
            SensorBase::None => "none",
            SensorBase::Imu => "imu",
        }
    }

    /// The base's channels, in the module doc's table order.
    fn channels(self) -> Vec<SensorChannel> {
        let deg = std::f64::consts::PI / 180.0;
        let q = |value_si, dimension| {
            Some(Quantity {
                value_si,
                dimension,
            })
        };
        let channel = |state: &str, std_si: f64, bias_si: f64, dimension| SensorChannel {
            state: state.to_string(),
            std: q(std_si, dimension),
            bias: q(bias_si, dimension),
            latency_s: IMU_LATENCY_S,
            required: false,
        };
        match self {
            SensorBase::None => vec![],
            SensorBase::Imu => {
                let rate = ["p", "q", "r"]
                    .map(|s| channel(s, 0.05 * deg, 0.1 * deg, Dimension::AngularRate));
                let angle = ["phi", "theta", "psi"]
                    .map(|s| channel(s, 0.1 * deg, 0.2 * deg, Dimension::Angle));
                let speed = ["u", "v", "w", "vt"].map(|s| channel(s, 0.05, 0.0, Dimension::Speed));
                rate.into_iter().chain(angle).chain(speed).collect()
            }
        }
    }
}

impl fmt::Display for SensorBase {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("unknown sensor model {0:?} (none, imu)")]
pub struct UnknownSensorBase(pub String);

impl FromStr for SensorBase {
    type Err = UnknownSensorBase;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "none" => Ok(SensorBase::None),
            "imu" => Ok(SensorBase::Imu),
            other => Err(UnknownSensorBase(other.to_string())),
        }
    }
}

/// A scenario's `[noise]` section, checked: overrides of the sensor model
/// (module doc, "Bases"). Values are in range (σ ≥ 0, latency in
/// `[0, MAX_LATENCY_S]`, all finite).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct NoiseSpec {
    /// `model`: the base, when the section names one.
    pub base: Option<SensorBase>,
    pub seed: Option<u64>,
    /// `std`: noise σ per state.
    pub std: Vec<(String, Quantity)>,
    /// `bias`: constant bias per state.
    pub bias: Vec<(String, Quantity)>,
    /// `latency_s`: latency per state, s.
    pub latency_s: Vec<(String, f64)>,
}

/// One state's sensor. `None` for σ or bias: no noise, no bias.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorChannel {
    /// The state's name (bound to the plant field `<state>_<unit>`).
    pub state: String,
    pub std: Option<Quantity>,
    pub bias: Option<Quantity>,
    pub latency_s: f64,
    /// Whether the plant must have the state (an override's), or the
    /// channel is skipped without it (a base's).
    pub required: bool,
}

/// The sensor model of a run: its seed and its channels.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorSpec {
    pub seed: u64,
    pub channels: Vec<SensorChannel>,
}

impl SensorSpec {
    /// No sensor error.
    pub fn none() -> Self {
        SensorSpec::new(SensorBase::None, None)
    }

    /// `base` (or the base `noise` names) with `noise`'s overrides.
    pub fn new(base: SensorBase, noise: Option<&NoiseSpec>) -> Self {
        let base = noise.and_then(|n| n.base).unwrap_or(base);
        let mut channels = base.channels();
        let Some(n) = noise else {
            return SensorSpec {
                seed: DEFAULT_SEED,
                channels,
            };
        };
        fn channel<'c>(channels: &'c mut Vec<SensorChannel>, state: &str) -> &'c mut SensorChannel {
            let i = match channels.iter().position(|c| c.state == state) {
                Some(i) => i,
                None => {
                    channels.push(SensorChannel {
                        state: state.to_string(),
                        std: None,
                        bias: None,
                        latency_s: 0.0,
                        required: true,
                    });
                    channels.len() - 1
                }
            };
            let c = &mut channels[i];
            c.required = true;
            c
        }
        for (state, q) in &n.std {
            channel(&mut channels, state).std = Some(*q);
        }
        for (state, q) in &n.bias {
            channel(&mut channels, state).bias = Some(*q);
        }
        for (state, l) in &n.latency_s {
            channel(&mut channels, state).latency_s = *l;
        }
        SensorSpec {
            seed: n.seed.unwrap_or(DEFAULT_SEED),
            channels,
        }
    }
}

/// A channel bound to a plant field, in the field's unit.
#[derive(Debug, Clone, Copy)]
struct Bound {
    field: usize,
    std: f64,
    bias: f64,
    /// Latency in frames (fractional: interpolated).
    delay_frames: f64,
}

/// The sensor model bound to a plant's fields, with its history.
pub(super) struct Sensors {
    rng: ChaCha8Rng,
    channels: Vec<Bound>,
    /// True states, newest first, as many as the longest latency needs.
    history: VecDeque<Vec<f64>>,
    depth: usize,
}

impl Sensors {
    pub(super) fn new(spec: &SensorSpec, fields: &[String], dt_s: f64) -> Result<Self, RunError> {
        let mut channels = Vec::with_capacity(spec.channels.len());
        for c in &spec.channels {
            let Some(field) = fields
                .iter()
                .position(|f| parse_field(f).is_some_and(|(base, _)| base == c.state))
            else {
                if c.required {
                    return Err(RunError::UnknownSensorState {
                        name: c.state.clone(),
                        available: fields.join(", "),
                    });
                }
                continue;
            };
            let value = |what, q: &Option<Quantity>| match q {
                Some(q) => bind(what, &c.state, q, fields).map(|(_, v)| v),
                None => Ok(0.0),
            };
            channels.push(Bound {
                field,
                std: value("sensor noise state", &c.std)?,
                bias: value("sensor bias state", &c.bias)?,
                delay_frames: c.latency_s / dt_s,
            });
        }
        let depth = channels
            .iter()
            .map(|c| c.delay_frames.ceil() as usize + 1)
            .max()
            .unwrap_or(1);
        Ok(Sensors {
            rng: ChaCha8Rng::seed_from_u64(spec.seed),
            channels,
            history: VecDeque::with_capacity(depth),
            depth,
        })
    }

    /// The measurement of this frame's true `state` (module doc, "Model").
    pub(super) fn measure(&mut self, state: &[f64]) -> Vec<f64> {
        if self.history.len() == self.depth {
            self.history.pop_back();
        }
        self.history.push_front(state.to_vec());
        let mut measured = state.to_vec();
        let oldest = self.history.len() - 1;
        for c in &self.channels {
            let back = c.delay_frames.floor();
            let frac = c.delay_frames - back;
            let newer = &self.history[(back as usize).min(oldest)];
            let older = &self.history[(back as usize + 1).min(oldest)];
            let delayed = if frac == 0.0 {
                newer[c.field]
            } else {
                newer[c.field] + frac * (older[c.field] - newer[c.field])
            };
            let noise = if c.std > 0.0 {
                c.std * standard_normal(&mut self.rng)
            } else {
                0.0
            };
            measured[c.field] = delayed + c.bias + noise;
        }
        measured
    }
}

/// One draw of N(0, 1) (Box–Muller).
pub(crate) fn standard_normal(rng: &mut ChaCha8Rng) -> f64 {
    // 1 − U ∈ (0, 1], so the log is finite.
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}
