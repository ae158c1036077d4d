//! The robust design problem over one or more design points: maximize the
//! smallest robustness (r_c, or r_d in discrete time, see
//! [`super::point`]) over the points, subject to every closed-loop pole of
//! every point lying in the region, every gain within the bounds.
//!
//! The decision vector is `K` row-major (m rows of `n_k` gains), one gain
//! for every point (a multi-point design: the models are linearizations at
//! several speeds, and the gain must hold at each). Cost is
//! `−min_i robustness_i` for a feasible `K`; an infeasible one carries the
//! summed region violation of all points and no cost (its cost is never
//! compared under the feasibility rules, see [`super::problem`]).
//!
//! With a noise bound ([`RobustProblem::with_noise_bound`],
//! [`super::noise`]) a gain inside the region must also keep the RMS
//! servo command rate that the sensor noise drives below the bound at
//! every point, else it carries the summed excess as its violation; the
//! measure (a discrete Lyapunov solve per point) is computed only for
//! gains inside the region, whose loops are therefore stable.
//!
//! Early rejection (`evaluate_against`), four proven lower bounds tried
//! from the cheapest, each of which skips everything after it once it
//! loses to the incumbent:
//!
//! 1. **Region.** The violation summed over the points checked so far
//!    bounds the total (every point's is ≥ 0): against a feasible
//!    incumbent a violation at the first point skips the poles of the
//!    others.
//! 2. **Start gains** (against a feasible incumbent): each point's gain at
//!    `ω = 0` (continuous) or `z = ±1` (discrete) bounds its norm from
//!    below, so `−1/gain` bounds the cost
//!    ([`DesignPoint::load_robustness`]), before its noise measure and
//!    its level sets. On the preset it spares few noise solves (6,588
//!    instead of 7,875 over seed 1's run without rule 3: its loops do not
//!    peak at `z = ±1`), and the loaded loop is reused by rule 4.
//! 3. **Noise so far.** The noise excess summed over the points solved so
//!    far bounds the total, as the region's does: against an incumbent
//!    with a smaller excess the other points' Lyapunov solves are skipped.
//! 4. **Robustness so far.** Each point's robustness bounds the minimum
//!    from above, so once `−robustness_i` of any point exceeds the
//!    incumbent's cost the remaining points are skipped; in discrete time
//!    a point's level set is itself abandoned as soon as a gain on the
//!    circle proves its radius below the incumbent's
//!    ([`DesignPoint::loaded_robustness_above`]).
//!
//! The selection is identical to exact evaluation (the contract of
//! [`crate::optim::Problem`], tested below on the preset's problem).

use super::noise::{noise_rate_rms, NoiseError, SensorNoise};
use super::point::{DesignPoint, PointError, RobustnessWorkspace};
use crate::control::hqr::{eigenvalues_in_place, Balancing};
use crate::control::{RadiusSearch, Wedge};
use crate::optim::{Evaluation, Problem};
use nalgebra::DMatrix;
use num_complex::Complex64;
use std::cell::RefCell;

/// With a noise bound, what a region violation adds to rank it behind
/// every noise excess (module doc): the excess of a gain in the bounds is
/// a few rad/s at most, since the noise measure is dominated by `KΣ/T`.
pub const REGION_RANK: f64 = 1e3;

/// `max_K min_i robustness_i(K)` s.t. every point's poles in the region.
#[derive(Debug, Clone)]
pub struct RobustProblem {
    points: Vec<DesignPoint>,
    wedge: Wedge,
    bounds: Vec<(f64, f64)>,
    m: usize,
    n_k: usize,
    /// Per point its fed-back states' sensor noise, with the largest RMS
    /// command rate allowed (rad/s); none: no bound.
    noise: Option<(Vec<SensorNoise>, f64)>,
}

impl RobustProblem {
    /// The problem over `points` (at least one; all with the same inputs
    /// and fed-back states), every gain in `[-bound, bound]`.
    pub fn new(points: Vec<DesignPoint>, wedge: Wedge, bound: f64) -> Result<Self, PointError> {
        let first = points.first().ok_or(PointError::NoPoints)?;
        let (m, n_k) = (first.m(), first.n_k());
        if let Some(other) = points.iter().find(|p| (p.m(), p.n_k()) != (m, n_k)) {
            return Err(PointError::Mismatch {
                first: first.model_name.clone(),
                other: other.model_name.clone(),
                first_shape: (m, n_k),
                other_shape: (other.m(), other.n_k()),
            });
        }
        Ok(RobustProblem {
            points,
            wedge,
            bounds: vec![(-bound, bound); m * n_k],
            m,
            n_k,
            noise: None,
        })
    }

    /// The problem with the noise bound `max_rate_radps` (module doc): the
    /// IMU-class sensor noise of every point's fed-back states may drive
    /// each command's rate to at most this RMS. Every point must be
    /// discrete.
    pub fn with_noise_bound(mut self, max_rate_radps: f64) -> Result<Self, NoiseError> {
        if max_rate_radps.is_nan() || max_rate_radps <= 0.0 {
            return Err(NoiseError::BadBound {
                value: max_rate_radps,
            });
        }
        let mut noise = Vec::with_capacity(self.points.len());
        for point in &self.points {
            if point.timing.dt_s().is_none() {
                return Err(NoiseError::Continuous {
                    model: point.model_name.clone(),
                });
            }
            noise.push(SensorNoise::imu(point.fed_back_states())?);
        }
        self.noise = Some((noise, max_rate_radps));
        Ok(self)
    }

    pub fn points(&self) -> &[DesignPoint] {
        &self.points
    }

    /// The gain matrix a decision vector stands for.
    pub fn gain(&self, x: &[f64]) -> DMatrix<f64> {
        DMatrix::from_row_slice(self.m, self.n_k, x)
    }

    fn evaluate_with(&self, x: &[f64], incumbent: Option<&Evaluation>) -> Evaluation {
        SCRATCH.with(|cell| {
            let s = &mut *cell.borrow_mut();
            let rank = if self.noise.is_some() {
                REGION_RANK
            } else {
                0.0
            };
            let mut violation = 0.0;
            for point in &self.points {
                let size = point.size();
                point.closed_loop_rows(x, self.n_k, &mut s.rows);
                s.poles.clear();
                s.poles.resize(size, Complex64::new(0.0, 0.0));
                if eigenvalues_in_place(&mut s.rows, size, &mut s.poles, Balancing::On).is_err() {
                    return Evaluation::WORST;
                }
                violation += point.check(&self.wedge, &s.poles).violation;
                // The violation summed so far bounds the total from below
                // (every point's is ≥ 0, and adding one never rounds down).
                if let Some(inc) = incumbent.filter(|_| violation > 0.0) {
                    let bound = Evaluation::lower_bound(f64::NEG_INFINITY, rank + violation);
                    if bound.proves_loss_to(inc) {
                        return bound;
                    }
                }
            }
            if violation > 0.0 {
                return Evaluation::constrained(0.0, rank + violation);
            }
            let all_incumbents = incumbent;
            let incumbent = incumbent.filter(|e| e.is_feasible());
            s.loops
                .resize_with(self.points.len(), RobustnessWorkspace::default);
            // Against a feasible incumbent, each point's start gain bounds
            // the trial's cost from below before its noise and its level
            // set (`DesignPoint::load_robustness`): −1/gain is below the
            // exact cost whether the trial turns out feasible (−min r_i ≥
            // −r_i ≥ −1/gain_i) or noise-infeasible (cost 0).
            let mut loaded = false;
            if let Some(inc) = incumbent {
                loaded = true;
                for (point, workspace) in self.points.iter().zip(&mut s.loops) {
                    let size = point.size();
                    point.closed_loop_rows(x, self.n_k, &mut s.rows);
                    let acl = DMatrix::from_row_slice(size, size, &s.rows);
                    match point.load_robustness(&acl, workspace) {
                        Ok(gain) if gain > 0.0 && -1.0 / gain > inc.cost => {
                            return Evaluation::lower_bound(-1.0 / gain, 0.0);
                        }
                        Ok(_) => {}
                        Err(_) => loaded = false,
                    }
                }
            }
            if let Some((noise, max_rate_radps)) = &self.noise {
                let k = self.gain(x);
                let mut excess = 0.0;
                for (point, noise) in self.points.iter().zip(noise) {
                    let size = point.size();
                    point.closed_loop_rows(x, self.n_k, &mut s.rows);
                    let acl = DMatrix::from_row_slice(size, size, &s.rows);
                    match noise_rate_rms(point, &acl, &k, noise) {
                        Ok(rates) => {
                            excess += rates
                                .iter()
                                .map(|r| (r - max_rate_radps).max(0.0))
                                .sum::<f64>()
                        }
                        Err(_) => return Evaluation::WORST,
                    }
                    // The excess so far bounds the total from below, as the
                    // region's does (rule 1).
                    if let Some(inc) = all_incumbents.filter(|_| excess > 0.0) {
                        let bound = Evaluation::lower_bound(f64::NEG_INFINITY, excess);
                        if bound.proves_loss_to(inc) {
                            return bound;
                        }
                    }
                }
                if excess > 0.0 {
                    return Evaluation::constrained(0.0, excess);
                }
            }
            // A point's robustness below this proves the loss (rule 4).
            let floor = incumbent.map_or(0.0, |inc| -inc.cost);
            let mut worst = f64::INFINITY;
            for (point, workspace) in self.points.iter().zip(&mut s.loops) {
                if !loaded {
                    let size = point.size();
                    point.closed_loop_rows(x, self.n_k, &mut s.rows);
                    let acl = DMatrix::from_row_slice(size, size, &s.rows);
                    if point.load_robustness(&acl, workspace).is_err() {
                        return Evaluation::WORST;
                    }
                }
                match point.loaded_robustness_above(workspace, floor) {
                    Ok(RadiusSearch::Radius(r)) if !r.is_nan() => worst = worst.min(r),
                    Ok(RadiusSearch::Below(r)) if !r.is_nan() => {
                        return Evaluation::lower_bound(-r, 0.0);
                    }
                    _ => return Evaluation::WORST,
                }
                if let Some(inc) = incumbent {
                    if -worst > inc.cost {
                        return Evaluation::lower_bound(-worst, 0.0);
                    }
                }
            }
            if worst.is_finite() {
                Evaluation::feasible(-worst)
            } else {
                Evaluation::WORST
            }
        })
    }
}

/// Per-thread buffers of the evaluation, kept across calls.
#[derive(Default)]
struct Scratch {
    rows: Vec<f64>,
    poles: Vec<Complex64>,
    /// One loaded closed loop per point.
    loops: Vec<RobustnessWorkspace>,
}

thread_local! {
    static SCRATCH: RefCell<Scratch> = RefCell::new(Scratch::default());
}

impl Problem for RobustProblem {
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
    use crate::design::point::Timing;
    use crate::design::problem::GainProblem;
    use crate::optim::DifferentialEvolution;
    use crate::optim::ExactOnly;

    /// On one continuous point the robust problem is the paper's: the same
    /// evaluation for any gain (and so the same search).
    #[test]
    fn one_continuous_point_is_the_papers_problem() {
        let model = paper_model();
        let point = DesignPoint::new(&model, Timing::Continuous).unwrap();
        let robust = RobustProblem::new(vec![point], Wedge::PAPER, 10.0).unwrap();
        let paper = GainProblem::new(
            model.a.clone(),
            model.b.clone(),
            model.e.clone(),
            model.h.clone(),
            Wedge::PAPER,
            10.0,
        );
        let de = DifferentialEvolution {
            population_size: 20,
            max_generations: 30,
            seed: 3,
            ..DifferentialEvolution::default()
        };
        let a = de.minimize(&robust).unwrap();
        let b = de.minimize(&paper).unwrap();
        assert_eq!(a.x, b.x);
        assert!((a.evaluation.cost - b.evaluation.cost).abs() <= 1e-12);
    }

    /// The early rejections change no selection on the preset's problem
    /// (the three realistic servo points with `int_u`, the speed-limited
    /// region and the noise bound), on a run long enough to end feasible,
    /// so that the rules fire against infeasible and feasible incumbents.
    #[test]
    fn early_rejection_changes_no_selection_on_the_preset() {
        use crate::design::preset;
        let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
        let points = preset::design_models(&root)
            .unwrap()
            .iter()
            .map(|(_, model)| DesignPoint::new(model, preset::timing()).unwrap())
            .collect();
        let settings = preset::settings();
        let problem = RobustProblem::new(points, settings.wedge, settings.bound)
            .unwrap()
            .with_noise_bound(settings.max_noise_rate_radps)
            .unwrap();
        // The preset's own run (Table II, seed 1): shorter ones end
        // infeasible (`heli design --robust --gens 150` does).
        let de = DifferentialEvolution {
            seed: 1,
            ..DifferentialEvolution::default()
        };
        let fast = de.minimize(&problem).unwrap();
        let exact = de.minimize(&ExactOnly(&problem)).unwrap();
        assert!(fast.evaluation.is_feasible(), "{fast:?}");
        assert!(fast.early_rejections > 0, "the bounds were never used");
        assert_eq!(exact.early_rejections, 0);
        assert_eq!(fast.x, exact.x);
        assert_eq!(fast.evaluation, exact.evaluation);
    }

    /// The early rejection changes no selection on a two-point discrete
    /// problem.
    #[test]
    fn early_rejection_changes_no_selection() {
        let model = paper_model();
        let mut slower = model.clone();
        slower.name = "paper-perturbed".into();
        slower.a[(0, 0)] -= 0.1;
        slower.a[(4, 4)] += 1.0;
        let timing = Timing::Discrete {
            rate_hz: 100.0,
            delay_frames: 1,
        };
        let points = vec![
            DesignPoint::new(&model, timing).unwrap(),
            DesignPoint::new(&slower, timing).unwrap(),
        ];
        let problem = RobustProblem::new(points, Wedge::PAPER, 10.0).unwrap();
        let de = DifferentialEvolution {
            population_size: 20,
            max_generations: 25,
            seed: 2,
            ..DifferentialEvolution::default()
        };
        let fast = de.minimize(&problem).unwrap();
        let exact = de.minimize(&ExactOnly(&problem)).unwrap();
        assert_eq!(fast.x, exact.x);
        assert_eq!(fast.evaluation, exact.evaluation);
    }
}
