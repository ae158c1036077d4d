//! Linear simulation, scenarios, gain schedules, the control law and the
//! closed-loop runner.
//!
//! - [`quantity`] — numbers with units as scenario files write them.
//! - [`linear`]   — exact ZOH discretization and the discrete linear plant.
//! - [`fields`]   — plant field names and the model-signal → field map.
//! - [`schedule`] — the gain-schedule file and interpolation on airspeed.
//! - [`law`]      — the control law, actuator limits, held lateral commands.
//! - [`scenario`] — the scenario TOML format and its checks.
//! - [`metrics`]  — settling time, overshoot, peaks, saturation time.
//! - [`runner`]   — the Plant and Recorder traits, the linear plant, the closed-loop run.

pub mod fields;
pub mod law;
pub mod linear;
pub mod metrics;
pub mod quantity;
pub mod runner;
pub mod scenario;
pub mod schedule;
