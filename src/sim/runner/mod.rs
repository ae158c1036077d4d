//! The closed-loop runner: a [`Plant`] flown by a [`ControlLaw`] in lockstep,
//! frame by frame, with the run's disturbances, sensors and transition, the
//! linear predictions stepped alongside (open loop with the plant's
//! commands, and closed loop: [`crate::sim::closed_loop`]), divergence
//! checks, and a
//! [`Recorder`] told about every frame and event.
//!
//! The runner has its own types for what it flies ([`RunSetup`] and the
//! disturbances, sensor model, transition and limits in it); the scenario file
//! (`crate::sim::scenario`) produces them, the runner does not read it.
//!
//! - [`plant`]      — the [`Plant`] trait and the linear model as one;
//! - [`record`]     — the [`Recorder`] trait, what it is told ([`RunLayout`],
//!   [`FrameRecord`], [`RunEvent`], [`StopReason`]);
//! - [`setup`]      — [`RunSetup`], the [`Prediction`] to step alongside;
//! - [`predictor`]  — the prediction bound to the plant's fields, its errors;
//! - [`events`]     — gusts, doublets, the transition, saturation events;
//! - [`divergence`] — when a run counts as diverged;
//! - [`sensor`]     — the sensor model: what the law sees of the state;
//! - [`lockstep`]   — the run loop ([`run`]).
//!
//! [`ControlLaw`]: crate::sim::law::ControlLaw

pub mod divergence;
pub mod events;
pub mod lockstep;
pub mod plant;
pub mod predictor;
pub mod record;
pub mod sensor;
pub mod setup;

pub use divergence::DivergenceLimits;
pub use events::{Disturbance, Transition};
pub use lockstep::{run, RunError, RunSummary};
pub use plant::{LinearPlantSim, Plant, PlantError};
pub use predictor::PredictionError;
pub use record::{
    FrameRecord, NullRecorder, Recorder, RecorderError, RunEvent, RunLayout, StopReason,
};
pub use sensor::{NoiseSpec, SensorBase, SensorChannel, SensorSpec};
pub use setup::{Prediction, RunSetup};
