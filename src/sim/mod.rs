//! Linear simulation, scenarios, gain schedules, the control law and the
//! closed-loop runner.
//!
//! - [`linear`]   — the discrete linear plant (ZOH from [`crate::control::zoh`]).
//! - [`fields`]   — plant field names and the model-signal → field map.
//! - [`schedule`] — the gain-schedule file and interpolation on airspeed.
//! - [`law`]      — the control law, actuator limits, held lateral commands.
//! - [`integrator`] — the law's integrators (integral action) and their anti-windup.
//! - [`scenario`] — the scenario TOML format and its checks.
//! - [`metrics`]  — settling time, overshoot, peaks, saturation time.
//! - [`limit_cycle`] — chatter between the actuator stops, sustained oscillation.
//! - [`runner`]   — the closed-loop run: plant, recording, set-up, predictor,
//!   events, divergence, the sensor model, the loop.
//! - [`closed_loop`] — the prediction model flown by the same law, and its error.
//! - [`delayed`]  — a plant with extra input delay (delay-margin trials).
//!
//! # Flying a scenario
//!
//! 1. [`scenario::Scenario::load`] checks everything that can be checked
//!    without the design module (files, units, kinds, combinations).
//! 2. The controller: `heli::run::resolve` turns every kind (`paper`,
//!    `schedule`, `design`, `gains`) into signals + [`law::Controller`]
//!    about the flown trim.
//! 3. The plant: [`runner::LinearPlantSim`] for `linear`, the JSBSim link
//!    adapted to [`runner::Plant`] for `jsbsim`.
//! 4. [`law::ControlLaw::new`] binds a [`law::LawSpec`] (controller, held
//!    lateral commands, optional stabilizer, limits from
//!    [`scenario::ActuatorLimitText::bind`]) to the plant's fields.
//! 5. [`runner::run`] with [`scenario::Scenario::run_setup`] and a
//!    [`runner::Recorder`] (the MCAP writer, or [`runner::NullRecorder`]).

pub mod closed_loop;
pub mod delayed;
pub mod fields;
pub mod integrator;
pub mod law;
pub mod limit_cycle;
pub mod linear;
pub mod metrics;
pub mod runner;
pub mod scenario;
pub mod schedule;
