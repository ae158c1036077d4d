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
//!    others. The point that last proved a loss is checked first (per
//!    worker thread: the order changes the work, never the result): on
//!    the preset's seed-1 run the points' poles were computed 41,496
//!    times in index order, 40,025 times so.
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
//! The smallest robustness itself (exact evaluation too) needs only the
//! point that holds it searched in full: the points are taken by
//! decreasing start gain, and in discrete time each point after the first
//! is skipped when one Hamiltonian proves its radius above the smallest so
//! far ([`DesignPoint::loaded_robustness_proven_above`]). The point that
//! holds the minimum is never skipped (a radius at or below the smallest so
//! far is never proven above it), so the minimum is the number the full
//! searches of all points give, to the last bit; on the preset's seed-1
//! run this took the design search from 8.90 G to 7.41 G instructions
//! (callgrind, `heli design --robust --threads 1`), with the same design.
//! The one difference: a skipped point's level set cannot fail, where a
//! full one that hit its iteration cap would have made the trial the worst.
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

    /// `point`'s closed loop under the gain `x`, through the scratch `rows`.
    fn closed_loop(&self, point: &DesignPoint, x: &[f64], rows: &mut Vec<f64>) -> DMatrix<f64> {
        point.closed_loop_rows(x, self.n_k, rows);
        DMatrix::from_row_slice(point.size(), point.size(), rows)
    }

    fn evaluate_with(&self, x: &[f64], incumbent: Option<&Evaluation>) -> Evaluation {
        SCRATCH.with(|cell| {
            let s = &mut *cell.borrow_mut();
            let rank = if self.noise.is_some() {
                REGION_RANK
            } else {
                0.0
            };
            let n_points = self.points.len();
            if s.region_order.len() != n_points {
                s.region_order = (0..n_points).collect();
            }
            s.violations.clear();
            s.violations.resize(n_points, 0.0);
            s.pole_radii.clear();
            s.pole_radii.resize(n_points, f64::NAN);
            for step in 0..n_points {
                let index = s.region_order[step];
                let point = &self.points[index];
                let size = point.size();
                point.closed_loop_rows(x, self.n_k, &mut s.rows);
                s.poles.clear();
                s.poles.resize(size, Complex64::new(0.0, 0.0));
                if eigenvalues_in_place(&mut s.rows, size, &mut s.poles, Balancing::On).is_err() {
                    return Evaluation::WORST;
                }
                let violation = point.check(&self.wedge, &s.poles).violation;
                s.violations[index] = violation;
                s.pole_radii[index] = s.poles.iter().map(|z| z.norm()).fold(0.0, f64::max);
                // The points checked so far, summed in index order with the
                // others as 0, bound the total (the same sum over all of
                // them) from below: every violation is ≥ 0 and rounding is
                // monotone, so no partial sum rounds above the total.
                if let Some(inc) = incumbent.filter(|_| violation > 0.0) {
                    let so_far = s.violations.iter().sum::<f64>();
                    let bound = Evaluation::lower_bound(f64::NEG_INFINITY, rank + so_far);
                    if bound.proves_loss_to(inc) {
                        // This point is checked first from now on (rule 1).
                        s.region_order[..=step].rotate_right(1);
                        return bound;
                    }
                }
            }
            let violation = s.violations.iter().sum::<f64>();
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
            s.start_gains.clear();
            let mut loaded = false;
            if let Some(inc) = incumbent {
                loaded = true;
                for (point, workspace) in self.points.iter().zip(&mut s.loops) {
                    let acl = self.closed_loop(point, x, &mut s.rows);
                    match point.load_robustness(&acl, workspace) {
                        Ok(gain) if gain > 0.0 && -1.0 / gain > inc.cost => {
                            return Evaluation::lower_bound(-1.0 / gain, 0.0);
                        }
                        Ok(gain) => s.start_gains.push(gain),
                        Err(_) => loaded = false,
                    }
                }
            }
            if let Some((noise, max_rate_radps)) = &self.noise {
                let k = self.gain(x);
                let mut excess = 0.0;
                for (point, noise) in self.points.iter().zip(noise) {
                    let acl = self.closed_loop(point, x, &mut s.rows);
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
            if !loaded {
                s.start_gains.clear();
                for (point, workspace) in self.points.iter().zip(&mut s.loops) {
                    let acl = self.closed_loop(point, x, &mut s.rows);
                    match point.load_robustness(&acl, workspace) {
                        Ok(gain) => s.start_gains.push(gain),
                        Err(_) => return Evaluation::WORST,
                    }
                }
            }
            // The smallest robustness (rule 4), from the point whose start
            // gain is largest, the likeliest to hold it: every later point
            // proven above the smallest so far is skipped, and the point
            // that holds it is always searched in full, so the minimum is
            // the very number the full searches of all points give.
            let gains = &s.start_gains;
            s.robust_order.clear();
            s.robust_order.extend(0..n_points);
            s.robust_order
                .sort_by(|&i, &j| gains[j].total_cmp(&gains[i]).then(i.cmp(&j)));
            // A point's robustness below this proves the loss (rule 4).
            let floor = incumbent.map_or(0.0, |inc| -inc.cost);
            let mut worst = f64::INFINITY;
            for &index in &s.robust_order {
                let (point, workspace) = (&self.points[index], &mut s.loops[index]);
                let pole_radius = s.pole_radii[index];
                if worst.is_finite()
                    && worst > 0.0
                    && point.loaded_robustness_proven_above(workspace, worst, pole_radius)
                {
                    continue;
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
    /// Each point's region violation, by point index.
    violations: Vec<f64>,
    /// Each point's closed-loop spectral radius (z-plane), by point index.
    pole_radii: Vec<f64>,
    /// Each point's start gain (`DesignPoint::load_robustness`).
    start_gains: Vec<f64>,
    /// The order the robustness is searched in (rule 4).
    robust_order: Vec<usize>,
    /// The order the region is checked in: the point that last proved a
    /// loss comes first (rule 1).
    region_order: Vec<usize>,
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

    /// The smallest robustness skips the points proven above it (module
    /// doc) and is still, to the last bit, the smallest of every point's
    /// full search, on gains scattered ±2 % around the shipped DE-robust
    /// design; and points are skipped (the proof is not vacuous).
    #[test]
    fn the_smallest_robustness_is_that_of_every_points_full_search() {
        use crate::control::HinfWorkspace;
        use crate::design::{preset, GainsFile};
        use rand::{RngExt, SeedableRng};
        let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
        let points: Vec<DesignPoint> = preset::design_models(&root)
            .unwrap()
            .iter()
            .map(|(_, model)| DesignPoint::new(model, preset::timing()).unwrap())
            .collect();
        let settings = preset::settings();
        let problem = RobustProblem::new(points.clone(), settings.wedge, settings.bound).unwrap();
        let shipped = GainsFile::load(root.join("aircraft/xcell60/gains/de-robust-int-u.json"))
            .unwrap()
            .gain()
            .unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let (mut feasible, mut provable) = (0, 0);
        for _ in 0..100 {
            let x: Vec<f64> = shipped
                .transpose()
                .iter()
                .map(|v| v * (0.98 + 0.04 * rng.random::<f64>()))
                .collect();
            let evaluation = problem.evaluate(&x);
            if !evaluation.is_feasible() {
                continue;
            }
            feasible += 1;
            let k = problem.gain(&x);
            let mut radii = Vec::new();
            for point in &points {
                let acl = point.closed_loop(&k).unwrap();
                radii.push(point.robustness(&acl, &mut HinfWorkspace::new()).unwrap());
            }
            let smallest = radii.iter().copied().fold(f64::INFINITY, f64::min);
            assert_eq!(evaluation.cost, -smallest, "{x:?}: {radii:?}");
            for point in &points {
                let acl = point.closed_loop(&k).unwrap();
                let pole_radius = crate::control::eigenvalues(&acl)
                    .unwrap()
                    .iter()
                    .map(|z| z.norm())
                    .fold(0.0, f64::max);
                let mut workspace = RobustnessWorkspace::default();
                point.load_robustness(&acl, &mut workspace).unwrap();
                provable += usize::from(point.loaded_robustness_proven_above(
                    &mut workspace,
                    smallest,
                    pole_radius,
                ));
            }
        }
        assert!(feasible >= 20, "only {feasible} of 100 gains feasible");
        assert!(
            provable >= feasible,
            "{provable} points proven above the minimum"
        );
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
