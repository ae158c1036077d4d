//! The paper's design problem (Table I) as an [`optim::Problem`]:
//! maximize the complex stability radius of `A − B K` subject to every
//! closed-loop pole lying in the wedge, every gain within the bounds.
//!
//! The decision vector is `K` row-major (`m` rows of `n` gains: row `i` is
//! input `i`), so `D = m n` (10 for the paper).
//!
//! Cost is `−r_c` for a feasible `K`. An infeasible `K` (a pole outside the
//! wedge) carries the wedge violation and no cost: under the feasibility
//! rules its cost is never compared, so it is not computed (that is most of
//! the early population, and it halves the run time).
//!
//! Early rejection (`evaluate_against`): `σ_max(H (jωI − A_cl)⁻¹ E)` at any
//! ω is a lower bound on the H∞ norm, hence `−1/σ` is a lower bound on the
//! cost. When that bound at ω = 0 or at a pole's frequency already exceeds
//! the incumbent's cost, the trial provably loses and the full level-set
//! computation is skipped. The selection outcome is identical to exact
//! evaluation (see the contract in [`optim::Problem`]).

use crate::control::{self, ControlError, Wedge};
use crate::optim::{Evaluation, Problem};
use nalgebra::DMatrix;

/// The robust state-feedback design problem on one linear model.
#[derive(Debug, Clone)]
pub struct GainProblem {
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    e: DMatrix<f64>,
    h: DMatrix<f64>,
    wedge: Wedge,
    bounds: Vec<(f64, f64)>,
}

/// What one gain achieves on the problem's plant.
#[derive(Debug, Clone)]
pub struct GainAssessment {
    pub poles: Vec<num_complex::Complex64>,
    pub region: control::RegionCheck,
    /// The complex stability radius; 0 when the closed loop is not Hurwitz.
    pub rc: f64,
}

impl GainProblem {
    /// The problem on `(A, B)` with perturbation structure `(E, H)`, every
    /// gain in `[-bound, bound]`.
    pub fn new(
        a: DMatrix<f64>,
        b: DMatrix<f64>,
        e: DMatrix<f64>,
        h: DMatrix<f64>,
        wedge: Wedge,
        bound: f64,
    ) -> Self {
        let dim = b.ncols() * a.nrows();
        GainProblem {
            a,
            b,
            e,
            h,
            wedge,
            bounds: vec![(-bound, bound); dim],
        }
    }

    /// Number of states.
    pub fn n(&self) -> usize {
        self.a.nrows()
    }

    /// Number of inputs.
    pub fn m(&self) -> usize {
        self.b.ncols()
    }

    /// The gain matrix a decision vector stands for.
    pub fn gain(&self, x: &[f64]) -> DMatrix<f64> {
        DMatrix::from_row_slice(self.m(), self.n(), x)
    }

    /// The closed-loop matrix `A − B K`.
    pub fn closed_loop(&self, k: &DMatrix<f64>) -> DMatrix<f64> {
        &self.a - &self.b * k
    }

    /// Poles, region check and r_c of one gain (exact, for reports).
    pub fn assess(&self, k: &DMatrix<f64>) -> Result<GainAssessment, ControlError> {
        let acl = self.closed_loop(k);
        let poles = control::eigenvalues(&acl)?;
        let region = self.wedge.check(&poles);
        let rc = control::stability_radius(&acl, &self.e, &self.h)?;
        Ok(GainAssessment { poles, region, rc })
    }

    fn violation_of(&self, acl: &DMatrix<f64>) -> Result<(Vec<num_complex::Complex64>, f64), ControlError> {
        let poles = control::eigenvalues(acl)?;
        let violation = self.wedge.check(&poles).violation;
        Ok((poles, violation))
    }
}

/// An evaluation that failed numerically: worst possible, never NaN.
fn failed() -> Evaluation {
    Evaluation::WORST
}

/// An infeasible gain: under the feasibility rules only its violation is
/// ever compared, so its cost is a placeholder (finite, so that it is not
/// mistaken for a numerical failure).
fn infeasible(violation: f64) -> Evaluation {
    Evaluation::constrained(0.0, violation)
}

impl Problem for GainProblem {
    fn dim(&self) -> usize {
        self.bounds.len()
    }

    fn bounds(&self) -> &[(f64, f64)] {
        &self.bounds
    }

    fn evaluate(&self, x: &[f64]) -> Evaluation {
        let acl = self.closed_loop(&self.gain(x));
        let Ok((_, violation)) = self.violation_of(&acl) else {
            return failed();
        };
        if violation > 0.0 {
            return infeasible(violation);
        }
        match control::stability_radius(&acl, &self.e, &self.h) {
            Ok(rc) => Evaluation::feasible(-rc),
            Err(_) => failed(),
        }
    }

    fn evaluate_against(&self, x: &[f64], incumbent: &Evaluation) -> Evaluation {
        let acl = self.closed_loop(&self.gain(x));
        let Ok((poles, violation)) = self.violation_of(&acl) else {
            return failed();
        };
        if violation > 0.0 {
            return infeasible(violation);
        }
        if incumbent.is_feasible() {
            // Any frequency gives a lower bound on the norm; ω = 0 and the
            // poles' frequencies are where a wedge-damped loop peaks.
            let mut lower = 0.0f64;
            // Conjugate pairs share a frequency: take the upper half-plane only.
            let freqs = std::iter::once(0.0).chain(poles.iter().filter(|p| p.im > 0.0).map(|p| p.im));
            for w in freqs {
                match control::gain_at(&acl, &self.e, &self.h, w) {
                    Ok(g) => lower = lower.max(g),
                    Err(_) => return failed(),
                }
                if lower > 0.0 && -1.0 / lower > incumbent.cost {
                    return Evaluation::lower_bound(-1.0 / lower, 0.0);
                }
            }
        }
        match control::stability_radius(&acl, &self.e, &self.h) {
            Ok(rc) => Evaluation::feasible(-rc),
            Err(_) => failed(),
        }
    }
}
