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
//! # kind = "jsbsim"; aircraft = "xcell60"   (the host's dt is 1 / run.rate_hz)
//!
//! [trim]
//! speed = "10 mph"                       # the cruise speed the run starts at
//!
//! [controller]
//! kind = "paper"                         # "paper" | "gains" | "design" | "schedule"
//! name = "DEFC"                          # paper: "DEFC" | "LQR1" | "LQR2" (Table III)
//! # kind = "gains";    file = "gains.json"
//! # kind = "design";   method = "DE" | "LQR1" | "LQR2"; model = "model.json"; seed = 1 (DE only, required)
//! #                    bound = 5.0 (DE only, optional: gains searched in [-bound, bound], default Table II's 10)
//! # kind = "schedule"; file = "../../aircraft/xcell60/schedule.json"
//!
//! [initial]                              # offsets from trim, per state (Table IV)
//! u = "5 mph"
//! w = "5 mph"
//!
//! [run]
//! rate_hz = 1000                         # frame rate, > 0
//! duration_s = 5                         # > 0
//! prediction_delay_frames = 1            # optional; default 1 on jsbsim (JSBSim applies a
//!                                        # control one frame late), the plant's delay on linear
//! prediction_model = "model.json"        # optional: the linear model the logged prediction
//!                                        # steps (default below, "Prediction")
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
//! [noise]                                # optional measurement noise
//! seed = 7
//! std = { q = "0.01 rad/s", theta = "0.2 deg" }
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

use crate::model::{LinearModel, ModelError, Signal};
use crate::sim::law::{ActuatorLimit, Controller, LawError};
use crate::sim::quantity::{Dimension, Quantity, QuantityError};
use crate::sim::schedule::{GainPoint, GainSchedule, ScheduleError};
use crate::units::{PhysUnit, Speed, UnitError};
use nalgebra::{DMatrix, DVector};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// Longest run a scenario may ask for, in frames: ten hours at 1 kHz.
/// Anything beyond is a typo, and would look like a hang.
pub const MAX_FRAMES: f64 = 3.6e7;

/// Longest input delay a scenario may ask for, in frames: a second at
/// 1 kHz. JSBSim's lag is one frame; the delay line is allocated up front.
pub const MAX_DELAY_FRAMES: usize = 1000;

/// Default attitude limit for divergence: far beyond cruise attitudes,
/// well short of the linear models' validity ending in a flip.
pub const DEFAULT_MAX_ATTITUDE: &str = "60 deg";
/// Default airspeed limit for divergence: above any X-Cell 60 cruise speed.
pub const DEFAULT_MAX_SPEED: &str = "40 m/s";

/// Tolerance on "the same speed" (m/s): unit conversions of one speed
/// written two ways differ by rounding only.
const SPEED_MATCH_TOL_MPS: f64 = 1e-9;

/// Errors from loading a scenario; every one names the file and field.
#[derive(Debug, Error)]
pub enum ScenarioError {
    #[error("cannot read scenario {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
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
        source: QuantityError,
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

/// The design methods the lead's `heli::design` provides, with the paper's
/// settings (LQR1/LQR2: Section V's Q and R; DE: Table II).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
pub enum DesignMethod {
    #[serde(rename = "LQR1")]
    Lqr1,
    #[serde(rename = "LQR2")]
    Lqr2,
    #[serde(rename = "DE")]
    De,
}

/// The paper's printed gains (Table III).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
pub enum PaperGains {
    #[serde(rename = "DEFC")]
    Defc,
    #[serde(rename = "LQR1")]
    Lqr1,
    #[serde(rename = "LQR2")]
    Lqr2,
}

/// State and input names the paper's gains are defined on.
pub const PAPER_STATES: [&str; 5] = ["u", "w", "q", "theta", "a1"];
pub const PAPER_INPUTS: [&str; 2] = ["delta_coll", "delta_lon"];

impl PaperGains {
    /// Table III, rows = (delta_coll, delta_lon), columns = (u w q theta a1).
    // LQR1's printed 3.14 is a gain, not an approximation of π.
    #[allow(clippy::approx_constant)]
    pub fn k(self) -> DMatrix<f64> {
        let rows: [f64; 10] = match self {
            PaperGains::Defc => [
                -7.25, -0.04, 5.24, -6.22, -0.40, -5.45, 0.59, 3.76, 8.16, 5.45,
            ],
            PaperGains::Lqr1 => [
                -3.09, -0.28, 3.12, -3.06, -0.21, -0.04, 3.14, 0.36, 3.87, 9.00,
            ],
            PaperGains::Lqr2 => [
                -9.64, -2.45, 2.97, -3.82, -1.09, -2.38, 9.67, 0.91, 2.86, 15.23,
            ],
        };
        DMatrix::from_row_slice(2, 5, &rows)
    }
}

/// The plant, checked. (One per scenario: variant sizes do not matter.)
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum PlantSpec {
    Jsbsim {
        aircraft: String,
    },
    Linear {
        model_path: PathBuf,
        model: LinearModel,
        input_delay_frames: usize,
    },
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
        /// DE's gain bound (Table II's ±10 when absent).
        bound: Option<f64>,
    },
    Schedule {
        file: PathBuf,
        schedule: GainSchedule,
    },
    Paper(PaperGains),
}

/// A disturbance, checked; quantities are converted to the target signal's
/// unit when the run binds them.
#[derive(Debug, Clone, PartialEq)]
pub enum Disturbance {
    /// Body-axis wind step (m/s) from `at_s`, for `duration_s` or to the end.
    Gust {
        at_s: f64,
        duration_s: Option<f64>,
        u_mps: f64,
        w_mps: f64,
    },
    /// `+amplitude` on `input` during `[start, start + h)`, `−amplitude`
    /// during `[start + h, start + 2h)`.
    Doublet {
        input: String,
        amplitude: Quantity,
        start_s: f64,
        half_period_s: f64,
    },
}

/// Measurement noise: white Gaussian, standard deviation per state.
#[derive(Debug, Clone, PartialEq)]
pub struct NoiseSpec {
    pub seed: u64,
    pub std: Vec<(String, Quantity)>,
}

/// A cruise-speed change: linear ramp of the commanded speed.
#[derive(Debug, Clone, PartialEq)]
pub struct Transition {
    pub from: Speed,
    pub to: Speed,
    pub start_s: f64,
    pub duration_s: f64,
}

impl Transition {
    /// The commanded speed (m/s) at time `t_s`.
    pub fn speed_mps(&self, t_s: f64) -> f64 {
        let frac = ((t_s - self.start_s) / self.duration_s).clamp(0.0, 1.0);
        self.from.mps() + frac * (self.to.mps() - self.from.mps())
    }
}

/// When the run counts as diverged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DivergenceLimits {
    pub max_attitude_rad: f64,
    pub max_speed_mps: f64,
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
    /// Legal but doubtful combinations, for the CLI to print.
    pub warnings: Vec<String>,
}

/// The controller's signals and gains, when they can be had without the
/// design module.
#[derive(Debug, Clone, PartialEq)]
pub struct BuiltinController {
    pub states: Vec<Signal>,
    pub inputs: Vec<Signal>,
    pub controller: Controller,
}

// ---- the file as serde sees it ------------------------------------------

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    name: String,
    #[serde(default)]
    description: String,
    plant: RawPlant,
    trim: RawTrim,
    controller: RawController,
    #[serde(default)]
    initial: BTreeMap<String, String>,
    run: RawRun,
    #[serde(default)]
    disturbance: Vec<RawDisturbance>,
    noise: Option<RawNoise>,
    transition: Option<RawTransition>,
    limits: Option<RawLimits>,
}

// Tables with a `kind` are flat structs rather than tagged enums: serde
// buffers a tagged enum's content and then loses the line and the field of
// a bad value; here the kind's own fields are checked by `KindFields`.

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
enum PlantKind {
    Jsbsim,
    Linear,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPlant {
    kind: PlantKind,
    aircraft: Option<String>,
    model: Option<String>,
    input_delay_frames: Option<usize>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTrim {
    speed: String,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
enum ControllerKind {
    Gains,
    Design,
    Schedule,
    Paper,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawController {
    kind: ControllerKind,
    file: Option<String>,
    method: Option<DesignMethod>,
    model: Option<String>,
    seed: Option<u64>,
    bound: Option<f64>,
    name: Option<PaperGains>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRun {
    rate_hz: f64,
    duration_s: f64,
    prediction_delay_frames: Option<usize>,
    prediction_model: Option<String>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
enum DisturbanceKind {
    Gust,
    Doublet,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDisturbance {
    kind: DisturbanceKind,
    at_s: Option<f64>,
    u: Option<String>,
    w: Option<String>,
    duration_s: Option<f64>,
    input: Option<String>,
    amplitude: Option<String>,
    start_s: Option<f64>,
    half_period_s: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawNoise {
    seed: u64,
    std: BTreeMap<String, String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTransition {
    from: String,
    to: String,
    start_s: f64,
    duration_s: Option<f64>,
    rate_per_s: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLimits {
    max_attitude: Option<String>,
    max_speed: Option<String>,
    #[serde(default)]
    actuators: BTreeMap<String, [String; 2]>,
}

// ---- checking -------------------------------------------------------------

/// Error construction bound to one file and its directory.
struct Ctx<'a> {
    path: &'a Path,
    dir: &'a Path,
}

impl Ctx<'_> {
    fn field(&self, field: impl Into<String>, problem: impl Into<String>) -> ScenarioError {
        ScenarioError::Field {
            path: self.path.to_path_buf(),
            field: field.into(),
            problem: problem.into(),
        }
    }

    fn inconsistent(&self, problem: impl Into<String>) -> ScenarioError {
        ScenarioError::Inconsistent {
            path: self.path.to_path_buf(),
            problem: problem.into(),
        }
    }

    fn quantity(&self, field: &str, text: &str) -> Result<Quantity, ScenarioError> {
        Quantity::parse(text).map_err(|source| ScenarioError::Quantity {
            path: self.path.to_path_buf(),
            field: field.into(),
            source,
        })
    }

    fn quantity_in(&self, field: &str, text: &str, unit: PhysUnit) -> Result<f64, ScenarioError> {
        Quantity::parse_in(text, unit).map_err(|source| ScenarioError::Quantity {
            path: self.path.to_path_buf(),
            field: field.into(),
            source,
        })
    }

    fn speed(&self, field: &str, text: &str) -> Result<Speed, ScenarioError> {
        text.parse().map_err(|source| ScenarioError::Speed {
            path: self.path.to_path_buf(),
            field: field.into(),
            source,
        })
    }

    fn file(&self, field: &str, rel: &str) -> Result<PathBuf, ScenarioError> {
        if rel.trim().is_empty() {
            return Err(self.field(field, "is empty"));
        }
        let file = self.dir.join(rel);
        if !file.is_file() {
            return Err(ScenarioError::MissingFile {
                path: self.path.to_path_buf(),
                field: field.into(),
                file,
            });
        }
        Ok(file)
    }

    fn model(&self, field: &str, rel: &str) -> Result<(PathBuf, LinearModel), ScenarioError> {
        let file = self.file(field, rel)?;
        let model = self.load_model(field, &file)?;
        Ok((file, model))
    }

    /// The model in `file`, an error naming `field` when it does not load.
    fn load_model(&self, field: &str, file: &Path) -> Result<LinearModel, ScenarioError> {
        LinearModel::load(file).map_err(|source| ScenarioError::Model {
            path: self.path.to_path_buf(),
            field: field.into(),
            source,
        })
    }

    /// A time in seconds: finite and ≥ 0 (or > 0 when `positive`).
    fn time(&self, field: &str, t: f64, positive: bool) -> Result<f64, ScenarioError> {
        let ok = t.is_finite() && if positive { t > 0.0 } else { t >= 0.0 };
        if ok {
            Ok(t)
        } else {
            let want = if positive { "> 0" } else { "≥ 0" };
            Err(self.field(field, format!("{t} s must be finite and {want}")))
        }
    }
}

/// The prediction model when the scenario names none (module doc,
/// "Prediction").
fn default_prediction_model(
    cx: &Ctx<'_>,
    plant: &PlantSpec,
    controller: &ControllerSpec,
    trim_speed: Speed,
) -> Result<Option<LinearModel>, ScenarioError> {
    match (plant, controller) {
        (PlantSpec::Linear { model, .. }, _) | (_, ControllerSpec::Design { model, .. }) => {
            Ok(Some(model.clone()))
        }
        (_, ControllerSpec::Schedule { file, schedule }) => {
            let distance =
                |p: &crate::sim::schedule::SchedulePoint| (p.speed_mps() - trim_speed.mps()).abs();
            let Some((i, nearest)) = schedule
                .points()
                .iter()
                .enumerate()
                .min_by(|a, b| distance(a.1).total_cmp(&distance(b.1)))
            else {
                return Ok(None);
            };
            let dir = file.parent().unwrap_or(Path::new("."));
            let field = format!("controller.file: points[{i}].model");
            cx.load_model(&field, &dir.join(&nearest.model)).map(Some)
        }
        _ => Ok(None),
    }
}

/// The optional fields of a table with a `kind`: each kind takes some of
/// them; one given for another kind is an error, as is a missing one the
/// kind needs.
struct KindFields<'a> {
    cx: &'a Ctx<'a>,
    table: String,
    kind: String,
    /// Every optional field of the table and whether the file gives it.
    given: Vec<(&'static str, bool)>,
}

impl<'a> KindFields<'a> {
    fn new(
        cx: &'a Ctx<'a>,
        table: impl Into<String>,
        kind: impl std::fmt::Debug,
        given: Vec<(&'static str, bool)>,
    ) -> Self {
        let kind = format!("{kind:?}").to_lowercase();
        KindFields {
            cx,
            table: table.into(),
            kind,
            given,
        }
    }

    /// Refuses any given field outside `allowed`.
    fn allow(&self, allowed: &[&str]) -> Result<(), ScenarioError> {
        match self
            .given
            .iter()
            .find(|(name, is_given)| *is_given && !allowed.contains(name))
        {
            Some((name, _)) => Err(self.cx.field(
                format!("{}.{name}", self.table),
                format!("does not apply to kind = {:?}", self.kind),
            )),
            None => Ok(()),
        }
    }

    fn need<T>(&self, name: &str, v: Option<T>) -> Result<T, ScenarioError> {
        v.ok_or_else(|| {
            self.cx.field(
                format!("{}.{name}", self.table),
                format!("is required for kind = {:?}", self.kind),
            )
        })
    }
}

impl Scenario {
    /// Reads and checks a scenario file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ScenarioError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let dir = path.parent().unwrap_or(Path::new("."));
        Self::parse(&text, path, dir)
    }

    /// Parses and checks scenario text; `path` only names it in errors,
    /// relative file paths are resolved against `dir`.
    pub fn parse(text: &str, path: &Path, dir: &Path) -> Result<Self, ScenarioError> {
        let raw: RawScenario = toml::from_str(text).map_err(|source| ScenarioError::Toml {
            path: path.to_path_buf(),
            source,
        })?;
        check(raw, &Ctx { path, dir })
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

    /// The controller for `paper` and `schedule` kinds (the others need
    /// `heli::design`). The paper's gains take the plant model's trim (zero
    /// when the model has none, as the paper's does).
    pub fn builtin_controller(&self) -> Option<BuiltinController> {
        match (&self.controller, &self.plant) {
            (ControllerSpec::Paper(p), PlantSpec::Linear { model, .. }) => {
                let (x_trim, u_trim) = match &model.trim {
                    Some(t) => (
                        DVector::from_column_slice(&t.x),
                        DVector::from_column_slice(&t.u),
                    ),
                    None => (DVector::zeros(model.n()), DVector::zeros(model.m())),
                };
                Some(BuiltinController {
                    states: model.states.clone(),
                    inputs: model.inputs.clone(),
                    controller: Controller::Fixed(GainPoint {
                        k: p.k(),
                        x_trim,
                        u_trim,
                    }),
                })
            }
            (ControllerSpec::Schedule { schedule, .. }, _) => Some(BuiltinController {
                states: schedule.states().to_vec(),
                inputs: schedule.inputs().to_vec(),
                controller: Controller::Schedule(schedule.clone()),
            }),
            _ => None,
        }
    }
}

fn check(raw: RawScenario, cx: &Ctx) -> Result<Scenario, ScenarioError> {
    if raw.name.trim().is_empty() {
        return Err(cx.field("name", "is empty"));
    }
    let mut warnings = vec![];
    let p = raw.plant;
    let given = vec![
        ("aircraft", p.aircraft.is_some()),
        ("model", p.model.is_some()),
        ("input_delay_frames", p.input_delay_frames.is_some()),
    ];
    let f = KindFields::new(cx, "plant", p.kind, given);
    let plant = match p.kind {
        PlantKind::Jsbsim => {
            f.allow(&["aircraft"])?;
            let aircraft = f.need("aircraft", p.aircraft)?;
            let valid = !aircraft.is_empty()
                && aircraft
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-'));
            if !valid {
                return Err(cx.field(
                    "plant.aircraft",
                    format!("{aircraft:?} is not an aircraft name (letters, digits, '_', '-')"),
                ));
            }
            PlantSpec::Jsbsim { aircraft }
        }
        PlantKind::Linear => {
            f.allow(&["model", "input_delay_frames"])?;
            let (model_path, model) = cx.model("plant.model", &f.need("model", p.model)?)?;
            let delay = delay_frames(cx, "plant.input_delay_frames", p.input_delay_frames)?;
            PlantSpec::Linear {
                model_path,
                model,
                input_delay_frames: delay.unwrap_or(0),
            }
        }
    };
    let trim_speed = cx.speed("trim.speed", &raw.trim.speed)?;
    if trim_speed.value < 0.0 {
        return Err(cx.field("trim.speed", format!("{trim_speed} is negative")));
    }
    let c = raw.controller;
    let given = vec![
        ("file", c.file.is_some()),
        ("method", c.method.is_some()),
        ("model", c.model.is_some()),
        ("seed", c.seed.is_some()),
        ("bound", c.bound.is_some()),
        ("name", c.name.is_some()),
    ];
    let f = KindFields::new(cx, "controller", c.kind, given);
    let controller = match c.kind {
        ControllerKind::Gains => {
            f.allow(&["file"])?;
            ControllerSpec::Gains {
                file: cx.file("controller.file", &f.need("file", c.file)?)?,
            }
        }
        ControllerKind::Design => {
            f.allow(&["method", "model", "seed", "bound"])?;
            let method = f.need("method", c.method)?;
            let (model_path, model) = cx.model("controller.model", &f.need("model", c.model)?)?;
            match (method, c.seed) {
                (DesignMethod::De, None) => {
                    return Err(cx.field(
                        "controller.seed",
                        "DE needs a seed (runs must be reproducible)",
                    ))
                }
                (DesignMethod::Lqr1 | DesignMethod::Lqr2, Some(_)) => {
                    return Err(cx.field(
                        "controller.seed",
                        "only DE takes a seed; LQR is deterministic",
                    ))
                }
                _ => {}
            }
            match c.bound {
                Some(_) if method != DesignMethod::De => {
                    return Err(cx.field("controller.bound", "only DE searches within a bound"))
                }
                Some(b) if !(b.is_finite() && b > 0.0) => {
                    return Err(cx.field("controller.bound", format!("{b} must be finite and > 0")))
                }
                _ => {}
            }
            ControllerSpec::Design {
                method,
                model_path,
                model,
                seed: c.seed,
                bound: c.bound,
            }
        }
        ControllerKind::Schedule => {
            f.allow(&["file"])?;
            let file = cx.file("controller.file", &f.need("file", c.file)?)?;
            let schedule = GainSchedule::load(&file).map_err(|source| ScenarioError::Schedule {
                path: cx.path.to_path_buf(),
                field: "controller.file".into(),
                source,
            })?;
            ControllerSpec::Schedule { file, schedule }
        }
        ControllerKind::Paper => {
            f.allow(&["name"])?;
            ControllerSpec::Paper(f.need("name", c.name)?)
        }
    };

    // Run length.
    let rate_hz = raw.run.rate_hz;
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(cx.field("run.rate_hz", format!("{rate_hz} must be finite and > 0")));
    }
    let duration_s = cx.time("run.duration_s", raw.run.duration_s, true)?;
    if duration_s * rate_hz > MAX_FRAMES {
        return Err(cx.field(
            "run.duration_s",
            format!("{duration_s} s at {rate_hz} Hz is more than {MAX_FRAMES} frames"),
        ));
    }
    if (duration_s * rate_hz).round() < 1.0 {
        return Err(cx.field(
            "run.duration_s",
            format!("{duration_s} s at {rate_hz} Hz is less than one frame"),
        ));
    }
    let prediction_delay_frames = match delay_frames(
        cx,
        "run.prediction_delay_frames",
        raw.run.prediction_delay_frames,
    )? {
        Some(d) => d,
        None => match &plant {
            PlantSpec::Jsbsim { .. } => 1,
            PlantSpec::Linear {
                input_delay_frames, ..
            } => *input_delay_frames,
        },
    };

    let prediction_model = match raw.run.prediction_model.as_deref() {
        Some(rel) => Some(cx.model("run.prediction_model", rel)?.1),
        None => default_prediction_model(cx, &plant, &controller, trim_speed)?,
    };

    let initial = raw
        .initial
        .iter()
        .map(|(k, v)| Ok((k.clone(), cx.quantity(&format!("initial.{k}"), v)?)))
        .collect::<Result<Vec<_>, ScenarioError>>()?;

    let disturbances = raw
        .disturbance
        .into_iter()
        .enumerate()
        .map(|(i, d)| check_disturbance(i, d, cx))
        .collect::<Result<Vec<_>, _>>()?;

    let noise = match raw.noise {
        None => None,
        Some(n) => {
            let std = n
                .std
                .iter()
                .map(|(k, v)| {
                    let field = format!("noise.std.{k}");
                    let q = cx.quantity(&field, v)?;
                    if q.value_si < 0.0 {
                        return Err(cx.field(field, format!("{v} is negative")));
                    }
                    Ok((k.clone(), q))
                })
                .collect::<Result<Vec<_>, ScenarioError>>()?;
            Some(NoiseSpec { seed: n.seed, std })
        }
    };

    let transition = match raw.transition {
        None => None,
        Some(t) => {
            let from = cx.speed("transition.from", &t.from)?;
            let to = cx.speed("transition.to", &t.to)?;
            let start_s = cx.time("transition.start_s", t.start_s, false)?;
            let duration_s = match (t.duration_s, t.rate_per_s) {
                (Some(d), None) => cx.time("transition.duration_s", d, true)?,
                (None, Some(rate)) => {
                    let r = cx.speed("transition.rate_per_s", &rate)?.mps();
                    if r <= 0.0 {
                        return Err(
                            cx.field("transition.rate_per_s", format!("{rate} must be > 0"))
                        );
                    }
                    let d = (to.mps() - from.mps()).abs() / r;
                    // A zero-length change still needs a positive ramp time.
                    if d > 0.0 {
                        d
                    } else {
                        f64::MIN_POSITIVE
                    }
                }
                _ => {
                    return Err(cx.field(
                        "transition",
                        "give exactly one of duration_s and rate_per_s",
                    ))
                }
            };
            if (from.mps() - trim_speed.mps()).abs() > SPEED_MATCH_TOL_MPS {
                return Err(cx.inconsistent(format!("transition.from ({from}) is not trim.speed ({trim_speed}): the run starts trimmed at trim.speed")));
            }
            Some(Transition {
                from,
                to,
                start_s,
                duration_s,
            })
        }
    };

    let raw_limits = raw.limits.unwrap_or(RawLimits {
        max_attitude: None,
        max_speed: None,
        actuators: BTreeMap::new(),
    });
    let limits = DivergenceLimits {
        max_attitude_rad: positive_limit(
            cx,
            "limits.max_attitude",
            raw_limits
                .max_attitude
                .as_deref()
                .unwrap_or(DEFAULT_MAX_ATTITUDE),
            PhysUnit::Radians,
        )?,
        max_speed_mps: positive_limit(
            cx,
            "limits.max_speed",
            raw_limits.max_speed.as_deref().unwrap_or(DEFAULT_MAX_SPEED),
            PhysUnit::MetresPerSecond,
        )?,
    };
    let mut actuator_limits = vec![];
    for (name, [lo, hi]) in raw_limits.actuators {
        let field = format!("limits.actuators.{name}");
        let (l, h) = (cx.quantity(&field, &lo)?, cx.quantity(&field, &hi)?);
        if l.dimension != h.dimension {
            return Err(cx.field(field, format!("{lo:?} and {hi:?} measure different things")));
        }
        if l.value_si >= h.value_si {
            return Err(cx.field(field, format!("lower {lo:?} is not below upper {hi:?}")));
        }
        actuator_limits.push(ActuatorLimitText { name, lo, hi });
    }

    let scenario = Scenario {
        name: raw.name,
        description: raw.description,
        path: cx.path.to_path_buf(),
        plant,
        trim_speed,
        controller,
        initial,
        rate_hz,
        duration_s,
        prediction_delay_frames,
        prediction_model,
        disturbances,
        noise,
        transition,
        limits,
        actuator_limits,
        warnings: vec![],
    };
    check_consistency(&scenario, cx, &mut warnings)?;
    Ok(Scenario {
        warnings,
        ..scenario
    })
}

fn delay_frames(cx: &Ctx, field: &str, d: Option<usize>) -> Result<Option<usize>, ScenarioError> {
    match d {
        Some(d) if d > MAX_DELAY_FRAMES => {
            Err(cx.field(field, format!("{d} frames is more than {MAX_DELAY_FRAMES}")))
        }
        other => Ok(other),
    }
}

fn positive_limit(cx: &Ctx, field: &str, text: &str, unit: PhysUnit) -> Result<f64, ScenarioError> {
    let v = cx.quantity_in(field, text, unit)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(cx.field(field, format!("{text:?} must be > 0")))
    }
}

fn check_disturbance(i: usize, d: RawDisturbance, cx: &Ctx) -> Result<Disturbance, ScenarioError> {
    let at = |name: &str| format!("disturbance[{i}].{name}");
    let given = vec![
        ("at_s", d.at_s.is_some()),
        ("u", d.u.is_some()),
        ("w", d.w.is_some()),
        ("duration_s", d.duration_s.is_some()),
        ("input", d.input.is_some()),
        ("amplitude", d.amplitude.is_some()),
        ("start_s", d.start_s.is_some()),
        ("half_period_s", d.half_period_s.is_some()),
    ];
    let f = KindFields::new(cx, format!("disturbance[{i}]"), d.kind, given);
    Ok(match d.kind {
        DisturbanceKind::Gust => {
            f.allow(&["at_s", "u", "w", "duration_s"])?;
            if d.u.is_none() && d.w.is_none() {
                return Err(cx.field(format!("disturbance[{i}]"), "a gust needs u or w (or both)"));
            }
            let wind = |name: &str, v: &Option<String>| match v {
                Some(t) => cx.quantity_in(&at(name), t, PhysUnit::MetresPerSecond),
                None => Ok(0.0),
            };
            Disturbance::Gust {
                at_s: cx.time(&at("at_s"), f.need("at_s", d.at_s)?, false)?,
                duration_s: d
                    .duration_s
                    .map(|t| cx.time(&at("duration_s"), t, true))
                    .transpose()?,
                u_mps: wind("u", &d.u)?,
                w_mps: wind("w", &d.w)?,
            }
        }
        DisturbanceKind::Doublet => {
            f.allow(&["input", "amplitude", "start_s", "half_period_s"])?;
            Disturbance::Doublet {
                amplitude: cx.quantity(&at("amplitude"), &f.need("amplitude", d.amplitude)?)?,
                input: f.need("input", d.input)?,
                start_s: cx.time(&at("start_s"), f.need("start_s", d.start_s)?, false)?,
                half_period_s: cx.time(
                    &at("half_period_s"),
                    f.need("half_period_s", d.half_period_s)?,
                    true,
                )?,
            }
        }
    })
}

/// Checks one named quantity against the signal of that name.
/// `name_field` is blamed for an unknown name, `value_field` for a value of
/// the wrong dimension.
fn check_signal(
    cx: &Ctx,
    name_field: &str,
    value_field: &str,
    name: &str,
    q: &Quantity,
    signals: &[Signal],
) -> Result<(), ScenarioError> {
    let names = || {
        signals
            .iter()
            .map(|s| s.name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let s = signals.iter().find(|s| s.name == name).ok_or_else(|| {
        cx.field(
            name_field,
            format!("no signal `{name}` (known: {})", names()),
        )
    })?;
    let unit: PhysUnit = s
        .unit
        .parse()
        .map_err(|_| cx.field(name_field, format!("signal unit {:?} is unknown", s.unit)))?;
    let (dim, _) = crate::sim::quantity::si_factor(unit);
    if dim != q.dimension {
        return Err(cx.field(
            value_field,
            format!(
                "`{name}` is in {unit} ({dim}), the value measures {}",
                q.dimension
            ),
        ));
    }
    Ok(())
}

fn check_consistency(
    s: &Scenario,
    cx: &Ctx,
    warnings: &mut Vec<String>,
) -> Result<(), ScenarioError> {
    if let PlantSpec::Linear { model, .. } = &s.plant {
        let model_mps = model.operating_point.speed().mps();
        if (model_mps - s.trim_speed.mps()).abs() > SPEED_MATCH_TOL_MPS {
            return Err(cx.inconsistent(format!(
                "trim.speed is {} but the linear plant's model `{}` is for {}",
                s.trim_speed,
                model.name,
                model.operating_point.speed()
            )));
        }
        let has_velocity = |n: &str| {
            model.states.iter().any(|st| {
                st.name == n
                    && st
                        .unit
                        .parse::<PhysUnit>()
                        .map(|u| crate::sim::quantity::si_factor(u).0 == Dimension::Speed)
                        .unwrap_or(false)
            })
        };
        if s.disturbances
            .iter()
            .any(|d| matches!(d, Disturbance::Gust { .. }))
            && !(has_velocity("u") && has_velocity("w"))
        {
            return Err(cx.inconsistent(format!(
                "a gust on a linear plant needs velocity states `u` and `w`; model `{}` lacks them",
                model.name
            )));
        }
    }
    if let ControllerSpec::Paper(p) = &s.controller {
        match &s.plant {
            PlantSpec::Jsbsim { .. } => {
                return Err(cx.inconsistent(format!(
                    "the paper's printed {p:?} gains belong to the paper's linear model; use them on a `linear` plant"
                )))
            }
            PlantSpec::Linear { model, .. } => {
                let states: Vec<&str> = model.states.iter().map(|s| s.name.as_str()).collect();
                let inputs: Vec<&str> = model.inputs.iter().map(|s| s.name.as_str()).collect();
                if states != PAPER_STATES || inputs != PAPER_INPUTS {
                    return Err(cx.inconsistent(format!(
                        "the paper's gains need states {PAPER_STATES:?} and inputs {PAPER_INPUTS:?}; model `{}` has {states:?} and {inputs:?}",
                        model.name
                    )));
                }
                if !model.name.starts_with("paper") {
                    warnings.push(format!(
                        "the paper's printed gains were designed on the paper's model, not on `{}`",
                        model.name
                    ));
                }
            }
        }
    }
    if s.transition.is_some() && !matches!(s.controller, ControllerSpec::Schedule { .. }) {
        return Err(cx.inconsistent(
            "a transition needs a `schedule` controller (fixed gains have one trim point)",
        ));
    }
    if let Some((states, inputs)) = s.controller_signals() {
        for (name, q) in &s.initial {
            let field = format!("initial.{name}");
            check_signal(cx, &field, &field, name, q, states)?;
        }
        if let Some(n) = &s.noise {
            for (name, q) in &n.std {
                let field = format!("noise.std.{name}");
                check_signal(cx, &field, &field, name, q, states)?;
            }
        }
        for (i, d) in s.disturbances.iter().enumerate() {
            if let Disturbance::Doublet {
                input, amplitude, ..
            } = d
            {
                let (name_field, value_field) = (
                    format!("disturbance[{i}].input"),
                    format!("disturbance[{i}].amplitude"),
                );
                check_signal(cx, &name_field, &value_field, input, amplitude, inputs)?;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    pub(crate) const VALID: &str = r#"
name = "t"
description = "test"
[plant]
kind = "linear"
model = "paper-10mph.json"
[trim]
speed = "10 mph"
[controller]
kind = "paper"
name = "DEFC"
[initial]
u = "5 mph"
w = "5 mph"
[run]
rate_hz = 1000
duration_s = 2
[[disturbance]]
kind = "gust"
at_s = 1.0
u = "1 m/s"
[[disturbance]]
kind = "doublet"
input = "delta_lon"
amplitude = "1 deg"
start_s = 0.5
half_period_s = 0.1
[noise]
seed = 3
std = { q = "0.01 rad/s" }
[limits]
max_attitude = "45 deg"
actuators = { delta_lon = ["-8 deg", "8 deg"] }
"#;

    /// A directory holding the paper model, for scenarios to point at.
    fn model_dir() -> tempfile::TempDir {
        make_model_dir()
    }

    /// One shared model directory for the fuzz cases.
    fn shared_model_dir() -> &'static Path {
        static DIR: std::sync::OnceLock<tempfile::TempDir> = std::sync::OnceLock::new();
        DIR.get_or_init(make_model_dir).path()
    }

    fn make_model_dir() -> tempfile::TempDir {
        let dir = tempfile::tempdir().unwrap();
        std::fs::copy(
            concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/aircraft/xcell60/linear/paper-10mph.json"
            ),
            dir.path().join("paper-10mph.json"),
        )
        .unwrap();
        dir
    }

    fn load(text: &str, dir: &Path) -> Result<Scenario, ScenarioError> {
        Scenario::parse(text, Path::new("test.toml"), dir)
    }

    fn err(text: &str, dir: &Path) -> String {
        load(text, dir).unwrap_err().to_string()
    }

    #[test]
    fn loads_a_valid_scenario() {
        let dir = model_dir();
        let s = load(VALID, dir.path()).unwrap();
        assert_eq!(s.frames(), 2000);
        assert_eq!(s.initial.len(), 2);
        assert!((s.initial[0].1.value_si - 2.2352).abs() < 1e-12);
        assert_eq!(s.disturbances.len(), 2);
        assert!((s.limits.max_attitude_rad - 45f64.to_radians()).abs() < 1e-12);
        assert_eq!(s.prediction_delay_frames, 0);
        assert!(s.warnings.is_empty());
        let b = s.builtin_controller().unwrap();
        assert_eq!(
            b.controller,
            Controller::Fixed(GainPoint {
                k: PaperGains::Defc.k(),
                x_trim: DVector::zeros(5),
                u_trim: DVector::zeros(2),
            })
        );
    }

    #[test]
    #[rustfmt::skip]
    fn every_bad_field_is_named() {
        let dir = model_dir();
        let d = dir.path();
        let cases: &[(&str, &str, &str)] = &[
            ("name = \"t\"", "name = \"t\"\nbogus = 1", "bogus"),
            ("speed = \"10 mph\"", "speed = \"10\"", "trim.speed"),
            ("speed = \"10 mph\"", "speed = \"10 mps\"", "ambiguous"),
            ("u = \"5 mph\"", "u = \"5\"", "initial.u"),
            ("u = \"5 mph\"", "u = \"5 deg\"", "initial.u"),
            ("u = \"5 mph\"", "v = \"5 mph\"", "no signal `v`"),
            ("q = \"0.01 rad/s\"", "q = \"0.01 m/s\"", "noise.std.q"),
            ("q = \"0.01 rad/s\"", "q = \"-0.01 rad/s\"", "negative"),
            ("duration_s = 2", "duration_s = -2", "run.duration_s"),
            ("duration_s = 2", "duration_s = 0", "run.duration_s"),
            ("duration_s = 2", "duration_s = 1e12", "frames"),
            ("rate_hz = 1000", "rate_hz = 0", "run.rate_hz"),
            ("name = \"DEFC\"", "name = \"DEFC\"\nseed = 3", "controller.seed"),
            ("name = \"DEFC\"", "", "controller.name"),
            ("at_s = 1.0", "at_s = 1.0\ninput = \"delta_lon\"", "disturbance[0].input"),
            ("start_s = 0.5", "", "disturbance[1].start_s"),
            ("model = \"paper-10mph.json\"", "aircraft = \"xcell60\"", "plant.aircraft"),
            ("duration_s = 2", "duration_s = 2\nprediction_delay_frames = 99999999999", "prediction_delay_frames"),
            ("duration_s = 2", "duration_s = 2\nprediction_model = \"nope.json\"", "run.prediction_model"),
            ("model = \"paper-10mph.json\"", "model = \"paper-10mph.json\"\ninput_delay_frames = -1", "input_delay_frames"),
            ("kind = \"linear\"", "kind = \"xplane\"", "xplane"),
            ("kind = \"paper\"", "kind = \"magic\"", "magic"),
            ("name = \"DEFC\"", "name = \"LQR3\"", "LQR3"),
            ("model = \"paper-10mph.json\"", "model = \"nope.json\"", "nope.json"),
            ("half_period_s = 0.1", "half_period_s = 0", "half_period_s"),
            ("input = \"delta_lon\"", "input = \"delta_ped\"", "delta_ped"),
            ("amplitude = \"1 deg\"", "amplitude = \"1 m/s\"", "amplitude"),
            ("at_s = 1.0", "at_s = -1.0", "at_s"),
            ("u = \"1 m/s\"\n[[dist", "v = \"1 m/s\"\n[[dist", "unknown field `v`"),
            ("[\"-8 deg\", \"8 deg\"]", "[\"8 deg\", \"-8 deg\"]", "not below"),
            ("max_attitude = \"45 deg\"", "max_attitude = \"45 m/s\"", "max_attitude"),
            ("speed = \"10 mph\"", "speed = \"4 mph\"", "inconsistent"),
        ];
        for (from, to, expect) in cases {
            assert!(VALID.contains(from), "case {from:?} does not apply");
            let msg = err(&VALID.replacen(from, to, 1), d);
            assert!(msg.contains(expect), "{from:?} → {to:?}: {msg}");
        }
    }

    #[test]
    fn the_prediction_model_is_named_or_the_plant_or_design_or_nearest_schedule_point() {
        let dir = model_dir();
        let d = dir.path();
        let name = |s: &Scenario| s.prediction_model.as_ref().map(|m| m.name.clone());
        // A linear plant predicts with its own model...
        assert_eq!(
            name(&load(VALID, d).unwrap()).as_deref(),
            Some("paper-10mph")
        );
        // ...unless the scenario names another.
        let text = std::fs::read_to_string(d.join("paper-10mph.json"))
            .unwrap()
            .replace("\"paper-10mph\"", "\"other\"");
        std::fs::write(d.join("other.json"), text).unwrap();
        let named = VALID.replace(
            "duration_s = 2",
            "duration_s = 2\nprediction_model = \"other.json\"",
        );
        assert_eq!(name(&load(&named, d).unwrap()).as_deref(), Some("other"));
        // A schedule on JSBSim: the point nearest the trim speed.
        let schedule = |speed: &str| {
            format!(
                "name = \"s\"\n[plant]\nkind = \"jsbsim\"\naircraft = \"xcell60\"\n\
                 [trim]\nspeed = \"{speed}\"\n[controller]\nkind = \"schedule\"\n\
                 file = \"{}/aircraft/xcell60/schedule.json\"\n[run]\nrate_hz = 1000\nduration_s = 1\n",
                env!("CARGO_MANIFEST_DIR")
            )
        };
        for (speed, model) in [
            ("4 mph", "jsbsim-4mph"),
            ("6 mph", "jsbsim-4mph"),
            ("12 mph", "jsbsim-10mph"),
            ("30 mph", "jsbsim-16mph"),
        ] {
            let s = load(&schedule(speed), d).unwrap_or_else(|e| panic!("{speed}: {e}"));
            assert_eq!(name(&s).as_deref(), Some(model), "trim at {speed}");
        }
    }

    #[test]
    fn inconsistent_combinations_are_refused_or_warned() {
        let dir = model_dir();
        let d = dir.path();
        let jsbsim = VALID.replace(
            "kind = \"linear\"\nmodel = \"paper-10mph.json\"",
            "kind = \"jsbsim\"\naircraft = \"xcell60\"",
        );
        assert!(
            err(&jsbsim, d).contains("paper's printed"),
            "{}",
            err(&jsbsim, d)
        );
        let transition = format!("{VALID}\n[transition]\nfrom = \"10 mph\"\nto = \"16 mph\"\nstart_s = 1\nduration_s = 5\n");
        assert!(err(&transition, d).contains("schedule"));
        let design_lqr_seed = VALID.replace(
            "kind = \"paper\"\nname = \"DEFC\"",
            "kind = \"design\"\nmethod = \"LQR1\"\nmodel = \"paper-10mph.json\"\nseed = 1",
        );
        assert!(err(&design_lqr_seed, d).contains("only DE"));
        let design_de = design_lqr_seed.replace("LQR1", "DE");
        let s = load(&design_de, d).unwrap();
        assert!(matches!(
            s.controller,
            ControllerSpec::Design {
                method: DesignMethod::De,
                seed: Some(1),
                ..
            }
        ));
        // A renamed copy of the paper model is accepted with a warning.
        let text = std::fs::read_to_string(d.join("paper-10mph.json"))
            .unwrap()
            .replace("\"paper-10mph\"", "\"other\"");
        std::fs::write(d.join("other.json"), text).unwrap();
        let s = load(&VALID.replace("paper-10mph.json", "other.json"), d).unwrap();
        assert_eq!(s.warnings.len(), 1, "{:?}", s.warnings);
    }

    #[test]
    fn transition_ramps_between_speeds() {
        let t = Transition {
            from: "4 mph".parse().unwrap(),
            to: "16 mph".parse().unwrap(),
            start_s: 1.0,
            duration_s: 6.0,
        };
        assert_eq!(t.speed_mps(0.0), 4.0 * 0.44704);
        // Half-way: 10 mph.
        assert!((t.speed_mps(4.0) - 10.0 * 0.44704).abs() < 1e-12);
        assert_eq!(t.speed_mps(100.0), 16.0 * 0.44704);
    }

    /// Fuzz inputs per proptest (the default 256 would be slow on the
    /// shared machine for little extra coverage).
    const FUZZ_CASES: u32 = 2000;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(FUZZ_CASES))]

        /// Arbitrary text never panics the loader.
        #[test]
        fn arbitrary_text_never_panics(text in ".{0,400}") {
            let _ = load(&text, shared_model_dir());
        }

        /// Mutations of a valid scenario (a byte range replaced by random
        /// text, or a line dropped) never panic the loader.
        #[test]
        fn mutated_scenarios_never_panic(
            start in 0usize..VALID.len(),
            len in 0usize..20,
            insert in "[ -~\n]{0,12}",
            drop_line in proptest::option::of(0usize..40),
        ) {
            let mut text: String = VALID.to_string();
            let end = (start + len).min(text.len());
            text.replace_range(start..end, &insert);
            if let Some(l) = drop_line {
                text = text.lines().enumerate().filter(|(i, _)| *i != l).map(|(_, s)| s).collect::<Vec<_>>().join("\n");
            }
            let _ = load(&text, shared_model_dir());
        }
    }
}
