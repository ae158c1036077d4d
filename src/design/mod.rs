//! The paper's controller design: the constrained optimization of Table I
//! as an [`optim::Problem`](crate::optim::Problem), the LQR baselines, the
//! printed gains, and the gains file that carries a design to other tools.
//!
//! - [`paper`]   — the paper's constants (weights, Table II–IV).
//! - [`problem`] — `max r_c(A − BK, E, H)` s.t. poles in the wedge, as a DE problem.
//! - [`point`]   — one model's loop, continuous or discrete (rate, delay, servos).
//! - [`integral`] — a model augmented with the integral of the speed error.
//! - [`reduced`] — a servo model's design states with the servos at steady state.
//! - [`noise`]   — the servo command rate that sensor noise drives, and its bound.
//! - [`robust`]  — `max min_i robustness_i` over design points, s.t. the region at each.
//! - [`preset`]  — the named robust design `DE-robust` and its defaults.
//! - [`defaults`] — DE's bound and region per design model, so that defaults fly.
//! - [`study`]   — LQR1/LQR2/DEFC/DE on one model, each assessed alike.
//! - [`gains`]   — the gains file format.
//! - [`schedule`] — the DE gain schedule with stably interpolating neighbours (`heli schedule`).

pub mod defaults;
pub mod gains;
pub mod integral;
pub mod noise;
pub mod paper;
pub mod point;
pub mod preset;
pub mod problem;
pub mod reduced;
pub mod robust;
pub mod schedule;
pub mod study;

pub use gains::{GainsError, GainsFile};
pub use problem::GainProblem;
pub use study::{
    analyze, analyze_points, baseline_controllers, de_design, design_points, paper_dlqr, paper_lqr,
    point_baselines, robust_de_design, ControllerReport, DeDesign, DeOutcome, DesignError,
    PaperLqr, PointReport,
};
