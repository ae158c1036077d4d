//! The population: `Np` vectors in one flat row-major buffer with their
//! exact evaluations, and which of them is the best.

use super::Evaluation;
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

/// `np` vectors of `dim` components, row `i` at `x[i·dim .. (i+1)·dim]`.
#[derive(Debug, Clone)]
pub(crate) struct Population {
    pub(crate) dim: usize,
    pub(crate) x: Vec<f64>,
    /// Exact evaluations, one per row; sanitized, so never NaN.
    pub(crate) eval: Vec<Evaluation>,
    /// Index of the best row under the feasibility rules (lowest index among
    /// equals, so the choice is deterministic).
    pub(crate) best: usize,
}

impl Population {
    /// `np` vectors drawn uniformly in `bounds`, not yet evaluated (every
    /// evaluation is [`Evaluation::WORST`] until the caller fills them in).
    pub(crate) fn uniform(np: usize, bounds: &[(f64, f64)], rng: &mut ChaCha8Rng) -> Self {
        let dim = bounds.len();
        let mut x = Vec::with_capacity(np * dim);
        for _ in 0..np {
            for &(lo, hi) in bounds {
                x.push(uniform_in(lo, hi, rng));
            }
        }
        Population {
            dim,
            x,
            eval: vec![Evaluation::WORST; np],
            best: 0,
        }
    }

    pub(crate) fn len(&self) -> usize {
        self.eval.len()
    }

    pub(crate) fn row(&self, i: usize) -> &[f64] {
        &self.x[i * self.dim..(i + 1) * self.dim]
    }

    pub(crate) fn best_eval(&self) -> Evaluation {
        self.eval[self.best]
    }

    pub(crate) fn best_row(&self) -> &[f64] {
        self.row(self.best)
    }

    pub(crate) fn feasible_count(&self) -> usize {
        self.eval.iter().filter(|e| e.is_feasible()).count()
    }

    /// Recomputes [`best`](Population::best) after the evaluations changed.
    pub(crate) fn update_best(&mut self) {
        let mut best = 0;
        for (i, e) in self.eval.iter().enumerate().skip(1) {
            if e.is_better_than(&self.eval[best]) {
                best = i;
            }
        }
        self.best = best;
    }
}

/// A uniform draw in `[lo, hi]`; the clamp guards the rounding of
/// `lo + (hi − lo)·u` at the upper end.
pub(crate) fn uniform_in(lo: f64, hi: f64, rng: &mut ChaCha8Rng) -> f64 {
    (lo + (hi - lo) * rng.random::<f64>()).clamp(lo, hi)
}
