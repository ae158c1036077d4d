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
//! cost. When that bound at ω = 0 or at a recent peak frequency already
//! exceeds the incumbent's cost, the trial provably loses and the full
//! level-set computation is skipped. The selection outcome is identical to exact
//! evaluation (see the contract in [`optim::Problem`]).

use crate::control::hinf::HINF_REL_TOL;
use crate::control::{self, ControlError, HinfWorkspace, Wedge};
use crate::optim::{Evaluation, Problem};
use nalgebra::DMatrix;
use num_complex::Complex64;
use std::cell::RefCell;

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

    /// Fills `s.acl` and `s.rows` with `A − B K(x)` and loads it into
    /// `s.hinf`.
    fn load_closed_loop(&self, x: &[f64], s: &mut Scratch) -> Result<(), ControlError> {
        let (n, m) = (self.n(), self.m());
        if s.acl.shape() != (n, n) {
            s.acl = DMatrix::zeros(n, n);
            s.rows = vec![0.0; n * n];
            s.poles = vec![Complex64::new(0.0, 0.0); n];
        }
        for i in 0..n {
            for j in 0..n {
                let mut v = self.a[(i, j)];
                for l in 0..m {
                    v -= self.b[(i, l)] * x[l * n + j];
                }
                s.acl[(i, j)] = v;
                s.rows[i * n + j] = v;
            }
        }
        s.hinf.load(&s.acl, &self.e, &self.h)
    }

    /// The evaluation behind both [`Problem`] methods; `incumbent` enables
    /// the early rejection.
    fn evaluate_with(&self, x: &[f64], incumbent: Option<&Evaluation>) -> Evaluation {
        SCRATCH.with(|cell| {
            let s = &mut *cell.borrow_mut();
            if self.load_closed_loop(x, s).is_err() {
                return Evaluation::WORST;
            }
            let incumbent = incumbent.filter(|e| e.is_feasible());
            // Against a feasible incumbent the gain at ω = 0 comes before the
            // poles: its bound is valid whether or not the trial is feasible
            // (see `Scratch::loses_by_gain`), and near the optimum it rejects
            // most trials, infeasible ones included, for a fraction of an
            // eigenvalue problem.
            if let Some(bound) =
                incumbent.and_then(|inc| s.loses_by_gain(inc.cost, GainFrequencies::Zero))
            {
                return bound;
            }
            if control::hqr::eigenvalues_in_place(
                &mut s.rows,
                s.poles.len(),
                &mut s.poles,
                control::hqr::Balancing::On,
            )
            .is_err()
            {
                return Evaluation::WORST;
            }
            let violation = self.wedge.check(&s.poles).violation;
            if violation > 0.0 {
                return infeasible(violation);
            }
            if let Some(bound) =
                incumbent.and_then(|inc| s.loses_by_gain(inc.cost, GainFrequencies::RecentPeaks))
            {
                return bound;
            }
            match s.hinf.loaded_norm_with_poles(&s.poles) {
                Ok(norm) if norm.norm > 0.0 && norm.norm.is_finite() => {
                    s.remember_peak(norm.peak_radps);
                    Evaluation::feasible(-1.0 / norm.norm)
                }
                _ => Evaluation::WORST,
            }
        })
    }
}

/// Which frequencies [`Scratch::loses_by_gain`] tries.
#[derive(Clone, Copy)]
enum GainFrequencies {
    /// ω = 0: the gain there is real (cheap), and the search's well-damped
    /// loops mostly peak there.
    Zero,
    /// The peaks of this thread's recent exact evaluations, for the loops
    /// that peak elsewhere.
    RecentPeaks,
}

/// Per-thread buffers of the evaluation, kept across calls.
#[derive(Default)]
struct Scratch {
    acl: DMatrix<f64>,
    rows: Vec<f64>,
    poles: Vec<Complex64>,
    hinf: HinfWorkspace,
    /// Peak frequencies of the last exact evaluations, newest first.
    recent_peaks_radps: [Option<f64>; RECENT_PEAKS],
}

/// How many recent peak frequencies a thread tries as lower bounds: enough
/// to cover a population with a few distinct peaks, few enough that a
/// failing bound stays cheap.
const RECENT_PEAKS: usize = 2;

impl Scratch {
    /// The early rejection by gain, the trial's closed loop loaded in
    /// `self.hinf`: returns a lower bound when it proves a loss to a feasible
    /// incumbent of cost `incumbent_cost`.
    ///
    /// For a Hurwitz loop the gain at any frequency is a lower bound on the
    /// H∞ norm, so `−1/gain` bounds the cost from below. For any other loop
    /// the exact evaluation is infeasible with the placeholder cost 0, which
    /// the negative bound does not exceed either: the bound (violation 0,
    /// always a lower bound) is valid without knowing the poles. Which
    /// frequencies are tried changes only how often the bound suffices,
    /// never the result.
    fn loses_by_gain(&mut self, incumbent_cost: f64, which: GainFrequencies) -> Option<Evaluation> {
        let (zero, recent) = match which {
            GainFrequencies::Zero => (Some(0.0), [None; RECENT_PEAKS]),
            GainFrequencies::RecentPeaks => (None, self.recent_peaks_radps),
        };
        let mut lower = 0.0f64;
        for w in zero.into_iter().chain(recent.into_iter().flatten()) {
            lower = lower.max(self.hinf.gain(w));
            // The exact evaluation returns a gain within 2·HINF_REL_TOL
            // below the norm (see `control::hinf`), so this is what bounds
            // it, and hence the exact cost, from below.
            let norm_bound = lower / (1.0 + 2.0 * HINF_REL_TOL);
            if norm_bound > 0.0 && -1.0 / norm_bound > incumbent_cost {
                return Some(Evaluation::lower_bound(-1.0 / norm_bound, 0.0));
            }
        }
        None
    }

    fn remember_peak(&mut self, w_radps: f64) {
        // ω = 0 is always tried; keep the list for the others.
        if w_radps > 0.0 && self.recent_peaks_radps[0] != Some(w_radps) {
            self.recent_peaks_radps.rotate_right(1);
            self.recent_peaks_radps[0] = Some(w_radps);
        }
    }
}

thread_local! {
    static SCRATCH: RefCell<Scratch> = RefCell::new(Scratch::default());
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
        self.evaluate_with(x, None)
    }

    fn evaluate_against(&self, x: &[f64], incumbent: &Evaluation) -> Evaluation {
        self.evaluate_with(x, Some(incumbent))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::paper_data::paper_model;
    use crate::optim::DifferentialEvolution;
    use crate::optim::ExactOnly;

    /// The early-rejection contract on the design problem itself: a run
    /// with the gain bounds (taken before the poles) selects exactly what a
    /// run with exact evaluations only selects, on the paper's plant
    /// (E = H = I) and on a 3-state, 1-input plant with non-identity E, H.
    #[test]
    fn early_rejection_changes_no_selection() {
        let paper = paper_model();
        let eye = DMatrix::identity(5, 5);
        let paper_problem =
            GainProblem::new(paper.a, paper.b, eye.clone(), eye, Wedge::PAPER, 10.0);
        // A companion-form plant: A − BK has the characteristic polynomial
        // s³ + (0.2 + k₃)s² + (1 + k₂)s + (0.5 + k₁), so any pole set with
        // small enough coefficients, the wedge included, is reachable.
        let a = DMatrix::from_row_slice(3, 3, &[0.0, 1.0, 0.0, 0.0, 0.0, 1.0, -0.5, -1.0, -0.2]);
        let b = DMatrix::from_row_slice(3, 1, &[0.0, 0.0, 1.0]);
        let e = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 0.5, 0.2, 1.0]);
        let h = DMatrix::from_row_slice(1, 3, &[1.0, 0.3, 0.0]);
        let small = GainProblem::new(a, b, e, h, Wedge::PAPER, 10.0);
        for (name, problem) in [("paper", &paper_problem), ("3-state", &small)] {
            let de = DifferentialEvolution {
                population_size: 30,
                max_generations: 60,
                seed: 5,
                ..DifferentialEvolution::default()
            };
            let fast = de.minimize(problem).unwrap();
            let exact = de.minimize(&ExactOnly(problem)).unwrap();
            assert!(fast.evaluation.is_feasible(), "{name}: {fast:?}");
            assert!(
                fast.early_rejections > 0,
                "{name}: the bounds were never used"
            );
            assert_eq!(exact.early_rejections, 0);
            assert_eq!(fast.x, exact.x, "{name}");
            assert_eq!(fast.evaluation, exact.evaluation, "{name}");
        }
    }
}
