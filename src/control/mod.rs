//! Control numerics: capped eigenvalue solvers, the continuous algebraic
//! Riccati equation and LQR, the H∞ norm and complex stability radius, and
//! closed-loop pole regions.
//!
//! Names follow python-control where it has one (`care`, `lqr`). Every
//! routine validates its inputs (shape, finiteness) and returns a
//! [`ControlError`] instead of panicking, producing a NaN or looping forever.

pub mod eig;
pub mod hermitian;
pub mod hinf;
pub mod hqr;
pub mod error;
pub mod gain;

pub use eig::{eigenvalues, eigenvalues_fixed, spectral_abscissa};
pub use error::ControlError;

pub mod care;
pub mod lqr;
pub mod region;

pub use care::care;
pub use lqr::{lqr, Lqr};
pub use region::{damping_ratio, RegionCheck, Wedge};
pub use gain::{gain_at, FrequencyGain};
pub use hinf::{hinf_norm, stability_radius, HinfNorm, HinfWorkspace};
