//! The closed-loop runner: a [`Plant`] flown by a [`ControlLaw`] in lockstep,
//! frame by frame, with the scenario's disturbances, noise and transition, a
//! linear prediction stepped alongside, divergence checks, and a
//! [`Recorder`] told about every frame and event.
//!
//! One frame `k` (time `t = k dt`): check the true state for divergence,
//! feed the metrics, apply wind changes due at `t`, measure (true state +
//! noise), compute the law at the reference speed of `t` (the transition's
//! commanded speed, else the trim speed), record, then step the plant and
//! the prediction with the same commands. After the last frame the final
//! state is checked and recorded as well.
//!
//! The prediction is the linear model's response to the commands the plant
//! actually received (read back through the model's own input map), in
//! deviation coordinates about the run's operating point: the plant's own
//! trim (its reset state minus the offsets) and the commands the law gives
//! at zero error; the model's own trim is not used, so a 10 mph model
//! predicts a 4 mph run about the 4 mph trim, as the paper's perturbed-plant
//! test does. It starts from the same offsets, has its own input delay
//! (JSBSim applies a new control one frame late), and feels the same wind
//! when the model has `u` and `w`.
//! Its error is reported per model state as the largest |true − predicted|.
//!
//! [`LinearPlantSim`] is the linear model as a [`Plant`]: absolute states
//! are trim + deviation; its fields are the model's names with unit suffixes
//! ([`crate::sim::fields`]). Wind enters as air-relative velocity: with the
//! body wind `(u_g, w_g)`, `x' = A (x − W) + B u` where `W` puts the wind
//! into the `u` and `w` slots, i.e. the disturbance matrix is `−A[:, {u,w}]`.
//! On the paper's printed model this applies to column 2 what is labelled
//! `w` but behaves as `q` (see NOTES.md); a gust there is a test of the
//! plumbing, not of physics.

use crate::model::LinearModel;
use crate::sim::fields::{field_name, link, parse_field, FieldMap};
use crate::sim::law::ControlLaw;
use crate::sim::linear::{LinearError, LinearPlant};
use crate::sim::metrics::{floor_si, Metrics, MetricsTracker};
use crate::sim::quantity::{conversion_factor, si_factor, Dimension, Quantity};
use crate::sim::scenario::{Disturbance, DivergenceLimits, NoiseSpec, Scenario, Transition};
use crate::units::PhysUnit;
use nalgebra::{DMatrix, DVector};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::Instant;
use thiserror::Error;

/// Errors a plant reports.
#[derive(Debug, Error)]
pub enum PlantError {
    #[error("plant got {found} {what}, expected {expected}")]
    Shape {
        what: &'static str,
        found: usize,
        expected: usize,
    },
    #[error(transparent)]
    Linear(#[from] LinearError),
    /// A plant hosted elsewhere (the JSBSim link) failed.
    #[error("plant host: {0}")]
    Host(Box<dyn std::error::Error + Send + Sync>),
}

/// A plant flown in lockstep. Values are per field, in the unit the field
/// name ends in.
pub trait Plant {
    fn state_fields(&self) -> &[String];
    fn command_fields(&self) -> &[String];
    /// Puts the plant at its trim plus `offsets` (one per state field) and
    /// returns the state.
    fn reset(&mut self, offsets: &[f64]) -> Result<Vec<f64>, PlantError>;
    /// Applies `commands` (one per command field) for frame `k`. A plant
    /// hosted elsewhere returns once the commands are on their way, so that
    /// the runner logs the frame while the plant steps.
    fn send_step(&mut self, k: u64, commands: &[f64]) -> Result<(), PlantError>;
    /// The state at the end of the frame [`Plant::send_step`] started.
    fn receive_step(&mut self) -> Result<Vec<f64>, PlantError>;
    /// Sets the body-axis wind (air velocity, m/s) from the next frame on.
    fn set_wind_body(&mut self, u_mps: f64, w_mps: f64) -> Result<(), PlantError>;
}

/// The wind disturbance matrix `−A[:, {u, w}]` of a model with velocity
/// states `u` and `w` (scaled from m/s to the states' units), or `None`.
fn wind_matrix(model: &LinearModel) -> Option<DMatrix<f64>> {
    let column = |name: &str| {
        let i = model.state_index(name)?;
        let to_state = conversion_factor(PhysUnit::MetresPerSecond, model.state_units[i])?;
        Some(-model.a.column(i) * to_state)
    };
    Some(DMatrix::from_columns(&[column("u")?, column("w")?]))
}

/// Model trim, or zeros when the model has none.
fn trim_of(model: &LinearModel) -> (DVector<f64>, DVector<f64>) {
    match &model.trim {
        Some(t) => (
            DVector::from_column_slice(&t.x),
            DVector::from_column_slice(&t.u),
        ),
        None => (DVector::zeros(model.n()), DVector::zeros(model.m())),
    }
}

/// A linear model stepped as a [`Plant`].
#[derive(Debug, Clone)]
pub struct LinearPlantSim {
    plant: LinearPlant,
    x_trim: DVector<f64>,
    u_trim: DVector<f64>,
    state_fields: Vec<String>,
    command_fields: Vec<String>,
    wind: DVector<f64>,
}

impl LinearPlantSim {
    pub fn new(
        model: &LinearModel,
        dt_s: f64,
        input_delay_frames: usize,
    ) -> Result<Self, PlantError> {
        let e = wind_matrix(model).unwrap_or_else(|| DMatrix::zeros(model.n(), 0));
        let plant =
            LinearPlant::with_disturbance(&model.a, &model.b, &e, dt_s, input_delay_frames)?;
        let (x_trim, u_trim) = trim_of(model);
        let names = |signals: &[crate::model::Signal], units: &[PhysUnit]| {
            signals
                .iter()
                .zip(units)
                .map(|(s, u)| field_name(&s.name, *u))
                .collect()
        };
        Ok(LinearPlantSim {
            wind: DVector::zeros(e.ncols()),
            plant,
            x_trim,
            u_trim,
            state_fields: names(&model.states, &model.state_units),
            command_fields: names(&model.inputs, &model.input_units),
        })
    }

    fn absolute(&self) -> Vec<f64> {
        (self.plant.x() + &self.x_trim).iter().copied().collect()
    }
}

impl Plant for LinearPlantSim {
    fn state_fields(&self) -> &[String] {
        &self.state_fields
    }

    fn command_fields(&self) -> &[String] {
        &self.command_fields
    }

    fn reset(&mut self, offsets: &[f64]) -> Result<Vec<f64>, PlantError> {
        if offsets.len() != self.state_fields.len() {
            return Err(PlantError::Shape {
                what: "offsets",
                found: offsets.len(),
                expected: self.state_fields.len(),
            });
        }
        self.plant.reset(DVector::from_column_slice(offsets))?;
        self.wind.fill(0.0);
        Ok(self.absolute())
    }

    fn send_step(&mut self, _k: u64, commands: &[f64]) -> Result<(), PlantError> {
        if commands.len() != self.command_fields.len() {
            return Err(PlantError::Shape {
                what: "commands",
                found: commands.len(),
                expected: self.command_fields.len(),
            });
        }
        let u = DVector::from_column_slice(commands) - &self.u_trim;
        self.plant.step_disturbed(&u, &self.wind)?;
        Ok(())
    }

    fn receive_step(&mut self) -> Result<Vec<f64>, PlantError> {
        Ok(self.absolute())
    }

    fn set_wind_body(&mut self, u_mps: f64, w_mps: f64) -> Result<(), PlantError> {
        // A model without u/w velocity states cannot feel wind; the scenario
        // loader refuses gusts on such a linear plant.
        if self.wind.len() == 2 {
            self.wind = DVector::from_column_slice(&[u_mps, w_mps]);
        }
        Ok(())
    }
}

/// Receives the run as it happens (the MCAP writer implements it).
pub trait Recorder {
    /// Once, before the first frame.
    fn start(&mut self, layout: &RunLayout) -> Result<(), RecorderError>;
    /// Every frame, and once more for the final state.
    fn frame(&mut self, frame: &FrameRecord<'_>) -> Result<(), RecorderError>;
    /// Disturbances switching, saturation starting and ending, the stop.
    fn event(&mut self, event: &RunEvent) -> Result<(), RecorderError>;
}

/// A recorder's own failure, carried through unchanged.
pub type RecorderError = Box<dyn std::error::Error + Send + Sync>;

/// A recorder that keeps nothing.
#[derive(Debug, Default, Clone, Copy)]
pub struct NullRecorder;

impl Recorder for NullRecorder {
    fn start(&mut self, _: &RunLayout) -> Result<(), RecorderError> {
        Ok(())
    }
    fn frame(&mut self, _: &FrameRecord<'_>) -> Result<(), RecorderError> {
        Ok(())
    }
    fn event(&mut self, _: &RunEvent) -> Result<(), RecorderError> {
        Ok(())
    }
}

/// Names of what each frame carries.
#[derive(Debug, Clone, PartialEq)]
pub struct RunLayout {
    pub dt_s: f64,
    pub frames: u64,
    pub state_fields: Vec<String>,
    pub command_fields: Vec<String>,
    /// The prediction model's state fields (names with unit suffixes), empty
    /// without a prediction.
    pub prediction_fields: Vec<String>,
}

/// One frame as the recorder sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameRecord<'a> {
    pub k: u64,
    pub t_s: f64,
    /// True plant state, per state field.
    pub state: &'a [f64],
    /// What the law saw (state + noise).
    pub measured: &'a [f64],
    /// Commands sent this frame (empty on the final record).
    pub commands: &'a [f64],
    pub saturated: &'a [bool],
    pub reference_speed_mps: f64,
    pub gain_speed_mps: f64,
    pub wind_body_mps: [f64; 2],
    /// Predicted absolute state per prediction field.
    pub predicted: &'a [f64],
}

/// Something that happened at a time.
#[derive(Debug, Clone, PartialEq)]
pub enum RunEvent {
    WindChanged { t_s: f64, u_mps: f64, w_mps: f64 },
    DoubletStarted { t_s: f64, input: String },
    DoubletEnded { t_s: f64, input: String },
    TransitionStarted { t_s: f64, to_mps: f64 },
    TransitionEnded { t_s: f64 },
    SaturationStarted { t_s: f64, field: String },
    SaturationEnded { t_s: f64, field: String },
    Stopped { t_s: f64, reason: StopReason },
}

/// Why a run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum StopReason {
    Completed,
    NonFinite {
        field: String,
    },
    Attitude {
        field: String,
        value_rad: f64,
        limit_rad: f64,
    },
    Speed {
        airspeed_mps: f64,
        limit_mps: f64,
    },
}

impl StopReason {
    pub fn diverged(&self) -> bool {
        !matches!(self, StopReason::Completed)
    }
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StopReason::Completed => write!(f, "completed"),
            StopReason::NonFinite { field } => write!(f, "diverged: {field} is not finite"),
            StopReason::Attitude {
                field,
                value_rad,
                limit_rad,
            } => write!(
                f,
                "diverged: |{field}| = {:.1} deg beyond {:.1} deg",
                value_rad.to_degrees(),
                limit_rad.to_degrees()
            ),
            StopReason::Speed {
                airspeed_mps,
                limit_mps,
            } => {
                write!(
                    f,
                    "diverged: airspeed {airspeed_mps:.2} m/s beyond {limit_mps:.2} m/s"
                )
            }
        }
    }
}

/// Errors that end a run early (divergence is not one: it is a
/// [`StopReason`]).
#[derive(Debug, Error)]
pub enum RunError {
    #[error(transparent)]
    Plant(#[from] PlantError),
    #[error("prediction: {0}")]
    Prediction(LinearError),
    #[error("recorder: {0}")]
    Recorder(RecorderError),
    #[error("{what} `{name}`: no plant field `{name}_<unit>` measures a {dimension} (plant has: {available})")]
    UnknownField {
        what: &'static str,
        name: String,
        dimension: Dimension,
        available: String,
    },
    #[error(
        "doublet input `{name}`: not a controller input, or its unit does not fit the amplitude"
    )]
    DoubletInput { name: String },
    #[error("prediction model: {0}")]
    PredictionMap(#[from] crate::sim::fields::FieldError),
    #[error("time step {dt_s} s and {frames} frames do not make a run")]
    BadRun { dt_s: f64, frames: u64 },
}

/// A linear prediction to step alongside the plant.
#[derive(Debug, Clone, PartialEq)]
pub struct Prediction {
    pub model: LinearModel,
    pub delay_frames: usize,
}

/// Everything about a run except the plant and the law.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSetup {
    pub dt_s: f64,
    pub frames: u64,
    pub trim_speed_mps: f64,
    /// Offsets from trim per state name (bound to plant fields by name and
    /// dimension).
    pub offsets: Vec<(String, Quantity)>,
    pub disturbances: Vec<Disturbance>,
    pub noise: Option<NoiseSpec>,
    pub transition: Option<Transition>,
    pub limits: DivergenceLimits,
    pub prediction: Option<Prediction>,
}

impl RunSetup {
    /// The setup a scenario describes, its prediction the scenario's
    /// [`Scenario::prediction_model`].
    pub fn from_scenario(s: &Scenario) -> Self {
        RunSetup {
            dt_s: s.dt_s(),
            frames: s.frames(),
            trim_speed_mps: s.trim_speed.mps(),
            offsets: s.initial.clone(),
            disturbances: s.disturbances.clone(),
            noise: s.noise.clone(),
            transition: s.transition.clone(),
            limits: s.limits,
            prediction: s.prediction_model.as_ref().map(|m| Prediction {
                model: m.clone(),
                delay_frames: s.prediction_delay_frames,
            }),
        }
    }
}

/// Largest |true − predicted| of one prediction state over the run.
#[derive(Debug, Clone, PartialEq)]
pub struct PredictionError {
    pub state: String,
    pub unit: PhysUnit,
    pub max_abs: f64,
}

/// What a run returns.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSummary {
    pub stop: StopReason,
    /// Frames stepped.
    pub frames: u64,
    /// Simulated time reached, s.
    pub sim_s: f64,
    /// Wall-clock time of the loop, s.
    pub wall_s: f64,
    pub metrics: Metrics,
    pub prediction_error: Vec<PredictionError>,
}

/// The value of `q` in the unit of the plant field `<name>_<unit>` of the
/// same dimension, and that field's index.
fn bind(
    what: &'static str,
    name: &str,
    q: &Quantity,
    fields: &[String],
) -> Result<(usize, f64), RunError> {
    fields
        .iter()
        .enumerate()
        .find_map(|(i, f)| {
            let (base, unit) = parse_field(f)?;
            q.in_unit(unit).filter(|_| base == name).map(|v| (i, v))
        })
        .ok_or_else(|| RunError::UnknownField {
            what,
            name: name.to_string(),
            dimension: q.dimension,
            available: fields.join(", "),
        })
}

/// Gaussian measurement noise per state field (Box–Muller on ChaCha8).
struct Noise {
    rng: ChaCha8Rng,
    std: Vec<(usize, f64)>,
}

impl Noise {
    fn new(spec: &NoiseSpec, fields: &[String]) -> Result<Self, RunError> {
        let std = spec
            .std
            .iter()
            .map(|(name, q)| bind("noise state", name, q, fields))
            .collect::<Result<_, _>>()?;
        Ok(Noise {
            rng: ChaCha8Rng::seed_from_u64(spec.seed),
            std,
        })
    }

    fn apply(&mut self, state: &mut [f64]) {
        for &(i, s) in &self.std {
            // 1 − U ∈ (0, 1], so the log is finite.
            let u1: f64 = 1.0 - self.rng.random::<f64>();
            let u2: f64 = self.rng.random::<f64>();
            let z = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
            state[i] += s * z;
        }
    }
}

/// The prediction bound to the plant's fields.
struct Predictor {
    plant: LinearPlant,
    x_trim: DVector<f64>,
    u_trim: DVector<f64>,
    states: FieldMap,
    inputs: FieldMap,
    has_wind: bool,
    max_err: Vec<f64>,
    names: Vec<String>,
    units: Vec<PhysUnit>,
}

impl Predictor {
    /// The prediction about the run's operating point: `trim_state` is the
    /// plant's own trim (its reset state minus the offsets), `trim_commands`
    /// what the law commands at zero error; `offsets` are per state field.
    fn new(
        p: &Prediction,
        dt_s: f64,
        fields: (&[String], &[String]),
        offsets: &[f64],
        trim_state: &[f64],
        trim_commands: &[f64],
    ) -> Result<Self, RunError> {
        let (state_fields, command_fields) = fields;
        let m = &p.model;
        let e = wind_matrix(m);
        let has_wind = e.is_some();
        let e = e.unwrap_or_else(|| DMatrix::zeros(m.n(), 0));
        let mut plant = LinearPlant::with_disturbance(&m.a, &m.b, &e, dt_s, p.delay_frames)
            .map_err(RunError::Prediction)?;
        let states = FieldMap::new("state", &m.states, state_fields)?;
        let inputs = FieldMap::new("input", &m.inputs, command_fields)?;
        plant
            .reset(DVector::from_vec(states.to_model(offsets)))
            .map_err(RunError::Prediction)?;
        Ok(Predictor {
            plant,
            x_trim: DVector::from_vec(states.to_model(trim_state)),
            u_trim: DVector::from_vec(inputs.to_model(trim_commands)),
            states,
            inputs,
            has_wind,
            max_err: vec![0.0; m.n()],
            names: m.states.iter().map(|s| s.name.clone()).collect(),
            units: m.state_units.clone(),
        })
    }

    fn predicted(&self) -> Vec<f64> {
        (self.plant.x() + &self.x_trim).iter().copied().collect()
    }

    fn compare(&mut self, state: &[f64]) {
        let truth = self.states.to_model(state);
        let predicted = self.predicted();
        for ((e, t), p) in self.max_err.iter_mut().zip(truth).zip(predicted) {
            *e = e.max((t - p).abs());
        }
    }

    fn step(&mut self, commands: &[f64], wind: [f64; 2]) -> Result<(), RunError> {
        let u = DVector::from_vec(self.inputs.to_model(commands)) - &self.u_trim;
        let d = if self.has_wind {
            DVector::from_column_slice(&wind)
        } else {
            DVector::zeros(0)
        };
        self.plant
            .step_disturbed(&u, &d)
            .map_err(RunError::Prediction)?;
        Ok(())
    }

    fn errors(&self) -> Vec<PredictionError> {
        self.names
            .iter()
            .zip(&self.units)
            .zip(&self.max_err)
            .map(|((n, u), e)| PredictionError {
                state: n.clone(),
                unit: *u,
                max_abs: *e,
            })
            .collect()
    }
}

/// Doublets bound to model input indices and units.
struct Doublet {
    input: usize,
    name: String,
    amplitude: f64,
    start_s: f64,
    half_period_s: f64,
}

impl Doublet {
    fn value(&self, t_s: f64) -> f64 {
        let tau = t_s - self.start_s;
        if tau < 0.0 || tau >= 2.0 * self.half_period_s {
            0.0
        } else if tau < self.half_period_s {
            self.amplitude
        } else {
            -self.amplitude
        }
    }
}

/// The divergence check on the true state.
struct Divergence {
    attitude: Vec<(usize, f64)>,
    limits: DivergenceLimits,
}

impl Divergence {
    fn new(limits: DivergenceLimits, fields: &[String]) -> Self {
        let attitude = ["theta", "phi"]
            .iter()
            .filter_map(|n| link("state", n, PhysUnit::Radians, fields).ok())
            .map(|l| (l.field, l.to_model))
            .collect();
        Divergence { attitude, limits }
    }

    fn check(
        &self,
        state: &[f64],
        fields: &[String],
        airspeed_mps: Option<f64>,
    ) -> Option<StopReason> {
        if let Some(i) = state.iter().position(|v| !v.is_finite()) {
            return Some(StopReason::NonFinite {
                field: fields[i].clone(),
            });
        }
        for &(i, to_rad) in &self.attitude {
            let value_rad = state[i] * to_rad;
            if value_rad.abs() > self.limits.max_attitude_rad {
                return Some(StopReason::Attitude {
                    field: fields[i].clone(),
                    value_rad,
                    limit_rad: self.limits.max_attitude_rad,
                });
            }
        }
        match airspeed_mps {
            Some(v) if v > self.limits.max_speed_mps => Some(StopReason::Speed {
                airspeed_mps: v,
                limit_mps: self.limits.max_speed_mps,
            }),
            _ => None,
        }
    }
}

/// Wind in effect at `t_s`: the sum of the gusts active then.
fn wind_at(disturbances: &[Disturbance], t_s: f64) -> [f64; 2] {
    disturbances.iter().fold([0.0, 0.0], |[u, w], d| match d {
        Disturbance::Gust {
            at_s,
            duration_s,
            u_mps,
            w_mps,
        } if t_s >= *at_s && duration_s.is_none_or(|dur| t_s < at_s + dur) => {
            [u + u_mps, w + w_mps]
        }
        _ => [u, w],
    })
}

/// What switches on and off during a run, and the events it raises.
struct Events {
    wind: [f64; 2],
    doublet_on: Vec<bool>,
    transition_phase: u8,
    saturated: Vec<bool>,
    input_offsets: Vec<f64>,
}

impl Events {
    fn new(doublets: &[Doublet], inputs: usize, commands: usize) -> Self {
        Events {
            wind: [0.0, 0.0],
            doublet_on: vec![false; doublets.len()],
            transition_phase: 0,
            saturated: vec![false; commands],
            input_offsets: vec![0.0; inputs],
        }
    }

    /// Applies the wind due at `t_s`, reports transition phases, and returns
    /// the doublet offsets per model input.
    fn before_law(
        &mut self,
        t_s: f64,
        setup: &RunSetup,
        doublets: &[Doublet],
        plant: &mut dyn Plant,
        recorder: &mut dyn Recorder,
    ) -> Result<&[f64], RunError> {
        let wind = wind_at(&setup.disturbances, t_s);
        if wind != self.wind {
            self.wind = wind;
            plant.set_wind_body(wind[0], wind[1])?;
            rec(recorder.event(&RunEvent::WindChanged {
                t_s,
                u_mps: wind[0],
                w_mps: wind[1],
            }))?;
        }
        if let Some(tr) = &setup.transition {
            let phase = u8::from(t_s >= tr.start_s) + u8::from(t_s >= tr.start_s + tr.duration_s);
            while self.transition_phase < phase {
                self.transition_phase += 1;
                rec(recorder.event(&if self.transition_phase == 1 {
                    RunEvent::TransitionStarted {
                        t_s,
                        to_mps: tr.to.mps(),
                    }
                } else {
                    RunEvent::TransitionEnded { t_s }
                }))?;
            }
        }
        self.input_offsets.fill(0.0);
        for (d, on) in doublets.iter().zip(self.doublet_on.iter_mut()) {
            let v = d.value(t_s);
            self.input_offsets[d.input] += v;
            if (v != 0.0) != *on {
                *on = v != 0.0;
                let input = d.name.clone();
                rec(recorder.event(&if *on {
                    RunEvent::DoubletStarted { t_s, input }
                } else {
                    RunEvent::DoubletEnded { t_s, input }
                }))?;
            }
        }
        Ok(&self.input_offsets)
    }

    /// Reports saturation starting and ending per command field.
    fn after_law(
        &mut self,
        t_s: f64,
        saturated: &[bool],
        command_fields: &[String],
        recorder: &mut dyn Recorder,
    ) -> Result<(), RunError> {
        for ((field, now), before) in command_fields
            .iter()
            .zip(saturated)
            .zip(self.saturated.iter_mut())
        {
            if now != before {
                *before = *now;
                let field = field.clone();
                rec(recorder.event(&if *now {
                    RunEvent::SaturationStarted { t_s, field }
                } else {
                    RunEvent::SaturationEnded { t_s, field }
                }))?;
            }
        }
        Ok(())
    }
}

fn rec(r: Result<(), RecorderError>) -> Result<(), RunError> {
    r.map_err(RunError::Recorder)
}

/// Flies `plant` with `law` as `setup` says.
pub fn run(
    plant: &mut dyn Plant,
    law: &ControlLaw,
    setup: &RunSetup,
    recorder: &mut dyn Recorder,
) -> Result<RunSummary, RunError> {
    if !(setup.dt_s.is_finite() && setup.dt_s > 0.0) || setup.frames == 0 {
        return Err(RunError::BadRun {
            dt_s: setup.dt_s,
            frames: setup.frames,
        });
    }
    let state_fields = plant.state_fields().to_vec();
    let command_fields = plant.command_fields().to_vec();
    let mut offsets = vec![0.0; state_fields.len()];
    for (name, q) in &setup.offsets {
        let (i, v) = bind("offset state", name, q, &state_fields)?;
        offsets[i] = v;
    }
    let mut noise = setup
        .noise
        .as_ref()
        .map(|n| Noise::new(n, &state_fields))
        .transpose()?;
    let inputs = &law.spec().inputs;
    let doublets = setup
        .disturbances
        .iter()
        .filter_map(|d| match d {
            Disturbance::Doublet {
                input,
                amplitude,
                start_s,
                half_period_s,
            } => Some((input, amplitude, *start_s, *half_period_s)),
            Disturbance::Gust { .. } => None,
        })
        .map(|(name, amp, start_s, half_period_s)| {
            let err = || RunError::DoubletInput { name: name.clone() };
            let input = inputs
                .iter()
                .position(|s| &s.name == name)
                .ok_or_else(err)?;
            let unit: PhysUnit = inputs[input].unit.parse().map_err(|_| err())?;
            let amplitude = amp.in_unit(unit).ok_or_else(err)?;
            Ok(Doublet {
                input,
                name: name.clone(),
                amplitude,
                start_s,
                half_period_s,
            })
        })
        .collect::<Result<Vec<_>, RunError>>()?;
    let state_names: Vec<(String, f64)> = law
        .spec()
        .states
        .iter()
        .map(|s| {
            let floor = s.unit.parse::<PhysUnit>().map(|u| {
                let (d, f) = si_factor(u);
                floor_si(d) / f
            });
            (
                s.name.clone(),
                floor.unwrap_or(floor_si(Dimension::Dimensionless)),
            )
        })
        .collect();
    let mut metrics = MetricsTracker::new(&state_names, &command_fields, setup.dt_s);
    let divergence = Divergence::new(setup.limits, &state_fields);
    let reference_speed = |t: f64| {
        setup
            .transition
            .as_ref()
            .map_or(setup.trim_speed_mps, |tr| tr.speed_mps(t))
    };

    rec(recorder.start(&RunLayout {
        dt_s: setup.dt_s,
        frames: setup.frames,
        state_fields: state_fields.clone(),
        command_fields: command_fields.clone(),
        prediction_fields: setup
            .prediction
            .as_ref()
            .map(|p| {
                p.model
                    .states
                    .iter()
                    .zip(&p.model.state_units)
                    .map(|(s, u)| field_name(&s.name, *u))
                    .collect()
            })
            .unwrap_or_default(),
    }))?;

    let started = Instant::now();
    let n_fields = state_fields.len();
    // The plant is outside input (a host process): check what it returns.
    let checked = |state: Vec<f64>| {
        if state.len() == n_fields {
            Ok(state)
        } else {
            Err(PlantError::Shape {
                what: "state values",
                found: state.len(),
                expected: n_fields,
            })
        }
    };
    let mut state = checked(plant.reset(&offsets)?)?;
    let plant_trim: Vec<f64> = state.iter().zip(&offsets).map(|(x, o)| x - o).collect();
    let mut predictor = setup
        .prediction
        .as_ref()
        .map(|p| {
            let fields = (&state_fields[..], &command_fields[..]);
            let trim_commands = law.trim_commands(setup.trim_speed_mps);
            Predictor::new(p, setup.dt_s, fields, &offsets, &plant_trim, &trim_commands)
        })
        .transpose()?;
    let mut events = Events::new(&doublets, inputs.len(), command_fields.len());
    let mut stop = StopReason::Completed;
    let mut k = 0u64;
    loop {
        let t_s = k as f64 * setup.dt_s;
        let airspeed = law.airspeed_mps(&state);
        if let Some(reason) = divergence.check(&state, &state_fields, airspeed) {
            stop = reason;
        }
        let reference_speed_mps = reference_speed(t_s);
        if !stop.diverged() {
            metrics.push_errors(t_s, law.deviation(&state, reference_speed_mps).as_slice());
        }
        let predicted = predictor.as_mut().map(|p| {
            p.compare(&state);
            p.predicted()
        });
        // The last record (completed or diverged) carries the final state
        // and no commands.
        let last = stop.diverged() || k == setup.frames;
        let (measured, out) = if last {
            (state.clone(), None)
        } else {
            let input_offsets = events.before_law(t_s, setup, &doublets, plant, recorder)?;
            let mut measured = state.clone();
            if let Some(n) = noise.as_mut() {
                n.apply(&mut measured);
            }
            let out = law.compute(&measured, reference_speed_mps, input_offsets);
            metrics.push_saturation(&out.saturated);
            events.after_law(t_s, &out.saturated, &command_fields, recorder)?;
            (measured, Some(out))
        };
        let record = FrameRecord {
            k,
            t_s,
            state: &state,
            measured: &measured,
            commands: out.as_ref().map_or(&[][..], |o| &o.commands),
            saturated: out.as_ref().map_or(&[][..], |o| &o.saturated),
            reference_speed_mps,
            gain_speed_mps: out
                .as_ref()
                .map_or(airspeed.unwrap_or(f64::NAN), |o| o.gain_speed_mps),
            wind_body_mps: events.wind,
            predicted: predicted.as_deref().unwrap_or(&[]),
        };
        let Some(out) = &out else {
            rec(recorder.frame(&record))?;
            rec(recorder.event(&RunEvent::Stopped {
                t_s,
                reason: stop.clone(),
            }))?;
            break;
        };
        // A hosted plant steps while this frame is logged and the
        // prediction advances: in lockstep that time would otherwise be
        // spent waiting for its reply.
        let sent = plant.send_step(k, &out.commands);
        rec(recorder.frame(&record))?;
        if let Some(p) = predictor.as_mut() {
            p.step(&out.commands, events.wind)?;
        }
        state = match sent.and_then(|()| plant.receive_step()) {
            Ok(s) => checked(s)?,
            // A linear plant refuses to return a non-finite state; that is
            // divergence, not a failure of the run.
            Err(PlantError::Linear(LinearError::NonFiniteState { .. })) => {
                vec![f64::NAN; state_fields.len()]
            }
            Err(e) => return Err(e.into()),
        };
        k += 1;
    }
    Ok(RunSummary {
        stop,
        frames: k,
        sim_s: k as f64 * setup.dt_s,
        wall_s: started.elapsed().as_secs_f64(),
        metrics: metrics.finish(),
        prediction_error: predictor.map(|p| p.errors()).unwrap_or_default(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::law::LawSpec;
    use crate::sim::scenario::PaperGains;
    use crate::sim::schedule::GainPoint;

    fn paper_model() -> LinearModel {
        LinearModel::load(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/aircraft/xcell60/linear/paper-10mph.json"
        ))
        .unwrap()
    }

    /// Records the true state of every frame.
    #[derive(Default)]
    struct States(Vec<Vec<f64>>);

    impl Recorder for States {
        fn start(&mut self, _: &RunLayout) -> Result<(), RecorderError> {
            Ok(())
        }
        fn frame(&mut self, f: &FrameRecord<'_>) -> Result<(), RecorderError> {
            self.0.push(f.state.to_vec());
            Ok(())
        }
        fn event(&mut self, _: &RunEvent) -> Result<(), RecorderError> {
            Ok(())
        }
    }

    fn setup(frames: u64, offsets: &[(&str, &str)]) -> RunSetup {
        RunSetup {
            dt_s: 0.001,
            frames,
            trim_speed_mps: 4.4704,
            offsets: offsets
                .iter()
                .map(|(n, q)| (n.to_string(), Quantity::parse(q).unwrap()))
                .collect(),
            disturbances: vec![],
            noise: None,
            transition: None,
            limits: DivergenceLimits {
                max_attitude_rad: 1.0,
                max_speed_mps: 40.0,
            },
            prediction: None,
        }
    }

    fn law_for(model: &LinearModel, plant: &LinearPlantSim, k: DMatrix<f64>) -> ControlLaw {
        let spec = LawSpec {
            states: model.states.clone(),
            inputs: model.inputs.clone(),
            controller: crate::sim::law::Controller::Fixed(GainPoint {
                k,
                x_trim: DVector::zeros(model.n()),
                u_trim: DVector::zeros(model.m()),
            }),
            held: vec![],
            stabilizer: None,
            limits: vec![],
        };
        ControlLaw::new(spec, plant.state_fields(), plant.command_fields()).unwrap()
    }

    #[test]
    fn closed_loop_matches_scipy_discrete_closed_loop() {
        // scipy 1.17.1: Ad, Bd = cont2discrete((A, B, eye(5), zeros((5, 2))),
        // 0.001, method='zoh')[:2]; matrix_power(Ad - Bd @ K_DEFC, 100) @ x0
        // with x0 = [5, 5] mph in m/s and zeros (Table IV).
        let x100 = [
            0.5222313421285387,
            -0.47772448453191374,
            0.7631297726612302,
            0.02125480264974617,
            0.016236061833756626,
        ];
        let model = paper_model();
        let mut plant = LinearPlantSim::new(&model, 0.001, 0).unwrap();
        let law = law_for(&model, &plant, PaperGains::Defc.k());
        let mut rec = States::default();
        let r = run(
            &mut plant,
            &law,
            &setup(100, &[("u", "5 mph"), ("w", "5 mph")]),
            &mut rec,
        )
        .unwrap();
        assert_eq!(r.stop, StopReason::Completed);
        assert_eq!(rec.0.len(), 101);
        // 100 products of a matrix with entries ≤ ~1: rounding only.
        for (got, want) in rec.0[100].iter().zip(x100) {
            assert!((got - want).abs() < 1e-10, "{got} vs {want}");
        }
    }

    #[test]
    fn linear_plant_names_fields_and_adds_the_trim() {
        let mut model = paper_model();
        model.trim = Some(crate::model::Trim {
            x: vec![4.0, 0.5, 0.0, 0.1, 0.0],
            u: vec![0.2, -0.1],
        });
        let mut plant = LinearPlantSim::new(&model, 0.01, 0).unwrap();
        assert_eq!(
            plant.state_fields(),
            ["u_mps", "w_mps", "q_radps", "theta_rad", "a1_rad"]
        );
        assert_eq!(plant.command_fields(), ["delta_coll_rad", "delta_lon_rad"]);
        let x = plant.reset(&[1.0, 0.0, 0.0, 0.0, 0.0]).unwrap();
        assert_eq!(x, vec![5.0, 0.5, 0.0, 0.1, 0.0]);
        // At trim with trim commands the plant stays put.
        plant.reset(&[0.0; 5]).unwrap();
        plant.send_step(0, &[0.2, -0.1]).unwrap();
        let x = plant.receive_step().unwrap();
        assert!(x
            .iter()
            .zip([4.0, 0.5, 0.0, 0.1, 0.0])
            .all(|(a, b)| (a - b).abs() < 1e-15));
        assert!(matches!(
            plant.reset(&[0.0; 4]),
            Err(PlantError::Shape { .. })
        ));
        assert!(matches!(
            plant.send_step(0, &[0.0]),
            Err(PlantError::Shape { .. })
        ));
    }

    #[test]
    fn wind_acts_on_the_air_relative_velocity() {
        // x' = A (x − W) with W = (u_g, 0, …) constant: z = x − W obeys
        // z' = A z, so from x0 = 0 one frame gives x = (I − e^{A dt}) W.
        let model = paper_model();
        let dt = 0.01;
        let mut plant = LinearPlantSim::new(&model, dt, 0).unwrap();
        plant.reset(&[0.0; 5]).unwrap();
        plant.set_wind_body(-2.0, 0.0).unwrap();
        plant.send_step(0, &[0.0, 0.0]).unwrap();
        let x = plant.receive_step().unwrap();
        let (ad, _) = crate::sim::linear::zoh(&model.a, &model.b, dt).unwrap();
        let w = DVector::from_column_slice(&[-2.0, 0.0, 0.0, 0.0, 0.0]);
        let expect = (DMatrix::identity(5, 5) - ad) * w;
        for (got, want) in x.iter().zip(expect.iter()) {
            // Two exponentials of the same matrix: rounding only.
            assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        }
    }

    #[test]
    fn gusts_add_up_and_end_after_their_duration() {
        let d = vec![
            Disturbance::Gust {
                at_s: 1.0,
                duration_s: Some(1.0),
                u_mps: 1.0,
                w_mps: 0.0,
            },
            Disturbance::Gust {
                at_s: 1.5,
                duration_s: None,
                u_mps: 0.5,
                w_mps: -1.0,
            },
        ];
        assert_eq!(wind_at(&d, 0.5), [0.0, 0.0]);
        assert_eq!(wind_at(&d, 1.0), [1.0, 0.0]);
        assert_eq!(wind_at(&d, 1.7), [1.5, -1.0]);
        assert_eq!(wind_at(&d, 2.0), [0.5, -1.0]);
    }

    #[test]
    fn non_finite_states_stop_the_run_instead_of_failing_it() {
        // A huge positive-feedback gain overflows the linear plant within a
        // few frames; with generous limits the stop is by non-finite state.
        let model = paper_model();
        let mut plant = LinearPlantSim::new(&model, 0.001, 0).unwrap();
        let law = law_for(&model, &plant, DMatrix::from_element(2, 5, -1e150));
        let mut s = setup(1000, &[("u", "1 m/s")]);
        s.limits = DivergenceLimits {
            max_attitude_rad: f64::INFINITY,
            max_speed_mps: f64::INFINITY,
        };
        let r = run(&mut plant, &law, &s, &mut NullRecorder).unwrap();
        assert!(
            matches!(r.stop, StopReason::NonFinite { .. }),
            "{:?}",
            r.stop
        );
        assert!(r.frames < 10, "{}", r.frames);
        // Offsets on unknown states are an input error, not a silent zero.
        let e = run(
            &mut plant,
            &law,
            &setup(10, &[("v", "1 m/s")]),
            &mut NullRecorder,
        )
        .unwrap_err();
        assert!(e.to_string().contains("`v`"), "{e}");
    }
}
