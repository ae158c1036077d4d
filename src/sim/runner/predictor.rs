//! The linear prediction stepped alongside the plant: the model's response
//! to the commands the plant actually received (read back through the
//! model's own input map), in deviation coordinates about the run's
//! operating point: the plant's own trim (its reset state minus the
//! offsets) and the commands the law gives at zero error. The model's own
//! trim is not used, so a 10 mph model predicts a 4 mph run about the 4 mph
//! trim, as the paper's perturbed-plant test does. It starts from the same
//! offsets, has its own input delay (JSBSim applies a new control one frame
//! late, or the rigid body one integration step late when the host steps
//! JSBSim several times per frame: [`super::Prediction::lag`]), and feels the same wind when the model has `u` and `w`. Its error
//! is reported per model state as the largest |true − predicted|.

use super::lockstep::RunError;
use super::setup::Prediction;
use crate::sim::fields::FieldMap;
use crate::sim::linear::LinearPlant;
use crate::units::PhysUnit;
use nalgebra::{DMatrix, DVector};

/// Largest |true − predicted| of one prediction state over the run.
#[derive(Debug, Clone, PartialEq)]
pub struct PredictionError {
    pub state: String,
    pub unit: PhysUnit,
    pub max_abs: f64,
}

/// The prediction bound to the plant's fields.
pub(super) struct Predictor {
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
    pub(super) fn new(
        p: &Prediction,
        dt_s: f64,
        fields: (&[String], &[String]),
        offsets: &[f64],
        trim_state: &[f64],
        trim_commands: &[f64],
    ) -> Result<Self, RunError> {
        let (state_fields, command_fields) = fields;
        let m = &p.model;
        let e = m.wind_inputs();
        let has_wind = e.is_some();
        let e = e.unwrap_or_else(|| DMatrix::zeros(m.n(), 0));
        let mut plant = LinearPlant::with_lag(&m.a, &m.b, &e, dt_s, p.delay_frames, &p.lag)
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
            units: m.state_units(),
        })
    }

    /// The predicted absolute state, per model state.
    pub(super) fn predicted(&self) -> Vec<f64> {
        (self.plant.x() + &self.x_trim).iter().copied().collect()
    }

    /// Takes the true `state` (per plant field) into the largest errors.
    pub(super) fn compare(&mut self, state: &[f64]) {
        let truth = self.states.to_model(state);
        let predicted = self.predicted();
        for ((e, t), p) in self.max_err.iter_mut().zip(truth).zip(predicted) {
            *e = e.max((t - p).abs());
        }
    }

    /// Steps the prediction with the commands the plant received.
    pub(super) fn step(&mut self, commands: &[f64], wind: [f64; 2]) -> Result<(), RunError> {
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

    pub(super) fn errors(&self) -> Vec<PredictionError> {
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
