//! `heli validate`: will a linear design hold on the aircraft? A controller
//! is flown on the plant over a grid of cruise speeds × offset scales ×
//! controller rates, each case beside its closed-loop linear prediction
//! ([`crate::sim::closed_loop`]), and its stability margins are measured on
//! the plant and set beside the linear model's ([`crate::control::margins`]).
//!
//! # A case
//!
//! The template scenario at speed `s` (trim), rate `r` (frame rate; on
//! JSBSim the host steps the template's `integration_hz` in frames of
//! `1/r`, and the prediction's input delay follows the scenario format's
//! default for that stepping), on the chosen plant profile, from Table
//! IV's offsets (u = w = 5 mph) times the scale, for the template's
//! duration, without a log.
//!
//! The closed-loop prediction of a JSBSim case is the host's own
//! linearization at the case's trim: on a profile with servo states
//! (`realistic`) the whole of it (the `-full` model of `heli trim`: servos,
//! rotor speed, governor and the lateral axis under the run's stabilizer),
//! since its `-servo` selection drops the couplings through the rotor
//! speed and the lateral axis (DE-robust at 10 mph, scale 0.01, 100 Hz:
//! NRMSE 7–25 % per longitudinal state on `-servo`, 2.4–3.6 % on `-full`);
//! otherwise its five design states (the model `heli trim` writes). A
//! linear plant's case keeps the template's prediction model.
//!
//! Sensor noise: a clean comparison needs the law to see the true state,
//! since the prediction does not model the sensors. Validation therefore
//! flies with the sensor model `none` (as `[noise] model = "none"`) unless
//! told to keep the template's (`heli validate --sensor-noise`); the
//! report's `sensors` line says which. It records:
//! - `outcome`: `stable` (flew to the end), `limit_cycle` or `diverged`
//!   (the run's stop);
//! - `nrmse` per controller state: the closed-loop prediction's normalized
//!   RMS error (null: no prediction model, undefined, or the prediction
//!   diverged);
//! - `settling_s`: the slowest state's settling time (null: some state did
//!   not settle);
//! - `saturated_s`: the longest time any command spent at its limits.
//!
//! # Margins
//!
//! At each speed and rate, from the smallest scale's offsets: per input
//! loop the gain margin (the loop's gain scaled by `g` until the run limit-
//! cycles or diverges) and the delay margin (extra frames of input delay),
//! each found by the bisection of [`crate::control::margins`] with a flight
//! per trial (a delay trial delays the controller's commands, not the held
//! or stabilizer ones); the predicted ones from the prediction model's
//! discrete loop at the same rate, with the controller's gain at the trim
//! speed and the plant's timing: on JSBSim the host's step (the flapping
//! and servo states feel a command in the frame it is applied, the rigid
//! body one integration step later: `src/link/protocol.rs`, "Timing"), on
//! a linear plant its input delay.
//!
//! What the comparison cannot see:
//! - FGRotor's inflow lag (23 ms; the linearization settles the inflow,
//!   `aircraft/xcell60/README.md`): a loop fast enough to feel it (LQR1's
//!   collective loop at 1000 Hz on `ideal`) has less gain and delay margin
//!   on the plant than predicted.
//! - A loss of stability too slow to show in the run: a trial is judged by
//!   its flight (diverged, or a limit cycle, [`crate::sim::limit_cycle`],
//!   which counts a mode unstable once its oscillation has doubled over
//!   four periods), so a mode that grows more slowly, or whose four periods
//!   do not fit in the run, counts as stable and the measured margin can
//!   exceed the predicted one. (DE-robust at 10 mph on `realistic` at
//!   100 Hz, scale 0.01: delay margin 18 frames measured, 17 predicted; 26
//!   measured while only growth faster than 4 Hz was seen.)
//! - Without a lateral model (the `ideal` profile's five states) the
//!   lateral stabilizer's part of the loop.
//!
//! # Verdict
//!
//! Pass when every case is `stable` and, at the smallest scale, every
//! state's NRMSE is defined and at most `max_nrmse`.
//!
//! # Hosts
//!
//! One plant (JSBSim host) per speed and rate, reused by that pair's cases
//! and margin trials ([`crate::run::prepare::Prepared`]): the host's frame is
//! fixed when it starts, so a speed's rates need a host each.

pub mod report;

use crate::control::margins::{
    delay_margin, gain_margin, DiscreteLoop, MarginError, Search, Timing,
};
use crate::design::paper::{TABLE_IV_U_MPH, TABLE_IV_W_MPH};
use crate::link::{linear as link_linear, Profile, Stepping};
use crate::log::schema::StopKind;
use crate::model::{LinearModel, OperatingPoint};
use crate::run::flight::{FlightError, FlightOptions, FlightReport, LogFormat};
use crate::run::prepare::{prepare, Prepared};
use crate::sim::runner::{NoiseSpec, SensorBase};
use crate::sim::scenario::{PlantSpec, Scenario};
use crate::units::{Dimension, Quantity};
use crate::units::{Speed, SpeedUnit};
use nalgebra::DMatrix;
use std::sync::Mutex;
use thiserror::Error;

/// Errors that stop a validation.
#[derive(Debug, Error)]
pub enum ValidateError {
    #[error("{speed_mph} mph at {rate_hz} Hz: {source}")]
    Flight {
        speed_mph: f64,
        rate_hz: f64,
        source: FlightError,
    },
    #[error("{speed_mph} mph at {rate_hz} Hz: the run ended `{stop}`: {message}")]
    Run {
        speed_mph: f64,
        rate_hz: f64,
        stop: &'static str,
        message: String,
    },
    #[error("predicted margins: {0}")]
    Margin(#[from] MarginError),
    #[error("grid: {0}")]
    Grid(String),
    #[error("{speed_mph} mph: the host's linearization: {message}")]
    Model { speed_mph: f64, message: String },
}

impl ValidateError {
    /// Whether the user's input is at fault (exit 2).
    pub fn is_input(&self) -> bool {
        match self {
            ValidateError::Flight { source, .. } => source.is_input(),
            ValidateError::Grid(_) => true,
            _ => false,
        }
    }
}

/// The swept grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    pub speeds_mph: Vec<f64>,
    pub scales: Vec<f64>,
    pub rates_hz: Vec<f64>,
}

impl Default for Grid {
    /// 4 to 16 mph every 2 mph plus 13; Table IV × 0.01, 0.1, 0.3, 1; 50,
    /// 100, 200 Hz.
    fn default() -> Self {
        Grid {
            speeds_mph: vec![4.0, 6.0, 8.0, 10.0, 12.0, 13.0, 14.0, 16.0],
            scales: vec![0.01, 0.1, 0.3, 1.0],
            rates_hz: vec![50.0, 100.0, 200.0],
        }
    }
}

impl Grid {
    fn check(&self) -> Result<(), ValidateError> {
        let bad = |what: &str, v: &[f64]| {
            if v.is_empty() || v.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
                Err(ValidateError::Grid(format!(
                    "{what} must be a non-empty list of finite positive numbers, got {v:?}"
                )))
            } else {
                Ok(())
            }
        };
        bad("speeds", &self.speeds_mph)?;
        bad("scales", &self.scales)?;
        bad("rates", &self.rates_hz)
    }

    pub fn smallest_scale(&self) -> f64 {
        self.scales.iter().copied().fold(f64::INFINITY, f64::min)
    }
}

/// How a case ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    Stable,
    LimitCycle,
    Diverged,
}

impl Outcome {
    pub fn as_str(self) -> &'static str {
        match self {
            Outcome::Stable => "stable",
            Outcome::LimitCycle => "limit_cycle",
            Outcome::Diverged => "diverged",
        }
    }
}

/// One flown case.
#[derive(Debug, Clone, PartialEq)]
pub struct Case {
    pub speed_mph: f64,
    pub scale: f64,
    pub rate_hz: f64,
    pub outcome: Outcome,
    /// Per controller state: the closed-loop NRMSE.
    pub nrmse: Vec<(String, Option<f64>)>,
    pub settling_s: Option<f64>,
    pub saturated_s: f64,
    pub message: String,
}

/// One input loop's margins at a speed and rate.
#[derive(Debug, Clone, PartialEq)]
pub struct Margins {
    pub speed_mph: f64,
    pub rate_hz: f64,
    pub input: String,
    pub gain_measured: Option<f64>,
    pub gain_predicted: Option<f64>,
    pub delay_frames_measured: Option<usize>,
    pub delay_frames_predicted: Option<usize>,
}

/// Everything a validation found.
#[derive(Debug, Clone, PartialEq)]
pub struct Validation {
    pub controller: String,
    pub profile: String,
    /// Whether the template's sensor model flew (false: none).
    pub sensor_noise: bool,
    pub grid: Grid,
    pub max_nrmse: f64,
    pub cases: Vec<Case>,
    pub margins: Vec<Margins>,
}

impl Validation {
    /// The failures the verdict counts (module doc, "Verdict").
    pub fn failures(&self) -> Vec<String> {
        let small = self.grid.smallest_scale();
        let mut out = vec![];
        for c in &self.cases {
            let at = format!("{} mph, scale {}, {} Hz", c.speed_mph, c.scale, c.rate_hz);
            if c.outcome != Outcome::Stable {
                out.push(format!("{at}: {}", c.outcome.as_str()));
            }
            if c.scale == small {
                for (state, e) in &c.nrmse {
                    match e {
                        Some(x) if *x <= self.max_nrmse => {}
                        Some(x) => out.push(format!(
                            "{at}: NRMSE of {state} {x:.4} above {}",
                            self.max_nrmse
                        )),
                        None => out.push(format!("{at}: NRMSE of {state} undefined")),
                    }
                }
                if c.nrmse.is_empty() {
                    out.push(format!("{at}: no closed-loop prediction"));
                }
            }
        }
        out
    }

    pub fn passed(&self) -> bool {
        self.failures().is_empty()
    }

    /// The verdict line.
    pub fn verdict(&self) -> String {
        let f = self.failures();
        if f.is_empty() {
            format!(
                "PASS: all {} cases stable, closed-loop NRMSE ≤ {} at scale {}",
                self.cases.len(),
                self.max_nrmse,
                self.grid.smallest_scale()
            )
        } else {
            format!("FAIL: {} of the criteria failed (first: {})", f.len(), f[0])
        }
    }
}

/// One finished case, for progress reporting.
pub type OnCase<'a> = &'a (dyn Fn(&Case, usize, usize) + Sync);

/// A pair's flown cases and margins.
type PairResult = Result<(Vec<Case>, Vec<Margins>), ValidateError>;

/// Progress shared by the workers: every finished case is counted and told.
struct Progress<'a> {
    on_case: OnCase<'a>,
    done: Mutex<usize>,
    total: usize,
}

impl Progress<'_> {
    fn finished(&self, case: &Case) {
        let n = {
            let mut d = self.done.lock().unwrap_or_else(|p| p.into_inner());
            *d += 1;
            *d
        };
        (self.on_case)(case, n, self.total);
    }
}

/// How the plant of a validation is set up.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PlantChoice {
    /// The JSBSim profile to fly (None: the template's).
    pub profile: Option<Profile>,
    /// Keep the template's sensor model (false: none, module doc).
    pub sensor_noise: bool,
}

/// The profile a validation of `template` flies.
pub fn profile_of(template: &Scenario, choice: &PlantChoice) -> String {
    match &template.plant {
        PlantSpec::Jsbsim { profile, .. } => choice.profile.unwrap_or(*profile).to_string(),
        PlantSpec::Linear { .. } => "linear".to_string(),
    }
}

/// The template at one speed and rate, from `scale` × Table IV, on the
/// chosen plant (module doc, "A case").
fn at(
    template: &Scenario,
    choice: &PlantChoice,
    speed_mph: f64,
    rate_hz: f64,
    scale: f64,
) -> Result<Scenario, ValidateError> {
    let mut s = template.clone();
    s.trim_speed = mph(speed_mph);
    s.rate_hz = rate_hz;
    s.initial = offsets(scale);
    s.name = format!("{}-{speed_mph}mph-{rate_hz}hz", template.name);
    match &mut s.plant {
        PlantSpec::Jsbsim {
            profile, stepping, ..
        } => {
            if let Some(p) = choice.profile {
                *profile = p;
            }
            let grid = |e: crate::link::ProfileError| {
                ValidateError::Grid(format!("rate {rate_hz} Hz: {e}"))
            };
            if rate_hz.fract() != 0.0 || rate_hz > f64::from(u32::MAX) {
                return Err(ValidateError::Grid(format!(
                    "rate {rate_hz} Hz: a JSBSim plant needs a whole number of hertz"
                )));
            }
            *stepping = Stepping::new(rate_hz as u32, stepping.integration_hz).map_err(grid)?;
            s.prediction_delay_frames = usize::from(stepping.substeps() == 1);
        }
        PlantSpec::Linear { .. } if choice.profile.is_some() => {
            return Err(ValidateError::Grid(
                "a plant profile needs a JSBSim plant; the template's plant is linear".into(),
            ))
        }
        PlantSpec::Linear { .. } => {}
    }
    if !choice.sensor_noise {
        s.noise = Some(NoiseSpec {
            base: Some(SensorBase::None),
            ..NoiseSpec::default()
        });
    }
    Ok(s)
}

/// The host's linearization at the prepared trim as the prediction model
/// (module doc, "A case"); a linear plant keeps its own.
fn predict_with_host_model(
    prepared: &mut Prepared<'_>,
    speed_mph: f64,
    rate_hz: f64,
) -> Result<(), ValidateError> {
    let flight = |source| ValidateError::Flight {
        speed_mph,
        rate_hz,
        source,
    };
    let op = OperatingPoint {
        speed: speed_mph,
        unit: SpeedUnit::MilesPerHour,
        altitude_m: None,
    };
    let Some(full) = prepared.linearize_full(op).map_err(flight)? else {
        return Ok(());
    };
    if link_linear::has_servo_states(&full) {
        // The whole linearization: the rotor speed, governor and lateral
        // axis are in the loop on this profile (module doc, "A case").
        prepared.set_prediction_model(full);
        return Ok(());
    }
    let name = format!("{}-prediction", full.name);
    let model = link_linear::select(
        &full,
        &name,
        &link_linear::LONGITUDINAL_STATES,
        &link_linear::LONGITUDINAL_INPUTS,
    )
    .map_err(|e| ValidateError::Model {
        speed_mph,
        message: e.to_string(),
    })?;
    prepared.set_prediction_model(model);
    Ok(())
}

fn mph(value: f64) -> Speed {
    Speed {
        value,
        unit: SpeedUnit::MilesPerHour,
    }
}

/// Table IV's offsets of u and w times `scale`.
fn offsets(scale: f64) -> Vec<(String, Quantity)> {
    let q = |v_mph: f64| Quantity {
        value_si: scale * mph(v_mph).mps(),
        dimension: Dimension::Speed,
    };
    vec![
        ("u".into(), q(TABLE_IV_U_MPH)),
        ("w".into(), q(TABLE_IV_W_MPH)),
    ]
}

fn outcome_of(r: &FlightReport, speed_mph: f64, rate_hz: f64) -> Result<Outcome, ValidateError> {
    match r.stop {
        StopKind::Completed => Ok(Outcome::Stable),
        StopKind::LimitCycle => Ok(Outcome::LimitCycle),
        StopKind::Diverged => Ok(Outcome::Diverged),
        other => Err(ValidateError::Run {
            speed_mph,
            rate_hz,
            stop: other.as_str(),
            message: r.message.clone(),
        }),
    }
}

/// Flies one prepared pair's cases and margins.
fn fly_pair(
    prepared: &mut Prepared<'_>,
    plant: &PlantSpec,
    grid: &Grid,
    speed_mph: f64,
    rate_hz: f64,
    search: &Search,
    progress: &Progress<'_>,
) -> PairResult {
    let flight = |source| ValidateError::Flight {
        speed_mph,
        rate_hz,
        source,
    };
    let mut cases = vec![];
    for &scale in &grid.scales {
        prepared.set_offsets(offsets(scale));
        let r = prepared.fly(None, LogFormat::default()).map_err(flight)?;
        let outcome = outcome_of(&r, speed_mph, rate_hz)?;
        let metrics = r.metrics.as_ref();
        let settling_s = metrics.and_then(|m| {
            m.states
                .iter()
                .map(|s| s.settling_time_s)
                .try_fold(0.0f64, |a, t| t.map(|t| a.max(t)))
        });
        let saturated_s = metrics.map_or(0.0, |m| {
            m.saturation
                .iter()
                .map(|s| s.saturated_s)
                .fold(0.0, f64::max)
        });
        let controller_states: Vec<&str> = prepared
            .law()
            .spec()
            .states
            .iter()
            .map(|s| s.name.as_str())
            .collect();
        let case = Case {
            speed_mph,
            scale,
            rate_hz,
            outcome,
            nrmse: r
                .closed_loop
                .iter()
                .filter(|c| controller_states.contains(&c.state.as_str()))
                .map(|c| (c.state.clone(), c.nrmse))
                .collect(),
            settling_s,
            saturated_s,
            message: r.message.clone(),
        };
        progress.finished(&case);
        cases.push(case);
    }

    // Margins, from the smallest scale's offsets.
    prepared.set_offsets(offsets(grid.smallest_scale()));
    let inputs: Vec<String> = prepared
        .law()
        .spec()
        .inputs
        .iter()
        .map(|s| s.name.clone())
        .collect();

    let (delay, gains) = {
        let mut stable = |input: usize, g: f64, extra: usize| -> Result<bool, ValidateError> {
            prepared.set_trial(input, g, extra).map_err(flight)?;
            let r = prepared.fly(None, LogFormat::default()).map_err(flight)?;
            Ok(outcome_of(&r, speed_mph, rate_hz)? == Outcome::Stable)
        };
        let delay = delay_margin(search, |e| stable(0, 1.0, e))?;
        let mut gains = vec![];
        for i in 0..inputs.len() {
            gains.push(gain_margin(search, |g| stable(i, g, 0))?);
        }
        (delay, gains)
    };
    prepared.set_trial(0, 1.0, 0).map_err(flight)?;
    let predicted = predicted_loop(prepared, plant, speed_mph)?;
    // The predicted loop's inputs are its model's, in the model's order,
    // which need not be the law's.
    let model_inputs: Vec<String> = prepared
        .setup()
        .prediction
        .as_ref()
        .map(|p| p.model.inputs.iter().map(|u| u.name.clone()).collect())
        .unwrap_or_default();
    let mut margins = vec![];
    for (i, name) in inputs.iter().enumerate() {
        let in_model = model_inputs.iter().position(|u| u == name);
        let (gp, dp) = match (&predicted, in_model) {
            (Some(l), Some(i)) => (
                l.gain_margin(search, i)?.value,
                l.delay_margin(search)?.frames,
            ),
            _ => (None, None),
        };
        margins.push(Margins {
            speed_mph,
            rate_hz,
            input: name.clone(),
            gain_measured: gains[i].value,
            gain_predicted: gp,
            delay_frames_measured: delay.frames,
            delay_frames_predicted: dp,
        });
    }
    Ok((cases, margins))
}

/// The prediction model's discrete loop with the controller's gain at the
/// trim speed, its columns placed on the model's states of the same name
/// (a state the controller does not feed back gets no gain) and the lateral
/// stabilizer's on the lateral states, with the plant's timing
/// ([`margin_timing`]); a trial's extra frames delay the controller's
/// inputs only, as on the plant.
fn predicted_loop(
    prepared: &Prepared<'_>,
    plant: &PlantSpec,
    speed_mph: f64,
) -> Result<Option<DiscreteLoop>, ValidateError> {
    let setup = prepared.setup();
    let Some(p) = &setup.prediction else {
        return Ok(None);
    };
    let spec = prepared.law().spec();
    let v = mph(speed_mph).mps();
    let k = spec.controller.at(v, v).k;
    let model = &p.model;
    let input_of = |name: &str| model.inputs.iter().position(|u| u.name == name);
    let mut km = DMatrix::zeros(model.m(), model.n());
    let mut controlled = vec![false; model.m()];
    for (c, s) in spec.states.iter().enumerate() {
        if let Some(j) = model.state_index(&s.name) {
            for (r, input) in spec.inputs.iter().enumerate() {
                if let Some(i) = input_of(&input.name) {
                    km[(i, j)] = k[(r, c)];
                    controlled[i] = true;
                }
            }
        }
    }
    // The lateral stabilizer's rows, on the model's states it has (the
    // heading stays at its trim in the model, as in the closed-loop
    // prediction); its fields are in the model's SI units.
    if let Some(st) = &spec.stabilizer {
        let base = |f: &str| crate::sim::fields::parse_field(f).map(|(b, _)| b.to_string());
        for (r, held) in spec.held.iter().enumerate() {
            let Some(i) = base(&held.field).and_then(|b| input_of(&b)) else {
                continue;
            };
            for (c, field) in st.states.iter().enumerate() {
                if let Some(j) = base(field).and_then(|b| model.state_index(&b)) {
                    km[(i, j)] = st.k[(r, c)];
                }
            }
        }
    }
    let timing = margin_timing(plant, model, setup.dt_s, p.delay_frames);
    Ok(Some(
        DiscreteLoop::timed(&model.a, &model.b, &km, &timing)?.extra_delay_on(controlled),
    ))
}

/// When the plant feels a command (module doc, "Margins"): on JSBSim the
/// host's step, the FCS states (flapping, servos) in the frame the command
/// is applied and the rigid body one integration step later; on a linear
/// plant its whole frames of input delay (`delay_frames`).
fn margin_timing(plant: &PlantSpec, model: &LinearModel, dt_s: f64, delay_frames: usize) -> Timing {
    match plant.command_lag(dt_s, model) {
        Some(lag) => Timing {
            dt_s,
            delay_frames: 0,
            lag_s: lag.lag_s,
            immediate: lag.lagged.iter().map(|lagged| !lagged).collect(),
        },
        None => Timing::frames(dt_s, delay_frames),
    }
}

/// Validates `template`'s controller over `grid`, `jobs` speed-rate pairs
/// at a time; `on_case` is told of every finished case.
pub fn validate(
    template: &Scenario,
    choice: &PlantChoice,
    grid: &Grid,
    max_nrmse: f64,
    jobs: usize,
    on_case: OnCase<'_>,
) -> Result<Validation, ValidateError> {
    grid.check()?;
    let pairs: Vec<(f64, f64)> = grid
        .speeds_mph
        .iter()
        .flat_map(|&s| grid.rates_hz.iter().map(move |&r| (s, r)))
        .collect();
    let scenarios: Vec<Scenario> = pairs
        .iter()
        .map(|&(s, r)| at(template, choice, s, r, grid.smallest_scale()))
        .collect::<Result<_, _>>()?;
    let progress = Progress {
        on_case,
        done: Mutex::new(0),
        total: pairs.len() * grid.scales.len(),
    };
    let search = Search::default();
    let options = FlightOptions {
        log_dir: None,
        // Several hosts at once share the cores: no spinning.
        spin: false,
        ..FlightOptions::default()
    };
    let next = Mutex::new(0usize);
    let results: Mutex<Vec<Option<PairResult>>> =
        Mutex::new((0..pairs.len()).map(|_| None).collect());
    let controller = Mutex::new(String::new());
    std::thread::scope(|scope| {
        for _ in 0..jobs.max(1).min(pairs.len()) {
            scope.spawn(|| loop {
                let i = {
                    let mut n = next.lock().unwrap_or_else(|p| p.into_inner());
                    let i = *n;
                    *n += 1;
                    i
                };
                let Some(&(speed_mph, rate_hz)) = pairs.get(i) else {
                    break;
                };
                let result = prepare(&scenarios[i], "", &options)
                    .map_err(|source| ValidateError::Flight {
                        speed_mph,
                        rate_hz,
                        source,
                    })
                    .and_then(|mut p| {
                        {
                            let mut c = controller.lock().unwrap_or_else(|p| p.into_inner());
                            if c.is_empty() {
                                *c = p.label().to_string();
                            }
                        }
                        let r =
                            predict_with_host_model(&mut p, speed_mph, rate_hz).and_then(|()| {
                                let plant = &scenarios[i].plant;
                                fly_pair(
                                    &mut p, plant, grid, speed_mph, rate_hz, &search, &progress,
                                )
                            });
                        p.close().map_err(|source| ValidateError::Flight {
                            speed_mph,
                            rate_hz,
                            source,
                        })?;
                        r
                    });
                let failed = result.is_err();
                results.lock().unwrap_or_else(|p| p.into_inner())[i] = Some(result);
                if failed {
                    // Let the other workers finish their pair, start no more.
                    *next.lock().unwrap_or_else(|p| p.into_inner()) = pairs.len();
                }
            });
        }
    });
    let mut cases = vec![];
    let mut margins = vec![];
    for r in results
        .into_inner()
        .unwrap_or_else(|p| p.into_inner())
        .into_iter()
        .flatten()
    {
        let (c, m) = r?;
        cases.extend(c);
        margins.extend(m);
    }
    Ok(Validation {
        controller: controller.into_inner().unwrap_or_else(|p| p.into_inner()),
        profile: profile_of(template, choice),
        sensor_noise: choice.sensor_noise,
        grid: grid.clone(),
        max_nrmse,
        cases,
        margins,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shipped(name: &str) -> Scenario {
        Scenario::load(format!(
            "{}/scripts/scenarios/{name}.toml",
            env!("CARGO_MANIFEST_DIR")
        ))
        .unwrap()
    }

    /// On a linear plant the prediction model is the plant: the margins
    /// measured by flying must be the predicted ones, the gain margin to
    /// one bisection bracket (`Search::rel_tol`: the two searches see the
    /// same stability boundary but flights judge a loop near it by its
    /// run, not its spectral radius), the delay margin exactly.
    #[test]
    fn margins_measured_on_an_exact_model_are_the_predicted_ones() {
        let grid = Grid {
            speeds_mph: vec![10.0],
            scales: vec![0.01],
            rates_hz: vec![200.0, 1000.0],
        };
        let choice = PlantChoice {
            profile: None,
            sensor_noise: false,
        };
        let v = validate(
            &shipped("paper-lqr1-linear"),
            &choice,
            &grid,
            0.05,
            1,
            &|_, _, _| {},
        )
        .unwrap();
        assert_eq!(v.margins.len(), 4);
        let tol = Search::default().rel_tol;
        for m in &v.margins {
            let (gm, gp) = (m.gain_measured.unwrap(), m.gain_predicted.unwrap());
            assert!((gm / gp - 1.0).abs() <= tol, "{m:?}");
            assert_eq!(m.delay_frames_measured, m.delay_frames_predicted, "{m:?}");
        }
        // Not a vacuous agreement: at 1000 Hz the loop takes frames of delay.
        assert!(v
            .margins
            .iter()
            .any(|m| m.delay_frames_predicted >= Some(1)));
    }

    /// The predicted margins are labelled by input name, as the measured
    /// ones: a gains file whose inputs are in the other order than the
    /// model's (the paper's DEFC, rows swapped to match) gets, per input,
    /// the margins of the same gain in the model's order.
    #[test]
    fn predicted_margins_bind_inputs_by_name() {
        let dir = tempfile::tempdir().unwrap();
        let root = env!("CARGO_MANIFEST_DIR");
        let gains = |name: &str, inputs: [&str; 2], rows: [[f64; 5]; 2]| {
            let path = dir.path().join(format!("{name}.json"));
            let json = serde_json::json!({"format": "heli-gains/1", "name": name, "k": rows,
                "states": ["u", "w", "q", "theta", "a1"], "inputs": inputs});
            std::fs::write(&path, json.to_string()).unwrap();
            let text = format!(
                "name = \"{name}\"\n[plant]\nkind = \"linear\"\nmodel = \"{root}/aircraft/xcell60/linear/paper-10mph.json\"\n\
                 [trim]\nspeed = \"10 mph\"\n[controller]\nkind = \"gains\"\nfile = \"{}\"\n\
                 [initial]\nu = \"5 mph\"\n[run]\nrate_hz = 1000\nduration_s = 15\n",
                path.display()
            );
            Scenario::parse(&text, &dir.path().join("s.toml"), dir.path()).unwrap()
        };
        // Table III's DEFC, collective row first as in the model.
        let coll = [-7.25, -0.04, 5.24, -6.22, -0.40];
        let lon = [-5.45, 0.59, 3.76, 8.16, 5.45];
        let grid = Grid {
            speeds_mph: vec![10.0],
            scales: vec![0.01],
            rates_hz: vec![1000.0],
        };
        let choice = PlantChoice {
            profile: None,
            sensor_noise: false,
        };
        let margins = |s: &Scenario| {
            let v = validate(s, &choice, &grid, 0.05, 1, &|_, _, _| {}).unwrap();
            let mut m: Vec<(String, f64)> = v
                .margins
                .iter()
                .map(|m| {
                    (
                        m.input.clone(),
                        m.gain_predicted.unwrap_or_else(|| panic!("{m:?}")),
                    )
                })
                .collect();
            m.sort_by(|a, b| a.0.cmp(&b.0));
            m
        };
        let ordered = margins(&gains("ordered", ["delta_coll", "delta_lon"], [coll, lon]));
        let swapped = margins(&gains("swapped", ["delta_lon", "delta_coll"], [lon, coll]));
        assert_eq!(ordered, swapped);
        // Not a vacuous agreement: the two inputs' margins differ.
        assert_ne!(ordered[0].1, ordered[1].1, "{ordered:?}");
    }

    /// A case at another rate than the template's steps the host in its
    /// own frame, on the chosen profile, without sensor noise unless kept.
    #[test]
    fn a_case_flies_its_own_rate_profile_and_sensors() {
        // 1000 Hz, one JSBSim step per frame, ideal.
        let t = shipped("jsbsim-lqr1-10mph");
        let choice = PlantChoice {
            profile: Some(Profile::Realistic),
            sensor_noise: false,
        };
        let s = at(&t, &choice, 4.0, 100.0, 0.01).unwrap();
        let PlantSpec::Jsbsim {
            profile, stepping, ..
        } = &s.plant
        else {
            panic!("a JSBSim template stays JSBSim")
        };
        assert_eq!(*profile, Profile::Realistic);
        assert_eq!((stepping.rate_hz, stepping.integration_hz), (100, 1000));
        assert_eq!(s.prediction_delay_frames, 0);
        assert_eq!(s.dt_s(), 0.01);
        assert_eq!(
            s.run_setup().sensors,
            crate::sim::runner::SensorSpec::none()
        );
        assert_eq!(profile_of(&t, &choice), "realistic");
        // Kept noise: the realistic profile's IMU model.
        let noisy = at(
            &t,
            &PlantChoice {
                sensor_noise: true,
                ..choice
            },
            4.0,
            100.0,
            0.01,
        )
        .unwrap();
        assert!(!noisy.run_setup().sensors.channels.is_empty());
        // A rate the integration rate is no multiple of is refused.
        let e = at(&t, &choice, 4.0, 300.0, 0.01).unwrap_err();
        assert!(e.is_input() && e.to_string().contains("300"), "{e}");
        // A profile on a linear plant is refused.
        let e = at(&shipped("paper-lqr1-linear"), &choice, 10.0, 100.0, 0.01).unwrap_err();
        assert!(e.is_input(), "{e}");
    }
}
