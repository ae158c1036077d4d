//! Control numerics: capped eigenvalue solvers, the matrix exponential and
//! zero-order-hold discretization, the continuous and discrete algebraic
//! Riccati equations and LQR, the discrete Lyapunov equation, the H∞ norm
//! and complex stability radius (continuous and discrete), and closed-loop
//! pole regions.
//!
//! Names follow python-control where it has one (`care`, `lqr`). Every
//! routine validates its inputs (shape, finiteness) and returns a
//! [`ControlError`] instead of panicking, producing a NaN or looping forever.
//!
//! Files: `eig` (eigenvalues via nalgebra's capped Schur), `hqr` (the
//! allocation-free eigenvalue-only fast path), `care`, `dare`, `dlyap`
//! (the discrete Lyapunov equation, a noise covariance), `lqr`
//! (`lqr`, `dlqr`), `gain`
//! (σ_max of the perturbation channel at one frequency), `hermitian` (its
//! λ_max kernel), `scalar` (the real/complex entries those two are generic
//! over), `hinf` (H∞ norm, stability radius), `dhinf` (their discrete
//! counterparts over the unit circle), `region` (the pole wedge and disk,
//! in the s- and the z-plane), `expm` (the matrix exponential), `zoh`
//! (exact zero-order-hold discretization), `margins` (gain and delay
//! margins of a sampled loop), `error`.

pub mod care;
pub mod dare;
pub mod dhinf;
pub mod dlyap;
pub mod eig;
pub mod error;
pub mod expm;
pub mod gain;
pub mod hermitian;
pub mod hinf;
pub mod hqr;
pub mod lqr;
pub mod margins;
#[cfg(test)]
pub(crate) mod paper_data;
#[cfg(test)]
pub(crate) mod reference;
pub mod region;
mod scalar;
pub mod zoh;

pub use care::care;
pub use dare::dare;
pub use dhinf::{
    discrete_hinf_norm, discrete_stability_radius, DiscreteHinfNorm, DiscreteHinfWorkspace,
    NormSearch, RadiusSearch,
};
pub use dlyap::dlyap;
pub use eig::{eigenvalues, eigenvalues_fixed, spectral_abscissa};
pub use error::ControlError;
pub use expm::{expm, ExpmError};
pub use gain::{gain_at, FrequencyGain};
pub use hinf::{hinf_norm, stability_radius, HinfNorm, HinfWorkspace};
pub use hqr::{eigenvalues_in_place, Balancing};
pub use lqr::{dlqr, lqr, Lqr};
pub use region::{damping_ratio, s_of_z, RegionCheck, Wedge};
pub use zoh::{zoh, ZohError};
