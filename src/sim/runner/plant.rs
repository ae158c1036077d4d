//! The plant a run flies, as the runner sees it ([`Plant`]), and the linear
//! model as one ([`LinearPlantSim`]).
//!
//! [`LinearPlantSim`]: absolute states are trim + deviation (the model's
//! trim, or zeros when it has none); its fields are the model's names with
//! unit suffixes ([`crate::sim::fields`]). Wind enters through the model's
//! wind inputs ([`LinearModel::wind_inputs`]): the linearization's own
//! `b_wind` when the model has one, else air-relative velocity, `x' =
//! A (x − W) + B u` where `W` puts the wind into the `u` and `w` slots, i.e.
//! `−A[:, {u,w}]`. On the paper's printed model this applies to column 2
//! what is labelled `w` but behaves as `q` (the printed A's second column
//! does not couple like a heave velocity); a gust there is a test of the
//! plumbing, not of physics.

use crate::model::LinearModel;
use crate::sim::fields::field_name;
use crate::sim::linear::{LinearError, LinearPlant, SubstepLag};
use nalgebra::{DMatrix, DVector};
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

/// A linear model stepped as a [`Plant`], about its trim.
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
        Self::with_lag(model, dt_s, input_delay_frames, &SubstepLag::default())
    }

    /// As [`LinearPlantSim::new`], with the input's `lag` on some states.
    pub fn with_lag(
        model: &LinearModel,
        dt_s: f64,
        input_delay_frames: usize,
        lag: &SubstepLag,
    ) -> Result<Self, PlantError> {
        let e = model
            .wind_inputs()
            .unwrap_or_else(|| DMatrix::zeros(model.n(), 0));
        let plant = LinearPlant::with_lag(&model.a, &model.b, &e, dt_s, input_delay_frames, lag)?;
        let (x_trim, u_trim) = trim_of(model);
        let names = |signals: &[crate::model::Signal]| {
            signals
                .iter()
                .map(|s| field_name(&s.name, s.unit))
                .collect()
        };
        Ok(LinearPlantSim {
            wind: DVector::zeros(e.ncols()),
            plant,
            x_trim,
            u_trim,
            state_fields: names(&model.states),
            command_fields: names(&model.inputs),
        })
    }

    /// The trim state, per state field (what fixed gains regulate to).
    pub fn trim_state(&self) -> &[f64] {
        self.x_trim.as_slice()
    }

    /// The trim commands, per command field.
    pub fn trim_commands(&self) -> &[f64] {
        self.u_trim.as_slice()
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::zoh;

    fn paper_model() -> LinearModel {
        LinearModel::load(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/aircraft/xcell60/linear/paper-10mph.json"
        ))
        .unwrap()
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
        let (ad, _) = zoh(&model.a, &model.b, dt).unwrap();
        let w = DVector::from_column_slice(&[-2.0, 0.0, 0.0, 0.0, 0.0]);
        let expect = (DMatrix::identity(5, 5) - ad) * w;
        for (got, want) in x.iter().zip(expect.iter()) {
            // Two exponentials of the same matrix: rounding only.
            assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        }
    }
}
