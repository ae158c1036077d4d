//! The paper's controller design: the constrained optimization of Table I
//! as an [`optim::Problem`](crate::optim::Problem), the LQR baselines, the
//! printed gains, and the gains file that carries a design to other tools.
//!
//! - [`paper`]   — the paper's constants (weights, Table II–IV).
//! - [`problem`] — `max r_c(A − BK, E, H)` s.t. poles in the wedge, as a DE problem.
//! - [`study`]   — LQR1/LQR2/DEFC/DE on one model, each assessed alike.
//! - [`gains`]   — the gains file format.
//! - [`schedule`] — the DE gain schedule with stably interpolating neighbours (`heli schedule`).

pub mod gains;
pub mod paper;
pub mod problem;
pub mod schedule;
pub mod study;

pub use gains::{GainsError, GainsFile};
pub use problem::GainProblem;
pub use study::{
    analyze, baseline_controllers, de_design, paper_lqr, ControllerReport, DeDesign, DeOutcome,
    DesignError, PaperLqr,
};
