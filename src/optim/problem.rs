//! The problem side of the optimizer: what a solver may ask of a problem.
//!
//! A [`Problem`] knows its search box and evaluates candidate vectors; it
//! knows nothing about the solver. Problems are shared between worker
//! threads, hence `Sync`, and an evaluation must depend on `x` alone (no
//! hidden state that changes between calls), which is what makes the
//! solver's result independent of the thread count.

use super::Evaluation;

/// A box-bounded, possibly constrained minimization problem.
pub trait Problem: Sync {
    /// Number of decision variables, `≥ 1`.
    fn dim(&self) -> usize;

    /// The search box, one `(lower, upper)` pair per variable, both finite
    /// with `lower < upper`. Every vector the solver evaluates lies inside.
    fn bounds(&self) -> &[(f64, f64)];

    /// The exact cost and total constraint violation of `x`. The solver takes
    /// the result as exact whatever its `exact` field says.
    fn evaluate(&self, x: &[f64]) -> Evaluation;

    /// Evaluates trial `x`, which will compete in selection with an
    /// incumbent whose exact evaluation is `incumbent`.
    ///
    /// # Contract
    ///
    /// Either return the exact evaluation (`exact: true`, the same numbers
    /// [`evaluate`](Problem::evaluate) gives), or stop early and return
    /// `exact: false` ([`Evaluation::lower_bound`]) with `cost` and
    /// `violation` *proven lower bounds* of the exact values: for instance a
    /// partial sum of non-negative terms, or a violation found before the
    /// expensive part of the cost was computed (with `cost = -∞` when
    /// nothing is known about the cost).
    ///
    /// The feasibility rules are monotone: raising a trial's cost or
    /// violation never turns a loss into a win. So when the bounds already
    /// lose to `incumbent` ([`Evaluation::proves_loss_to`]), the exact
    /// evaluation loses too, and the solver discards the trial without
    /// needing it. When they do not (the problem stopped without proof, or a
    /// bound is NaN), the solver calls [`evaluate`](Problem::evaluate) for the
    /// exact result. Either way the run is identical to one with exact
    /// evaluations only, provided the bounds are true bounds: an early-stopped
    /// trial never survives selection and never becomes the best.
    ///
    /// The default evaluates exactly.
    fn evaluate_against(&self, x: &[f64], incumbent: &Evaluation) -> Evaluation {
        let _ = incumbent;
        self.evaluate(x)
    }
}

/// `P` with early rejection switched off: [`Problem::evaluate_against`]
/// falls back to the trait's default, the exact evaluation. Tests run a
/// problem through it to check that its early rejections change no
/// selection.
#[cfg(test)]
pub(crate) struct ExactOnly<'a, P>(pub &'a P);

#[cfg(test)]
impl<P: Problem> Problem for ExactOnly<'_, P> {
    fn dim(&self) -> usize {
        self.0.dim()
    }
    fn bounds(&self) -> &[(f64, f64)] {
        self.0.bounds()
    }
    fn evaluate(&self, x: &[f64]) -> Evaluation {
        self.0.evaluate(x)
    }
}
