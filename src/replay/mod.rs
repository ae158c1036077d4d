//! Replaying a run log offline: how far the plant's error states
//! (`/controller` `x_err`) were from the linear prediction logged beside
//! them, and from a fresh re-simulation of any linear model.
//!
//! - [`compare`] — per-state metrics between two series, accumulated
//!   frame by frame (RMS, largest |error| and its time, normalized RMS
//!   error).
//! - [`resim`] — a model re-simulated from the logged offset and commands.
//! - [`stream`] — [`replay_log`]: the whole replay, streamed through the
//!   log once, in memory that does not grow with the log's length.
//! - `paired` — two series paired frame by frame as they stream.
//! - `error` — [`ReplayError`].

pub mod compare;
mod error;
mod paired;
pub mod resim;
pub mod stream;

pub use compare::{ErrorSums, StateError};
pub use error::ReplayError;
pub use paired::MAX_LEAD_FRAMES;
pub use resim::Resim;
pub use stream::{replay_log, Replayed};

use crate::log::{PlantKind, RunMetadata, ScenarioText};

/// What the plant's error states are compared with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Against {
    /// The prediction the run logged (`/linear/prediction`).
    Prediction,
    /// A model re-simulated by [`Resim`].
    Model,
    /// The closed-loop prediction the run logged (`/linear/closed_loop`,
    /// log schema 1.3): the design model closed with the same law.
    ClosedLoop,
}

impl Against {
    pub fn name(self) -> &'static str {
        match self {
            Against::Prediction => "prediction",
            Against::Model => "model",
            Against::ClosedLoop => "closed_loop",
        }
    }
}

/// One comparison of the plant's error states with another series.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    pub against: Against,
    /// The re-simulated model's name.
    pub model: Option<String>,
    /// The re-simulation's input delay.
    pub delay_frames: Option<usize>,
    /// Frames both series have.
    pub frames: usize,
    pub states: Vec<StateError>,
}

/// A state whose normalized error is above the tolerance, or undefined.
#[derive(Debug, Clone, PartialEq)]
pub struct Exceedance {
    pub against: Against,
    pub model: Option<String>,
    pub state: String,
    pub nrmse: Option<f64>,
}

/// The prediction delay the run used, read from its scenario text with the
/// scenario format's defaults (`src/sim/scenario/mod.rs`):
/// `run.prediction_delay_frames` if given, else 1 on JSBSim (a control acts
/// one frame late) and the linear plant's `plant.input_delay_frames`
/// (default 0) on a linear plant.
pub fn default_delay_frames(setup: &RunMetadata, scenario: Option<&ScenarioText>) -> usize {
    let table = scenario
        .and_then(|s| s.text.parse::<toml::Table>().ok())
        .unwrap_or_default();
    let frames = |section: &str, key: &str| {
        table
            .get(section)
            .and_then(|s| s.get(key))
            .and_then(toml::Value::as_integer)
            .and_then(|v| usize::try_from(v).ok())
    };
    frames("run", "prediction_delay_frames").unwrap_or(match setup.plant_kind {
        PlantKind::Jsbsim => 1,
        PlantKind::Linear => frames("plant", "input_delay_frames").unwrap_or(0),
    })
}

/// Every state whose normalized error exceeds `tol` or is undefined while
/// it has an error (a constant logged signal cannot normalize an error).
pub fn exceeding(comparisons: &[Comparison], tol: f64) -> Vec<Exceedance> {
    comparisons
        .iter()
        .flat_map(|c| {
            c.states
                .iter()
                .filter(|s| match s.nrmse {
                    Some(n) => n > tol,
                    None => s.rms.is_some(),
                })
                .map(|s| Exceedance {
                    against: c.against,
                    model: c.model.clone(),
                    state: s.name.clone(),
                    nrmse: s.nrmse,
                })
        })
        .collect()
}
