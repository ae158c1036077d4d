//! Linear simulation, scenarios, gain schedules, the control law and the
//! closed-loop runner.
//!
//! - [`quantity`] — numbers with units as scenario files write them.
//! - [`linear`]   — exact ZOH discretization and the discrete linear plant.

pub mod linear;
pub mod quantity;
