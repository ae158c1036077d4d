//! The JSBSim host as a [`Plant`]: a [`BlockingSession`] started at the
//! scenario's frame rate, trimmed at its speed, stepped in lockstep.
//!
//! Fields are the host's own (`u_mps`, ..., `delta_coll_rad`, ...), so the
//! control law's field map is the one place model signals meet JSBSim
//! properties (the host maps fields to properties, `scripts/jsbsim_host.py`).
//!
//! Plant perturbations (a sweep's `plant.*`): the host is trimmed with the
//! perturbation and every reset carries it, so a run starts at the
//! perturbed plant's own equilibrium ([`JsbsimPlant::retrim`] moves a
//! running host to another speed or perturbation). The controller does not
//! follow the perturbation: the lateral stabilizer of a perturbed plant is
//! designed on the unperturbed plant's linearization at the same speed
//! ([`JsbsimPlant::nominal_linearize_full`]), as the longitudinal gains
//! under study are, so a Monte Carlo over the plant flies one controller.
//!
//! Wind: [`Plant::set_wind_body`] is the protocol's `wind` request: the
//! body-axis gust becomes a constant NED wind in JSBSim's atmosphere, set
//! in the body axes of the moment it starts.

use crate::link::linear::{full_model, Provenance};
use crate::link::protocol::{Commands, HelloReply, COMMAND_FIELDS};
use crate::link::{
    BlockingSession, HostConfig, HostTrim, LinkError, PlantPerturbation, Timeouts, TrimRequest,
};
use crate::model::{LinearModel, ModelError, OperatingPoint};
use crate::sim::runner::{Plant, PlantError};
use std::process::ExitStatus;
use thiserror::Error;

/// Trim tolerance on the largest body acceleration (m/s², rad/s²): a
/// residual of 1e-7 drifts the speed by 1 µm/s per second, nothing against
/// a 5 mph offset; the host's default 1e-9 is not reached at every frame
/// rate (at 4 kHz the trim stalls near 4e-9).
pub const TRIM_TOL: f64 = 1e-7;

/// Why the JSBSim plant refused or stopped.
#[derive(Debug, Error)]
pub enum JsbsimError {
    #[error("the full linearization at the trim: {0}")]
    Model(#[from] ModelError),
}

/// Nominal linearizations a host keeps ([`JsbsimPlant::nominal_linearize_full`]):
/// a sweep over the plant at a few trim speeds, in any order, linearizes
/// each speed once.
const NOMINAL_MODELS_KEPT: usize = 8;

/// A trimmed JSBSim host.
#[derive(Debug)]
pub struct JsbsimPlant {
    session: BlockingSession,
    trim: HostTrim,
    state_fields: Vec<String>,
    command_fields: Vec<String>,
    commands: Commands,
    perturbation: PlantPerturbation,
    /// The unperturbed plant's full linearizations and the speeds they are
    /// at (`nominal_linearize_full`), the latest [`NOMINAL_MODELS_KEPT`].
    nominal_full: Vec<(f64, LinearModel)>,
}

impl JsbsimPlant {
    /// Starts the host and trims it at `speed_mps` (level flight) with
    /// `perturbation` (which the caller checked with
    /// [`PlantPerturbation::validate`]; the host refuses it otherwise).
    pub fn start(
        config: &HostConfig,
        timeouts: Timeouts,
        speed_mps: f64,
        perturbation: &PlantPerturbation,
    ) -> Result<Self, LinkError> {
        let mut session = BlockingSession::connect(config, timeouts)?;
        let trim = trim(&mut session, speed_mps, perturbation)?;
        let info = session.info();
        Ok(JsbsimPlant {
            state_fields: info.state_fields.clone(),
            command_fields: info.command_fields.clone(),
            commands: trim.commands,
            session,
            trim,
            perturbation: *perturbation,
            nominal_full: Vec::new(),
        })
    }

    /// Trims the running host anew, at `speed_mps` with `perturbation`,
    /// unless that is already its trim.
    pub fn retrim(
        &mut self,
        speed_mps: f64,
        perturbation: &PlantPerturbation,
    ) -> Result<(), LinkError> {
        if self.trim.reply.speed_mps == speed_mps && self.perturbation == *perturbation {
            return Ok(());
        }
        self.trim = trim(&mut self.session, speed_mps, perturbation)?;
        self.commands = self.trim.commands;
        self.perturbation = *perturbation;
        Ok(())
    }

    /// The plant perturbation the host is trimmed with and reset to.
    pub fn perturbation(&self) -> &PlantPerturbation {
        &self.perturbation
    }

    pub fn info(&self) -> &HelloReply {
        self.session.info()
    }

    /// The host's trim: the run's operating point.
    pub fn trim(&self) -> &HostTrim {
        &self.trim
    }

    /// The trim state in state-field order.
    pub fn trim_state(&self) -> &[f64] {
        &self.trim.reply.state
    }

    /// The full linearization about the trim, as a model.
    pub fn linearize_full(
        &mut self,
        operating_point: OperatingPoint,
    ) -> Result<LinearModel, PlantError> {
        self.linearize_named(operating_point, "jsbsim-flown-trim-full", "the run's trim")
    }

    /// The host's linearization about its current trim, named `name` and
    /// said to be about `about`.
    fn linearize_named(
        &mut self,
        operating_point: OperatingPoint,
        name: &str,
        about: &str,
    ) -> Result<LinearModel, PlantError> {
        let reply = self.session.linearize().map_err(host)?;
        let provenance = Provenance {
            name: name.into(),
            source: format!(
                "heli run: JSBSim {} host's linearization about {about}",
                self.info().jsbsim
            ),
            operating_point,
            notes: None,
        };
        full_model(&reply, &provenance).map_err(|e| host(JsbsimError::Model(e)))
    }

    /// The unperturbed plant's full linearization at the trim's speed: the
    /// flown trim's own ([`Self::linearize_full`]) on a nominal plant; on a
    /// perturbed one the host is trimmed nominal, linearized and trimmed
    /// back (the same trim, bit for bit: a trim depends on its request
    /// alone), once per speed, and the model kept for the next cases
    /// ([`NOMINAL_MODELS_KEPT`]).
    pub fn nominal_linearize_full(
        &mut self,
        operating_point: OperatingPoint,
    ) -> Result<LinearModel, PlantError> {
        if self.perturbation.is_nominal() {
            return self.linearize_full(operating_point);
        }
        let speed_mps = self.trim.reply.speed_mps;
        if let Some((_, model)) = self.nominal_full.iter().find(|(at, _)| *at == speed_mps) {
            return Ok(model.clone());
        }
        let flown = self.perturbation;
        self.retrim(speed_mps, &PlantPerturbation::NOMINAL)
            .map_err(host)?;
        let model = self.linearize_named(
            operating_point,
            "jsbsim-nominal-trim-full",
            "the unperturbed plant's trim at the run's speed",
        );
        self.retrim(speed_mps, &flown).map_err(host)?;
        let model = model?;
        if self.nominal_full.len() == NOMINAL_MODELS_KEPT {
            self.nominal_full.remove(0);
        }
        self.nominal_full.push((speed_mps, model.clone()));
        Ok(model)
    }

    /// Says goodbye and reaps the host.
    pub fn close(self) -> Result<ExitStatus, LinkError> {
        self.session.bye()
    }
}

/// The run's trim: level flight at `speed_mps`, [`TRIM_TOL`], on the
/// perturbed plant (a nominal one is not sent: the request of a plain run
/// stays what it was).
fn trim(
    session: &mut BlockingSession,
    speed_mps: f64,
    perturbation: &PlantPerturbation,
) -> Result<HostTrim, LinkError> {
    session.trim(&TrimRequest {
        tol: Some(TRIM_TOL),
        perturbation: (!perturbation.is_nominal()).then_some(*perturbation),
        ..TrimRequest::at(speed_mps)
    })
}

fn host(e: impl std::error::Error + Send + Sync + 'static) -> PlantError {
    PlantError::Host(Box::new(e))
}

impl Plant for JsbsimPlant {
    fn state_fields(&self) -> &[String] {
        &self.state_fields
    }

    fn command_fields(&self) -> &[String] {
        &self.command_fields
    }

    fn reset(&mut self, offsets: &[f64]) -> Result<Vec<f64>, PlantError> {
        let pairs: Vec<(&str, f64)> = self
            .state_fields
            .iter()
            .zip(offsets)
            .filter(|(_, v)| **v != 0.0)
            .map(|(f, v)| (f.as_str(), *v))
            .collect();
        let perturbation = (!self.perturbation.is_nominal()).then_some(&self.perturbation);
        let state = self
            .session
            .reset_perturbed(&pairs, None, perturbation)
            .map_err(host)?;
        Ok(state.x.clone())
    }

    fn send_step(&mut self, k: u64, commands: &[f64]) -> Result<(), PlantError> {
        if commands.len() != COMMAND_FIELDS.len() {
            return Err(PlantError::Shape {
                what: "commands",
                found: commands.len(),
                expected: COMMAND_FIELDS.len(),
            });
        }
        self.commands.copy_from_slice(commands);
        self.session.send_step(k, &self.commands).map_err(host)
    }

    fn receive_step(&mut self) -> Result<Vec<f64>, PlantError> {
        let state = self.session.receive_step().map_err(host)?;
        Ok(state.x.clone())
    }

    fn set_wind_body(&mut self, u_mps: f64, w_mps: f64) -> Result<(), PlantError> {
        self.session.wind(u_mps, w_mps).map_err(host)?;
        Ok(())
    }
}
