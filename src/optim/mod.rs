//! Differential evolution (DE) over a generic box-bounded, constrained
//! minimization problem, with observers for progress and history.
//!
//! The problem side ([`Problem`], [`Evaluation`]) is apart from the solver
//! ([`DifferentialEvolution`]); nothing here knows about control. A problem
//! maps a vector inside its box to a cost and a total constraint violation;
//! the solver minimizes the cost subject to zero violation.
//!
//! # Algorithm
//!
//! Classic DE (Storn & Price 1997) with the strategies DE/rand/1/bin and
//! DE/best/1/bin, binomial crossover with one guaranteed mutant component,
//! bounce-back bound handling, and generation-synchronous ("deferred")
//! updating: every trial of a generation is built from the same population,
//! then all are evaluated, then all are selected. Details in [`de`] and in
//! the `variation` module.
//!
//! # Constraints: feasibility rules
//!
//! Selection and "best" use Deb's feasibility rules: a feasible vector beats
//! an infeasible one; two feasible vectors compare by cost; two infeasible
//! ones by total violation; on a tie the trial wins (`≤`, as in
//! Storn–Price). A NaN or infinite cost or violation is the worst possible
//! evaluation; a negative violation reads as 0. See [`Evaluation`].
//!
//! # Early rejection
//!
//! [`Problem::evaluate_against`] may stop evaluating a trial once it has
//! *proved*, from lower bounds of the cost and violation, that the trial
//! loses to the incumbent it competes with. The solver keeps such a result
//! only if the bounds really lose under the feasibility rules (otherwise it
//! evaluates exactly), so the run is identical to one with exact evaluations.
//!
//! # Determinism
//!
//! The same settings (including the seed) and the same problem give a
//! bit-identical [`Solution`] (all fields but `elapsed_s`) whatever the
//! number of threads: all random numbers are drawn sequentially from one
//! ChaCha8 generator seeded with `seed`, only the evaluations run in parallel
//! (on the caller's rayon pool; the library never creates a pool), and each
//! evaluation depends only on its own vector and incumbent.

pub mod de;
mod error;
mod evaluation;
mod observer;
mod population;
mod problem;
mod variation;

#[cfg(test)]
mod tests;

pub use de::{DifferentialEvolution, Solution, Strategy, Termination};
pub use error::OptimError;
pub use evaluation::Evaluation;
pub use observer::{GenerationReport, History, HistoryEntry, Observer};
#[cfg(test)]
pub(crate) use problem::ExactOnly;
pub use problem::Problem;
