//! Everything about a run except the plant and the law ([`RunSetup`]), in
//! the runner's own types: the file format that describes a run
//! (`crate::sim::scenario`) produces it, the runner never reads that format.

use super::divergence::DivergenceLimits;
use super::events::{Disturbance, Transition};
use super::lockstep::RunError;
use super::sensor::SensorSpec;
use crate::model::LinearModel;
use crate::sim::fields::{field_name, parse_field};
use crate::sim::linear::SubstepLag;
use crate::units::Quantity;

/// A linear prediction to step alongside the plant.
#[derive(Debug, Clone, PartialEq)]
pub struct Prediction {
    pub model: LinearModel,
    pub delay_frames: usize,
    /// A lag of some model states within the frame, after the delay.
    pub lag: SubstepLag,
}

impl Prediction {
    /// The model's state fields (names with unit suffixes).
    pub fn fields(&self) -> Vec<String> {
        self.model
            .states
            .iter()
            .map(|s| field_name(&s.name, s.unit))
            .collect()
    }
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
    /// What the law sees of the state.
    pub sensors: SensorSpec,
    pub transition: Option<Transition>,
    pub limits: DivergenceLimits,
    pub prediction: Option<Prediction>,
}

/// The value of `q` in the unit of the plant field `<name>_<unit>` of the
/// same dimension, and that field's index.
pub(super) fn bind(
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
