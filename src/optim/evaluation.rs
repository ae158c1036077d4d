//! What a problem says about one candidate vector ([`Evaluation`]) and the
//! feasibility rules (Deb 2000) that order two evaluations.
//!
//! The rules, in the order they are applied:
//!
//! 1. A feasible evaluation (`violation == 0`) beats an infeasible one.
//! 2. Two feasible evaluations compare by `cost`.
//! 3. Two infeasible evaluations compare by total `violation`.
//!
//! Equality counts as a win for the trial vector ([`Evaluation::wins_against`]
//! is `≤`, as in Storn–Price): on a plateau the population keeps moving
//! instead of freezing.
//!
//! Non-finite numbers never reach a comparison: a NaN or infinite cost or
//! violation makes the evaluation the worst possible one
//! ([`Evaluation::WORST`], infeasible with infinite violation), so it loses to
//! every evaluation with finite numbers. A negative violation is read as 0
//! (feasible): constraint margins computed in floating point may round
//! slightly below zero.

/// The cost and constraint violation of one candidate vector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evaluation {
    /// The objective to minimize.
    pub cost: f64,
    /// Total constraint violation, `≥ 0`; `0` means feasible.
    pub violation: f64,
    /// `false` when the problem stopped early because it proved the vector
    /// loses to the incumbent it was compared with; `cost` and `violation`
    /// are then proven lower bounds (see
    /// [`Problem::evaluate_against`](super::Problem::evaluate_against)).
    pub exact: bool,
}

impl Evaluation {
    /// The evaluation every non-finite result is replaced by: it loses to any
    /// evaluation with finite numbers and ties only with itself.
    pub const WORST: Evaluation = Evaluation {
        cost: f64::INFINITY,
        violation: f64::INFINITY,
        exact: true,
    };

    /// An exact evaluation of a feasible vector.
    pub fn feasible(cost: f64) -> Self {
        Evaluation {
            cost,
            violation: 0.0,
            exact: true,
        }
    }

    /// An exact evaluation with the given total constraint violation.
    pub fn constrained(cost: f64, violation: f64) -> Self {
        Evaluation {
            cost,
            violation,
            exact: true,
        }
    }

    /// An early-stopped evaluation: `cost` and `violation` are proven lower
    /// bounds of the exact values.
    pub fn lower_bound(cost: f64, violation: f64) -> Self {
        Evaluation {
            cost,
            violation,
            exact: false,
        }
    }

    /// Whether the vector satisfies every constraint.
    pub fn is_feasible(&self) -> bool {
        self.sanitized().violation == 0.0
    }

    /// Whether this (trial) evaluation survives selection against
    /// `incumbent` under the feasibility rules; ties go to the trial.
    pub fn wins_against(&self, incumbent: &Evaluation) -> bool {
        self.rank() <= incumbent.rank()
    }

    /// Whether this evaluation is strictly better than `other` under the
    /// feasibility rules.
    pub fn is_better_than(&self, other: &Evaluation) -> bool {
        !other.wins_against(self)
    }

    /// Whether `self`, read as lower bounds of a trial's cost and violation,
    /// proves that the trial loses to `incumbent`.
    ///
    /// The feasibility rules are monotone (raising a trial's cost or
    /// violation never turns a loss into a win), so bounds that lose strictly
    /// prove that the exact evaluation loses. Infinite bounds are valid: a
    /// cost bound of `-∞` says nothing about the cost (the violation alone
    /// must decide), a violation bound of `+∞` means the violation is
    /// infinite. A NaN bound proves nothing.
    pub fn proves_loss_to(&self, incumbent: &Evaluation) -> bool {
        if self.cost.is_nan() || self.violation.is_nan() {
            return false;
        }
        let bound = if self.violation > 0.0 {
            (true, self.violation)
        } else {
            (false, self.cost)
        };
        bound > incumbent.rank()
    }

    /// The same evaluation with non-finite numbers replaced by
    /// [`Evaluation::WORST`] and a negative violation read as 0.
    pub fn sanitized(self) -> Self {
        if !self.cost.is_finite() || !self.violation.is_finite() {
            Evaluation {
                exact: self.exact,
                ..Evaluation::WORST
            }
        } else {
            Evaluation {
                violation: self.violation.max(0.0),
                ..self
            }
        }
    }

    /// The feasibility rules as a lexicographic key: feasible vectors
    /// `(false, cost)` come before infeasible ones `(true, violation)`.
    /// Sanitizing first makes the key NaN-free, so `<=` is a total preorder.
    fn rank(&self) -> (bool, f64) {
        let e = self.sanitized();
        if e.violation == 0.0 {
            (false, e.cost)
        } else {
            (true, e.violation)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn feasible_beats_infeasible_whatever_the_costs() {
        let feasible = Evaluation::feasible(1e9);
        let infeasible = Evaluation::constrained(-1e9, 1e-12);
        assert!(feasible.wins_against(&infeasible));
        assert!(!infeasible.wins_against(&feasible));
        assert!(feasible.is_better_than(&infeasible));
    }

    #[test]
    fn feasible_pair_compares_by_cost_and_infeasible_pair_by_violation() {
        assert!(Evaluation::feasible(1.0).wins_against(&Evaluation::feasible(2.0)));
        assert!(!Evaluation::feasible(2.0).wins_against(&Evaluation::feasible(1.0)));
        // The costs point the other way: violation decides between infeasible vectors.
        let small = Evaluation::constrained(100.0, 0.1);
        let large = Evaluation::constrained(-100.0, 0.2);
        assert!(small.wins_against(&large));
        assert!(!large.wins_against(&small));
    }

    #[test]
    fn ties_go_to_the_trial() {
        let a = Evaluation::feasible(3.0);
        assert!(a.wins_against(&a));
        assert!(!a.is_better_than(&a));
        let b = Evaluation::constrained(0.0, 0.5);
        assert!(b.wins_against(&Evaluation::constrained(7.0, 0.5)));
    }

    #[test]
    fn non_finite_numbers_are_the_worst_and_never_nan() {
        let finite_infeasible = Evaluation::constrained(1e300, 1e300);
        for bad in [
            Evaluation::feasible(f64::NAN),
            Evaluation::feasible(f64::NEG_INFINITY),
            Evaluation::constrained(0.0, f64::NAN),
            Evaluation::constrained(0.0, f64::INFINITY),
        ] {
            let s = bad.sanitized();
            assert_eq!(s, Evaluation::WORST, "{bad:?}");
            assert!(finite_infeasible.is_better_than(&bad), "{bad:?}");
            assert!(!bad.wins_against(&finite_infeasible), "{bad:?}");
            assert!(!bad.is_feasible(), "{bad:?}");
            // Worst ties with worst, so a trial may replace a worst incumbent.
            assert!(bad.wins_against(&Evaluation::WORST), "{bad:?}");
        }
    }

    #[test]
    fn lower_bounds_prove_a_loss_only_when_they_lose_strictly() {
        let feasible = Evaluation::feasible(1.0);
        let infeasible = Evaluation::constrained(0.0, 0.5);
        // Any violation loses to a feasible incumbent, whatever the cost bound.
        assert!(Evaluation::lower_bound(f64::NEG_INFINITY, 1e-9).proves_loss_to(&feasible));
        // A feasible-looking bound proves a loss only by exceeding the cost.
        assert!(Evaluation::lower_bound(1.5, 0.0).proves_loss_to(&feasible));
        assert!(!Evaluation::lower_bound(1.0, 0.0).proves_loss_to(&feasible));
        assert!(!Evaluation::lower_bound(f64::NEG_INFINITY, 0.0).proves_loss_to(&feasible));
        // Against an infeasible incumbent only a larger violation proves it:
        // with violation bound 0 the trial might be feasible and win.
        assert!(Evaluation::lower_bound(f64::NEG_INFINITY, 0.6).proves_loss_to(&infeasible));
        assert!(Evaluation::lower_bound(f64::INFINITY, f64::INFINITY).proves_loss_to(&infeasible));
        assert!(!Evaluation::lower_bound(1e9, 0.5).proves_loss_to(&infeasible));
        assert!(!Evaluation::lower_bound(1e9, 0.0).proves_loss_to(&infeasible));
        // NaN proves nothing, and nothing finite beats the worst incumbent.
        assert!(!Evaluation::lower_bound(f64::NAN, 1.0).proves_loss_to(&feasible));
        assert!(!Evaluation::lower_bound(2.0, f64::NAN).proves_loss_to(&feasible));
        assert!(!Evaluation::lower_bound(1e300, 1e300).proves_loss_to(&Evaluation::WORST));
    }

    #[test]
    fn negative_violation_reads_as_feasible() {
        let e = Evaluation::constrained(2.0, -1e-17);
        assert!(e.is_feasible());
        assert_eq!(e.sanitized().violation, 0.0);
        assert!(e.wins_against(&Evaluation::feasible(2.0)));
    }
}
