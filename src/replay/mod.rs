//! Replaying a run log offline: how far the plant's error states
//! (`/controller` `x_err`) were from the linear prediction logged beside
//! them, and from a fresh re-simulation of any linear model.
//!
//! - [`compare`] — per-state metrics between two aligned series (RMS,
//!   largest |error| and its time, normalized RMS error).
//! - [`resim`] — a model re-simulated from the logged offset and commands.
//! - `error` — [`ReplayError`].
//!
//! Series are aligned by frame number `k`, so a file cut between a frame's
//! messages compares the frames every series has.

pub mod compare;
mod error;
pub mod resim;

pub use compare::{align, state_error, StateError};
pub use error::ReplayError;
pub use resim::resimulate;

use crate::log::{PlantKind, RunData, Series};
use crate::model::LinearModel;
use crate::sim::fields::parse_field;

/// What the plant's error states are compared with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Against {
    /// The prediction the run logged (`/linear/prediction`).
    Prediction,
    /// A model re-simulated by [`resimulate`].
    Model,
}

impl Against {
    pub fn name(self) -> &'static str {
        match self {
            Against::Prediction => "prediction",
            Against::Model => "model",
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

/// `x_err.<state>` against `other`'s columns (named by log model states).
fn compare_with(
    run: &RunData,
    against: Against,
    model: Option<String>,
    delay_frames: Option<usize>,
    other: &Series,
) -> Comparison {
    let design = resim::logged_design_model(run);
    let pairs = align(&run.controller.k, &other.k);
    let t_s: Vec<f64> = pairs.iter().map(|&(i, _)| run.controller.t_s[i]).collect();
    let states = other
        .names
        .iter()
        .zip(&other.columns)
        .filter_map(|(name, col)| {
            let truth = run.controller.column(&format!("x_err.{name}"))?;
            let x: Vec<f64> = pairs.iter().map(|&(i, _)| truth[i]).collect();
            let y: Vec<f64> = pairs.iter().map(|&(_, j)| col[j]).collect();
            // A name without a unit suffix (the logged model states are
            // plain `u`, `w`, ...) has the unit of the logged design model.
            let unit = parse_field(name).map(|(_, u)| u).or_else(|| {
                design
                    .as_ref()?
                    .states
                    .iter()
                    .find(|s| &s.name == name)
                    .map(|s| s.unit)
            });
            Some(state_error(name, unit, &t_s, &x, &y))
        })
        .collect();
    Comparison {
        against,
        model,
        delay_frames,
        frames: pairs.len(),
        states,
    }
}

/// The plant's error states against the logged linear prediction.
pub fn compare_prediction(run: &RunData) -> Comparison {
    compare_with(run, Against::Prediction, None, None, &run.prediction)
}

/// The plant's error states against `model` re-simulated from the log with
/// an input delay of `delay_frames`.
pub fn compare_model(
    run: &RunData,
    model: &LinearModel,
    delay_frames: usize,
) -> Result<Comparison, ReplayError> {
    let sim = resimulate(run, model, delay_frames)?;
    Ok(compare_with(
        run,
        Against::Model,
        Some(model.name.clone()),
        Some(delay_frames),
        &sim,
    ))
}

/// The prediction delay the run used, read from its scenario text with the
/// scenario format's defaults (`src/sim/scenario/mod.rs`):
/// `run.prediction_delay_frames` if given, else 1 on JSBSim (a control acts
/// one frame late) and the linear plant's `plant.input_delay_frames`
/// (default 0) on a linear plant.
pub fn default_delay_frames(run: &RunData) -> usize {
    let table = run
        .scenario
        .as_ref()
        .and_then(|s| s.text.parse::<toml::Table>().ok())
        .unwrap_or_default();
    let frames = |section: &str, key: &str| {
        table
            .get(section)
            .and_then(|s| s.get(key))
            .and_then(toml::Value::as_integer)
            .and_then(|v| usize::try_from(v).ok())
    };
    frames("run", "prediction_delay_frames").unwrap_or(match run.setup.plant_kind {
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
