//! The scenario file: what to fly, with what controller, from where, for how
//! long, under which disturbances. TOML, every quantity with its unit.
//!
//! # Format
//!
//! ```toml
//! name = "paper-defc-linear"            # required
//! description = "..."                    # optional
//!
//! [plant]
//! kind = "linear"                        # "linear" | "jsbsim"
//! model = "../../aircraft/xcell60/linear/paper-10mph.json"   # linear: the plant's model
//! input_delay_frames = 0                 # linear, optional: plant input delay (default 0)
//! # kind = "jsbsim"; aircraft = "xcell60"
//! # profile = "realistic"                 jsbsim: "ideal" | "realistic" (default; aircraft README)
//! # integration_hz = 1000                 jsbsim: JSBSim's rate, an integer multiple of run.rate_hz
//! #                                       (default 1000); the host steps integration_hz / rate_hz
//! #                                       JSBSim steps per frame, holding the commands
//!
//! [trim]
//! speed = "10 mph"                       # the cruise speed the run starts at
//!
//! [controller]
//! kind = "paper"                         # "paper" | "gains" | "design" | "schedule"
//! name = "DEFC"                          # paper: "DEFC" | "LQR1" | "LQR2" (Table III)
//! # kind = "gains";    file = "gains.json"
//! # kind = "design";   method = "DE" | "LQR1" | "LQR2"; model = "model.json"; seed = 1 (DE only, required)
//! #                    bound = 5.0 (DE only, optional: gains searched in [-bound, bound]; default per model,
//! #                    crate::design::defaults: Table II's 10, 2 for a continuous design on a JSBSim model)
//! #                    omega_max_radps = 30.0 (DE only, optional: the region's pole-speed limit, rad/s; default
//! #                    per model: none, 30 for a continuous design on a realistic-profile JSBSim model)
//! #                    rate_hz = 100 (DE only, optional: design in discrete time at this rate, ZOH plant,
//! #                    servo states of a -servo model, z-plane region, r_d; default: continuous, the paper)
//! #                    delay_frames = 1 (with rate_hz: input delay of the design loop, frames; default 1)
//! #                    integral = "u" (optional: "u" | "u,w" | "none", the default; integral action, the model
//! #                    augmented with int_u after its design states, crate::design::integral; the law
//! #                    integrates with clamping anti-windup)
//! #                    max_noise_rate_radps = 0.13 (DE with rate_hz only, optional: the noise bound of
//! #                    crate::design::noise, rad/s RMS per servo command; default none)
//! # kind = "schedule"; file = "../../aircraft/xcell60/schedule.json"
//!
//! [initial]                              # offsets from trim, per state (Table IV)
//! u = "5 mph"
//! w = "5 mph"
//!
//! [run]
//! rate_hz = 1000                         # the controller's frame rate, > 0 (an integer on jsbsim)
//! duration_s = 5                         # > 0
//! prediction_delay_frames = 1            # optional; default on jsbsim 1 with one JSBSim step per
//!                                        # frame (a control acts one step late), else 0 and the
//!                                        # rigid body's lag of one JSBSim step (Scenario::prediction);
//!                                        # the plant's delay on linear
//! prediction_model = "model.json"        # optional: the linear model the logged prediction
//!                                        # steps (default below, "Prediction")
//! long_run = true                        # optional: allow more than MAX_PLAIN_FRAMES frames
//!                                        # (an hour at 1 kHz) or a rate over MAX_PLAIN_RATE_HZ,
//!                                        # with a warning; refused without it
//!
//! [[disturbance]]
//! kind = "gust"                          # body-axis wind step: the air's velocity in
//! at_s = 2.0                             # body axes (a head wind is a negative u,
//! u = "-2 m/s"                           # an updraft a negative w); at least one of u, w
//! w = "-1 m/s"
//! duration_s = 1.0                       # optional: wind removed after it (default: stays)
//!
//! [[disturbance]]
//! kind = "doublet"                       # +a for half_period_s, then −a for half_period_s
//! input = "delta_lon"
//! amplitude = "1 deg"
//! start_s = 1.0
//! half_period_s = 0.25
//!
//! [noise]                                # optional: overrides of the sensor model
//!                                        # (crate::sim::runner::sensor), per state
//! model = "imu"                          # optional: the base, "imu" (IMU-class defaults) |
//!                                        # "none" (the true state); default "imu" on a
//!                                        # realistic jsbsim plant, else "none"
//! seed = 7                               # optional (default 1)
//! std = { q = "0.01 rad/s", theta = "0.2 deg" }   # white noise σ per sample, ≥ 0
//! bias = { theta = "0.5 deg" }           # constant bias, any sign
//! latency_s = { u = 0.02 }               # latency, s, in [0, 1]; a fraction of a frame
//!                                        # interpolates between frames
//!
//! [transition]                           # optional cruise-speed change (schedule controller only)
//! from = "4 mph"                         # must equal trim.speed
//! to = "16 mph"
//! start_s = 1.0
//! duration_s = 10.0                      # exactly one of duration_s and rate_per_s = "1 mph"
//!
//! [limits]                               # optional
//! max_attitude = "60 deg"                # |theta| or |phi| beyond stops the run (default 60 deg)
//! max_speed = "40 m/s"                   # airspeed beyond stops the run (default 40 m/s)
//! actuators = { delta_coll = ["-12.5 deg", "18 deg"], delta_lon = ["-8 deg", "8 deg"] }
//! ```
//!
//! File paths are relative to the scenario file's directory and must exist
//! when the scenario is loaded; models and schedules are read and checked
//! then. Unknown keys, bare numbers where a unit is due, units of the wrong
//! dimension, non-positive rates and durations, unknown kinds and names all
//! are errors naming the field.
//!
//! # Transitions
//!
//! During a transition the commanded speed ramps linearly from `from` to
//! `to`; the *reference* trim point (x_trim, u_trim) follows the commanded
//! speed, while the *gains* follow the measured airspeed (see
//! [`crate::sim::law`]), so the aircraft is asked to accelerate by the
//! moving trim and stabilized by the gain of the speed it actually flies.
//!
//! # Operating point
//!
//! The run starts trimmed at `trim.speed`, and fixed gains regulate about
//! that trim (the plant's), whatever speed they were designed at: a design
//! at 10 mph flown at 4 mph contributes its gain only, as in the paper's
//! perturbed-plant test. Whoever resolves a `design` or `gains` controller
//! puts the flown trim into it.
//!
//! # Prediction
//!
//! Every run logs a linear model's prediction stepped alongside from the
//! same offsets with the same commands, when it has a model to step:
//! `run.prediction_model` when given; else a `linear` plant's own model;
//! else a `design` controller's model; else, for a `schedule`, the model of
//! the point nearest `trim.speed` (a transition flies away from it, and the
//! prediction stays about where the run started). `gains` and `paper`
//! controllers on JSBSim have no model of their own: without
//! `run.prediction_model` their runs log no prediction.
//!
//! # Consistency rules
//!
//! - `paper` gains (Table III) belong to the paper's model: they are allowed
//!   only on a `linear` plant with the paper's states and inputs, and a model
//!   other than `paper-*` gets a warning.
//! - A `linear` plant is one operating point: `trim.speed` must be its
//!   model's speed.
//! - A `transition` needs a `schedule` controller.
//! - A gust on a `linear` plant needs velocity states `u` and `w`.
//!
//! # Files
//!
//! - `raw`         — the file as serde sees it;
//! - `check`       — raw → checked, field by field, each error naming its field;
//! - `consistency` — the rules above, across fields;
//! - [`design`]    — the design knowledge a scenario names (methods, the
//!   paper's printed gains).

mod check;
mod consistency;
pub mod design;
mod raw;
#[cfg(test)]
mod tests;

pub use design::{DesignMethod, PaperGains, PAPER_INPUTS, PAPER_STATES};

use crate::link::linear::feels_commands_in_step;
use crate::model::{LinearModel, ModelError, Signal};
use crate::sim::law::{ActuatorLimit, LawError};
use crate::sim::linear::SubstepLag;
use crate::sim::runner::{
    Disturbance, DivergenceLimits, NoiseSpec, Prediction, RunSetup, SensorBase, SensorSpec,
    Transition,
};
use crate::sim::schedule::{GainSchedule, ScheduleError};
use crate::units::{Quantity, Speed, UnitError};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Longest run a scenario may ask for, in frames: ten hours at 1 kHz.
/// Anything beyond is a typo, and would look like a hang.
pub const MAX_FRAMES: f64 = 3.6e7;

/// Most frames a run has without `run.long_run = true`: an hour at 1 kHz.
/// A longer run takes long and writes a large log (about 0.6 kB a frame
/// zstd-compressed, 1.9 kB uncompressed, as the log writer measures), so it
/// must be asked for; it is then flown with a warning, up to [`MAX_FRAMES`].
pub const MAX_PLAIN_FRAMES: f64 = 3.6e6;

/// Highest frame rate without `run.long_run = true`, Hz: ten times the
/// JSBSim host's default 1 kHz.
pub const MAX_PLAIN_RATE_HZ: f64 = 1e4;

/// Lowest frame rate on a `jsbsim` plant, Hz (the host integrates at the
/// frame period). Measured with LQR1 at 10 mph (`heli run`, 1 s): at 10 Hz
/// the host's trim did not answer within its 120 s; at 50, 100, 200 and
/// 500 Hz it trimmed and flew. A lower rate is bad input, not a failed trim.
pub const MIN_JSBSIM_RATE_HZ: f64 = 50.0;

/// Longest input delay a scenario may ask for, in frames: a second at
/// 1 kHz. JSBSim's lag is one frame; the delay line is allocated up front.
pub const MAX_DELAY_FRAMES: usize = 1000;

/// Default attitude limit for divergence: far beyond cruise attitudes,
/// well short of the linear models' validity ending in a flip.
pub const DEFAULT_MAX_ATTITUDE: &str = "60 deg";
/// Default airspeed limit for divergence: above any X-Cell 60 cruise speed.
pub const DEFAULT_MAX_SPEED: &str = "40 m/s";

/// Errors from loading a scenario; every one names the file and field.
#[derive(Debug, Error)]
pub enum ScenarioError {
    #[error("scenario file: {0}")]
    Input(#[from] crate::input::InputError),
    #[error("scenario {path}: {source}")]
    Toml {
        path: PathBuf,
        source: toml::de::Error,
    },
    #[error("scenario {path}: `{field}`: {problem}")]
    Field {
        path: PathBuf,
        field: String,
        problem: String,
    },
    #[error("scenario {path}: `{field}`: {source}")]
    Quantity {
        path: PathBuf,
        field: String,
        source: UnitError,
    },
    #[error("scenario {path}: `{field}`: {source}")]
    Speed {
        path: PathBuf,
        field: String,
        source: UnitError,
    },
    #[error("scenario {path}: `{field}`: file {file} does not exist (paths are relative to the scenario's directory)")]
    MissingFile {
        path: PathBuf,
        field: String,
        file: PathBuf,
    },
    #[error("scenario {path}: `{field}`: {source}")]
    Model {
        path: PathBuf,
        field: String,
        source: ModelError,
    },
    #[error("scenario {path}: `{field}`: {source}")]
    Schedule {
        path: PathBuf,
        field: String,
        source: ScheduleError,
    },
    #[error("scenario {path}: inconsistent: {problem}")]
    Inconsistent { path: PathBuf, problem: String },
}

/// The plant, checked. (One per scenario: variant sizes do not matter.)
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum PlantSpec {
    Jsbsim {
        aircraft: String,
        profile: crate::link::Profile,
        stepping: crate::link::Stepping,
    },
    Linear {
        model_path: PathBuf,
        model: LinearModel,
        input_delay_frames: usize,
    },
}

impl PlantSpec {
    /// When `model`'s states feel a command on this plant, in frames of
    /// `dt_s`: on JSBSim the flapping and servo states in the integration
    /// step it is written, the others (the rigid body) one step later
    /// (`src/link/protocol.rs`, "Timing"); None on a linear plant, whose
    /// input delay is whole frames.
    pub fn command_lag(&self, dt_s: f64, model: &LinearModel) -> Option<SubstepLag> {
        match self {
            PlantSpec::Jsbsim { stepping, .. } => Some(SubstepLag {
                lag_s: dt_s / f64::from(stepping.substeps()),
                lagged: model
                    .states
                    .iter()
                    .map(|s| !feels_commands_in_step(&s.name))
                    .collect(),
            }),
            PlantSpec::Linear { .. } => None,
        }
    }
}

/// The controller, checked (files found, models and schedules read).
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum ControllerSpec {
    /// A gains file in `heli::design`'s format (read by the lead's resolver).
    Gains {
        file: PathBuf,
    },
    Design {
        method: DesignMethod,
        model_path: PathBuf,
        model: LinearModel,
        seed: Option<u64>,
        /// DE's gain bound (the model's default when absent, `design::defaults`).
        bound: Option<f64>,
        /// DE's pole-speed limit (rad/s; the model's default when absent).
        omega_max_radps: Option<f64>,
        /// How DE judges a gain: continuously (the paper), or at a rate
        /// with a delay and the model's servo states (`design::point`).
        timing: crate::design::point::Timing,
        /// Integral action: the design augments `model` with these
        /// integrators (`design::integral`), and the law integrates them.
        integral: crate::design::integral::Integral,
        /// DE's noise bound (rad/s RMS per servo command, `design::noise`;
        /// none when absent).
        max_noise_rate_radps: Option<f64>,
    },
    Schedule {
        file: PathBuf,
        schedule: GainSchedule,
    },
    Paper(PaperGains),
}

/// One actuator's limits as written (`name`, lower, upper); bound to a
/// plant command field by [`crate::sim::law::ActuatorLimit::parse`].
#[derive(Debug, Clone, PartialEq)]
pub struct ActuatorLimitText {
    pub name: String,
    pub lo: String,
    pub hi: String,
}

impl ActuatorLimitText {
    /// The limit bound to the plant's command field for this actuator.
    pub fn bind(&self, command_fields: &[String]) -> Result<ActuatorLimit, LawError> {
        ActuatorLimit::parse(&self.name, &self.lo, &self.hi, command_fields)
    }
}

/// A checked scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    pub name: String,
    pub description: String,
    /// The file it was read from (or `<string>`).
    pub path: PathBuf,
    pub plant: PlantSpec,
    pub trim_speed: Speed,
    pub controller: ControllerSpec,
    /// Offsets from trim, per state name.
    pub initial: Vec<(String, Quantity)>,
    pub rate_hz: f64,
    pub duration_s: f64,
    pub prediction_delay_frames: usize,
    /// The model the logged prediction steps (module doc, "Prediction").
    pub prediction_model: Option<LinearModel>,
    pub disturbances: Vec<Disturbance>,
    pub noise: Option<NoiseSpec>,
    pub transition: Option<Transition>,
    pub limits: DivergenceLimits,
    pub actuator_limits: Vec<ActuatorLimitText>,
    /// The files it refers to, in the order read (models, gains, a schedule
    /// and its point models): what its meaning depends on besides its text.
    pub files: Vec<PathBuf>,
    /// Legal but doubtful combinations, for the CLI to print.
    pub warnings: Vec<String>,
}

/// Linear models by the path they were read from, each read once: a
/// sweep reads its scenario once per case, and reading and parsing the
/// model files was most of that (a statx, an open and a JSON parse per
/// file and case). A model file edited after its first read is not read
/// again; the sweep's identity hashes the contents it started with.
#[derive(Debug, Default)]
pub struct ModelCache(std::sync::Mutex<std::collections::HashMap<PathBuf, LinearModel>>);

impl ModelCache {
    fn get(&self, path: &Path) -> Option<LinearModel> {
        let models = self.0.lock().unwrap_or_else(|e| e.into_inner());
        models.get(path).cloned()
    }

    fn insert(&self, path: &Path, model: &LinearModel) {
        let mut models = self.0.lock().unwrap_or_else(|e| e.into_inner());
        models.insert(path.to_path_buf(), model.clone());
    }
}

impl Scenario {
    /// Reads and checks a scenario file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ScenarioError> {
        Self::load_with_text(path).map(|(scenario, _)| scenario)
    }

    /// [`Scenario::load`], also returning the file's text (which goes in
    /// the run's log). The file is a regular file under
    /// [`crate::input::TEXT_CAP_BYTES`], read once.
    pub fn load_with_text(path: impl AsRef<Path>) -> Result<(Self, String), ScenarioError> {
        let path = path.as_ref();
        let text = crate::input::read_text_input(path)?;
        let dir = path.parent().unwrap_or(Path::new("."));
        Ok((Self::parse(&text, path, dir)?, text))
    }

    /// Parses and checks scenario text; `path` only names it in errors,
    /// relative file paths are resolved against `dir`.
    pub fn parse(text: &str, path: &Path, dir: &Path) -> Result<Self, ScenarioError> {
        Self::parse_inner(text, path, dir, None)
    }

    /// [`Scenario::parse`], taking the models it names from `models` once
    /// read: for the many variants of one scenario that a sweep reads.
    pub fn parse_with_models(
        text: &str,
        path: &Path,
        dir: &Path,
        models: &ModelCache,
    ) -> Result<Self, ScenarioError> {
        Self::parse_inner(text, path, dir, Some(models))
    }

    fn parse_inner(
        text: &str,
        path: &Path,
        dir: &Path,
        models: Option<&ModelCache>,
    ) -> Result<Self, ScenarioError> {
        let raw: raw::RawScenario = toml::from_str(text).map_err(|source| ScenarioError::Toml {
            path: path.to_path_buf(),
            source,
        })?;
        let cx = check::Ctx {
            path,
            dir,
            files: Default::default(),
            models,
        };
        check::check(raw, &cx)
    }

    /// The frame period, s.
    pub fn dt_s(&self) -> f64 {
        1.0 / self.rate_hz
    }

    /// Number of frames the run lasts.
    pub fn frames(&self) -> u64 {
        (self.duration_s * self.rate_hz).round() as u64
    }

    /// The state and input signals the controller works on, when known at
    /// load (not for a `gains` file on a `jsbsim` plant).
    pub fn controller_signals(&self) -> Option<(&[Signal], &[Signal])> {
        match (&self.controller, &self.plant) {
            (ControllerSpec::Design { model, .. }, _) => Some((&model.states, &model.inputs)),
            (ControllerSpec::Schedule { schedule, .. }, _) => {
                Some((schedule.states(), schedule.inputs()))
            }
            (_, PlantSpec::Linear { model, .. }) => Some((&model.states, &model.inputs)),
            (ControllerSpec::Gains { .. } | ControllerSpec::Paper(_), PlantSpec::Jsbsim { .. }) => {
                None
            }
        }
    }

    /// The sensor model before `[noise]`: IMU-class on a realistic JSBSim
    /// plant, none on the ideal profile and on linear plants (the paper's).
    pub fn sensor_base(&self) -> SensorBase {
        match self.plant {
            PlantSpec::Jsbsim {
                profile: crate::link::Profile::Realistic,
                ..
            } => SensorBase::Imu,
            _ => SensorBase::None,
        }
    }

    /// The run this scenario describes, in the runner's own types; its
    /// prediction is [`Scenario::prediction_model`].
    pub fn run_setup(&self) -> RunSetup {
        RunSetup {
            dt_s: self.dt_s(),
            frames: self.frames(),
            trim_speed_mps: self.trim_speed.mps(),
            offsets: self.initial.clone(),
            disturbances: self.disturbances.clone(),
            sensors: SensorSpec::new(self.sensor_base(), self.noise.as_ref()),
            transition: self.transition.clone(),
            limits: self.limits,
            prediction: self.prediction_model.clone().map(|m| self.prediction(m)),
        }
    }

    /// A prediction of this scenario's runs by `model`: the run's
    /// prediction delay and, when the host steps JSBSim more than once per
    /// frame, the rigid body's lag of one integration step
    /// ([`PlantSpec::command_lag`]). With one step per frame that lag is the
    /// whole frame, which the default delay of one frame stands for.
    pub fn prediction(&self, model: LinearModel) -> Prediction {
        let dt_s = self.dt_s();
        let lag = self
            .plant
            .command_lag(dt_s, &model)
            .filter(|lag| lag.lag_s < dt_s)
            .unwrap_or_default();
        Prediction {
            model,
            delay_frames: self.prediction_delay_frames,
            lag,
        }
    }
}
