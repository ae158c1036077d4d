//! The paper's design study on one linear model: LQR1 and LQR2 from the
//! paper's weights, the paper's printed DEFC gain (on the paper's own model
//! only), and a fresh DE search — each assessed the same way.

use super::noise::{noise_rate_rms, NoiseError, SensorNoise};
use super::paper;
use super::point::{DesignPoint, PointError, Timing};
use super::problem::GainProblem;
use super::reduced::design_state_model;
use super::robust::RobustProblem;
use crate::control::{self, ControlError, Wedge};
use crate::model::LinearModel;
use crate::optim::{DifferentialEvolution, Observer, OptimError, Problem, Solution, Strategy};
use nalgebra::DMatrix;
use serde::Serialize;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum DesignError {
    #[error(transparent)]
    Control(#[from] ControlError),
    #[error(transparent)]
    Optim(#[from] OptimError),
    #[error(transparent)]
    Gains(#[from] super::gains::GainsError),
    #[error(transparent)]
    Point(#[from] PointError),
    #[error(transparent)]
    Noise(#[from] NoiseError),
    #[error("gain is {rows}×{cols} but model {model:?} needs {m}×{n} (inputs × states)")]
    GainShape {
        rows: usize,
        cols: usize,
        m: usize,
        n: usize,
        model: String,
    },
    #[error("the paper's {which} weights are for 5 states (then their integrators) and 2 inputs; model {model:?} has {n} states and {m} inputs")]
    WeightShape {
        which: &'static str,
        model: String,
        n: usize,
        m: usize,
    },
    #[error("DE found no gain inside the pole region and, when one is set, the noise bound (best total violation {violation:.3e}); widen --bound, relax --zeta/--rho or raise --max-noise-rate")]
    NoFeasibleGain { violation: f64 },
}

impl DesignError {
    /// Whether what the user gave is at fault (a gain or model of the wrong
    /// shape, bad DE settings, a bad gains file, a design point that cannot
    /// be built from the models and timing given), not the numerics (exit 3:
    /// a solver that failed, at a design point too).
    pub fn is_input(&self) -> bool {
        matches!(
            self,
            DesignError::GainShape { .. }
                | DesignError::WeightShape { .. }
                | DesignError::Gains(_)
                | DesignError::Optim(_)
        ) || matches!(self, DesignError::Point(p) if p.is_input())
            || matches!(self, DesignError::Noise(n) if n.is_input())
    }
}

/// One controller on one model, as `heli design`/`heli analyze` report it
/// (these field names are the `--json` contract).
#[derive(Debug, Clone, Serialize)]
pub struct ControllerReport {
    pub name: String,
    pub k: Vec<Vec<f64>>,
    pub rc: f64,
    /// Closed-loop poles as `[re, im]` pairs, sorted by real part.
    pub poles: Vec<[f64; 2]>,
    pub in_region: bool,
    pub min_damping: f64,
    pub max_real: f64,
    /// Largest pole speed (rad/s): `|λ|`, or in discrete time `|arg z|/T`
    /// (see `control::region`).
    pub max_speed_radps: f64,
    /// Largest RMS servo command rate (rad/s) that the IMU-class sensor
    /// noise drives, over the points and inputs (`design::noise`);
    /// discrete assessments only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub noise_rate_rms_radps: Option<f64>,
    /// Per design point (discrete or multi-point assessments): the fields
    /// above are then the worst over the points (smallest r_c, damping;
    /// largest real part, speed; in region only if at every point), and
    /// `poles` are those of the point with the smallest r_c.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub points: Option<Vec<PointReport>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub evaluations: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seconds: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
}

/// One controller at one design point (`points[]` of a [`ControllerReport`]).
#[derive(Debug, Clone, Serialize)]
pub struct PointReport {
    pub model: String,
    /// r_c, or in discrete time r_d over the unit circle (`design::point`).
    pub rc: f64,
    /// `[re, im]`: s-plane poles, or z-plane poles in discrete time.
    pub poles: Vec<[f64; 2]>,
    pub in_region: bool,
    pub min_damping: f64,
    /// Of the poles in the s-plane (discrete ones mapped by `s = ln z / T`).
    pub max_real: f64,
    pub max_speed_radps: f64,
    /// Per input, the RMS command rate (rad/s) that the IMU-class sensor
    /// noise drives (`design::noise`); discrete points with a stable loop only.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub noise_rate_rms_radps: Option<Vec<f64>>,
}

impl PointReport {
    /// The largest of the inputs' noise-driven RMS command rates (rad/s).
    pub fn noise_rate_max_radps(&self) -> Option<f64> {
        self.noise_rate_rms_radps
            .as_ref()
            .map(|v| v.iter().copied().fold(0.0, f64::max))
    }
}

/// Poles as sorted `[re, im]` pairs.
fn sorted_poles(poles: &[num_complex::Complex64]) -> Vec<[f64; 2]> {
    let mut out: Vec<[f64; 2]> = poles.iter().map(|p| [p.re, p.im]).collect();
    out.sort_by(|x, y| x[0].total_cmp(&y[0]).then(x[1].total_cmp(&y[1])));
    out
}

/// Assesses gain `k` at every point, into one report (see
/// [`ControllerReport::points`]). `k` has the points' fed-back states as
/// columns, or all the loop's states (a full-state LQR gain).
pub fn analyze_points(
    points: &[DesignPoint],
    name: &str,
    k: &DMatrix<f64>,
    wedge: Wedge,
) -> Result<ControllerReport, DesignError> {
    let mut reports = Vec::with_capacity(points.len());
    for point in points {
        let a = point.assess(k, &wedge)?;
        let noise_rate_rms_radps = noise_rates(point, k, &a)?;
        reports.push(PointReport {
            model: point.model_name.clone(),
            rc: a.robustness,
            poles: sorted_poles(&a.poles),
            in_region: a.region.inside,
            min_damping: a.region.min_damping,
            max_real: a.region.max_real,
            max_speed_radps: a.region.max_speed_radps,
            noise_rate_rms_radps,
        });
    }
    let worst = reports
        .iter()
        .min_by(|a, b| a.rc.total_cmp(&b.rc))
        .ok_or(PointError::NoPoints)?;
    Ok(ControllerReport {
        name: name.to_string(),
        k: super::gains::rows_of(k),
        rc: worst.rc,
        poles: worst.poles.clone(),
        in_region: reports.iter().all(|r| r.in_region),
        min_damping: reports.iter().map(|r| r.min_damping).fold(1.0, f64::min),
        max_real: reports
            .iter()
            .map(|r| r.max_real)
            .fold(f64::NEG_INFINITY, f64::max),
        max_speed_radps: reports
            .iter()
            .map(|r| r.max_speed_radps)
            .fold(0.0, f64::max),
        noise_rate_rms_radps: reports
            .iter()
            .map(PointReport::noise_rate_max_radps)
            .collect::<Option<Vec<f64>>>()
            .map(|v| v.into_iter().fold(0.0, f64::max)),
        points: Some(reports),
        evaluations: None,
        seconds: None,
        seed: None,
    })
}

/// The noise measure of gain `k` at `point` (`design::noise`): none for a
/// continuous point or a loop that is not stable.
fn noise_rates(
    point: &DesignPoint,
    k: &DMatrix<f64>,
    assessment: &super::point::PointAssessment,
) -> Result<Option<Vec<f64>>, DesignError> {
    let stable = assessment.poles.iter().all(|z| z.norm() < 1.0);
    if point.timing.dt_s().is_none() || !stable {
        return Ok(None);
    }
    let noise = SensorNoise::imu(point.fed_back_states())?;
    let acl = point.closed_loop(k)?;
    Ok(Some(noise_rate_rms(point, &acl, k, &noise)?))
}

/// The problem of the paper's Table I on `model`, with the model's `E`, `H`.
pub fn problem_for(model: &LinearModel, wedge: Wedge, bound: f64) -> GainProblem {
    GainProblem::new(
        model.a.clone(),
        model.b.clone(),
        model.e.clone(),
        model.h.clone(),
        wedge,
        bound,
    )
}

/// Assesses gain `k` on `model`: poles, region, r_c with the model's `E`, `H`.
pub fn analyze(
    model: &LinearModel,
    name: &str,
    k: &DMatrix<f64>,
    wedge: Wedge,
) -> Result<ControllerReport, DesignError> {
    if k.shape() != (model.m(), model.n()) {
        return Err(DesignError::GainShape {
            rows: k.nrows(),
            cols: k.ncols(),
            m: model.m(),
            n: model.n(),
            model: model.name.clone(),
        });
    }
    let assessment = problem_for(model, wedge, paper::DE_BOUND).assess(k)?;
    let poles = sorted_poles(&assessment.poles);
    Ok(ControllerReport {
        name: name.to_string(),
        k: super::gains::rows_of(k),
        rc: assessment.rc,
        poles,
        in_region: assessment.region.inside,
        min_damping: assessment.region.min_damping,
        max_real: assessment.region.max_real,
        max_speed_radps: assessment.region.max_speed_radps,
        noise_rate_rms_radps: None,
        points: None,
        evaluations: None,
        seconds: None,
        seed: None,
    })
}

/// Which of the paper's LQR designs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PaperLqr {
    Lqr1,
    Lqr2,
}

impl PaperLqr {
    pub fn name(self) -> &'static str {
        match self {
            PaperLqr::Lqr1 => "LQR1",
            PaperLqr::Lqr2 => "LQR2",
        }
    }

    /// The name of the discrete counterpart (`LQR1-d`, `LQR2-d`).
    pub fn discrete_name(self) -> &'static str {
        match self {
            PaperLqr::Lqr1 => "LQR1-d",
            PaperLqr::Lqr2 => "LQR2-d",
        }
    }

    fn weights(self) -> (&'static [f64; 5], &'static [f64; 2]) {
        match self {
            PaperLqr::Lqr1 => (&paper::LQR1_Q_DIAG, &paper::LQR1_R_DIAG),
            PaperLqr::Lqr2 => (&paper::LQR2_Q_DIAG, &paper::LQR2_R_DIAG),
        }
    }
}

/// LQR1 or LQR2: the paper's Q/R on `model` (which must have 5 states and 2 inputs).
pub fn paper_lqr(model: &LinearModel, which: PaperLqr) -> Result<DMatrix<f64>, DesignError> {
    let (q, r) = weight_matrices(model, which, which.name())?;
    Ok(control::lqr(&model.a, &model.b, &q, &r)?.k)
}

/// LQR1-d or LQR2-d: the paper's Q/R by discrete LQR on the design states
/// of `model` at `rate_hz`, i.e. on the ZOH discretization of its
/// design-state model (a servo model's servos at steady state, see
/// [`super::reduced`]). The gain is on the 5 design states, as a control
/// law flies it; the delay and servo states it was not designed for are
/// judged where it is assessed (at the design points).
pub fn paper_dlqr(
    model: &LinearModel,
    rate_hz: f64,
    which: PaperLqr,
) -> Result<DMatrix<f64>, DesignError> {
    let reduced = design_state_model(model)?;
    let (q, r) = weight_matrices(&reduced, which, which.discrete_name())?;
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(PointError::BadRate { rate_hz }.into());
    }
    let (ad, bd) = control::zoh(&reduced.a, &reduced.b, 1.0 / rate_hz).map_err(|source| {
        PointError::Discretize {
            model: reduced.name.clone(),
            rate_hz,
            source,
        }
    })?;
    Ok(control::dlqr(&ad, &bd, &q, &r)?.k)
}

/// The paper's Q and R for `which` on `model`, which must have the paper's
/// 5 states (then any integrator states, [`super::integral`]) and 2 inputs;
/// `name` names the design in the error.
///
/// An integrator `int_x` is weighted as the paper weights its state `x`
/// divided by (1 s)²: the integrated error after one second weighs as much
/// as the same speed error now, so the integral acts on the time scale of
/// the loop's own speed modes (the region asks for Re s ≤ −1 rad/s) rather
/// than much slower (leaving the wind's error for long) or much faster
/// (fighting the proportional feedback). Without integrators the weights
/// are the paper's, unchanged.
fn weight_matrices(
    model: &LinearModel,
    which: PaperLqr,
    name: &'static str,
) -> Result<(DMatrix<f64>, DMatrix<f64>), DesignError> {
    let (q, r) = which.weights();
    let shape_err = || DesignError::WeightShape {
        which: name,
        model: model.name.clone(),
        n: model.n(),
        m: model.m(),
    };
    if model.n() < q.len() || model.m() != r.len() {
        return Err(shape_err());
    }
    let mut diag = q.to_vec();
    for s in &model.states[q.len()..] {
        let weight = super::integral::integrated_state(&s.name)
            .and_then(|x| model.states[..q.len()].iter().position(|p| p.name == x))
            .map(|i| q[i] * INTEGRAL_WEIGHT_PER_S2)
            .ok_or_else(shape_err)?;
        diag.push(weight);
    }
    Ok((
        DMatrix::from_diagonal(&nalgebra::DVector::from_row_slice(&diag)),
        DMatrix::from_diagonal(&nalgebra::DVector::from_row_slice(r)),
    ))
}

/// The LQR weight of an integrator relative to its state's (1/s², see
/// [`weight_matrices`]).
const INTEGRAL_WEIGHT_PER_S2: f64 = 1.0;

/// The settings of a DE design (Table II by default).
#[derive(Debug, Clone, PartialEq)]
pub struct DeDesign {
    pub np: usize,
    pub f: f64,
    pub cr: f64,
    pub generations: usize,
    pub strategy: Strategy,
    pub bound: f64,
    pub wedge: Wedge,
    pub seed: u64,
    /// The noise bound of a discrete design (`design::noise`): the largest
    /// RMS servo command rate (rad/s) the IMU-class sensor noise may drive
    /// at any point; infinite: no bound (the paper's designs).
    pub max_noise_rate_radps: f64,
}

impl Default for DeDesign {
    fn default() -> Self {
        DeDesign {
            np: paper::DE_NP,
            f: paper::DE_F,
            cr: paper::DE_CR,
            generations: paper::DE_GENERATIONS,
            strategy: Strategy::Rand1Bin,
            bound: paper::DE_BOUND,
            wedge: Wedge {
                zeta: paper::WEDGE_ZETA,
                rho: paper::WEDGE_RHO,
                omega_max_radps: f64::INFINITY,
            },
            seed: 1,
            max_noise_rate_radps: f64::INFINITY,
        }
    }
}

/// A DE design's gain with its report (which carries evaluations, seconds, seed).
#[derive(Debug, Clone)]
pub struct DeOutcome {
    pub k: DMatrix<f64>,
    pub report: ControllerReport,
}

/// Runs the paper's DE search on `model`. The caller picks the thread count
/// by running this inside a rayon pool; the result does not depend on it.
pub fn de_design(
    model: &LinearModel,
    settings: &DeDesign,
    observer: &mut dyn Observer,
) -> Result<DeOutcome, DesignError> {
    let problem = problem_for(model, settings.wedge, settings.bound);
    let result = run_de(&problem, settings, observer)?;
    let k = problem.gain(&result.x);
    let report = analyze(model, "DE", &k, settings.wedge)?;
    Ok(outcome(k, report, &result, settings))
}

/// The DE search of `settings` on `problem`; an infeasible best is an error.
fn run_de(
    problem: &impl Problem,
    settings: &DeDesign,
    observer: &mut dyn Observer,
) -> Result<Solution, DesignError> {
    let de = DifferentialEvolution {
        population_size: settings.np,
        mutation_factor: settings.f,
        crossover_rate: settings.cr,
        max_generations: settings.generations,
        strategy: settings.strategy,
        seed: settings.seed,
        ..DifferentialEvolution::default()
    };
    let result = de.minimize_observed(problem, observer)?;
    if !result.evaluation.is_feasible() {
        return Err(DesignError::NoFeasibleGain {
            violation: result.evaluation.violation,
        });
    }
    Ok(result)
}

fn outcome(
    k: DMatrix<f64>,
    mut report: ControllerReport,
    result: &Solution,
    settings: &DeDesign,
) -> DeOutcome {
    report.evaluations = Some(result.evaluations);
    report.seconds = Some(result.elapsed_s);
    report.seed = Some(settings.seed);
    DeOutcome { k, report }
}

/// The DE search on the design points of `models` closed with `timing`:
/// maximize the smallest robustness over the points, the region at every
/// point (see [`super::robust`]); reported as `name`.
pub fn robust_de_design(
    models: &[LinearModel],
    timing: Timing,
    settings: &DeDesign,
    name: &str,
    observer: &mut dyn Observer,
) -> Result<DeOutcome, DesignError> {
    let points = design_points(models, timing)?;
    let mut problem = RobustProblem::new(points, settings.wedge, settings.bound)?;
    if settings.max_noise_rate_radps.is_finite() {
        problem = problem.with_noise_bound(settings.max_noise_rate_radps)?;
    }
    let result = run_de(&problem, settings, observer)?;
    let k = problem.gain(&result.x);
    let report = analyze_points(problem.points(), name, &k, settings.wedge)?;
    Ok(outcome(k, report, &result, settings))
}

/// The design point of every model, closed with `timing`.
pub fn design_points(
    models: &[LinearModel],
    timing: Timing,
) -> Result<Vec<DesignPoint>, DesignError> {
    Ok(models
        .iter()
        .map(|m| DesignPoint::new(m, timing))
        .collect::<Result<_, _>>()?)
}

/// The baselines of a discrete or multi-point study, each assessed at every
/// point: LQR1 and LQR2 solved (continuously) on the design states of the
/// first model ([`super::reduced`]), and in discrete time LQR1-d and LQR2-d
/// by discrete LQR on the same states at the points' rate
/// ([`paper_dlqr`]). Every gain feeds back the design states only. None
/// when the paper's weights do not fit the design states (not 5 states
/// and 2 inputs).
pub fn point_baselines(
    models: &[LinearModel],
    points: &[DesignPoint],
    wedge: Wedge,
) -> Result<Vec<ControllerReport>, DesignError> {
    let (first_model, first_point) = match (models.first(), points.first()) {
        (Some(m), Some(p)) => (m, p),
        _ => return Err(PointError::NoPoints.into()),
    };
    let reduced = design_state_model(first_model)?;
    let mut out = Vec::new();
    if weight_matrices(&reduced, PaperLqr::Lqr1, PaperLqr::Lqr1.name()).is_err() {
        // The paper's weights do not fit: no baselines to compare.
        return Ok(out);
    }
    for which in [PaperLqr::Lqr1, PaperLqr::Lqr2] {
        let k = paper_lqr(&reduced, which)?;
        out.push(analyze_points(points, which.name(), &k, wedge)?);
    }
    if let Timing::Discrete { rate_hz, .. } = first_point.timing {
        for which in [PaperLqr::Lqr1, PaperLqr::Lqr2] {
            let k = paper_dlqr(first_model, rate_hz, which)?;
            out.push(analyze_points(points, which.discrete_name(), &k, wedge)?);
        }
    }
    Ok(out)
}

/// The three fixed controllers of the study on `model`: LQR1 and LQR2 solved
/// from the paper's weights, and DEFC-paper (Table III) when `model` is the
/// paper's own.
pub fn baseline_controllers(
    model: &LinearModel,
    wedge: Wedge,
) -> Result<Vec<ControllerReport>, DesignError> {
    let mut out = Vec::new();
    for which in [PaperLqr::Lqr1, PaperLqr::Lqr2] {
        let k = paper_lqr(model, which)?;
        out.push(analyze(model, which.name(), &k, wedge)?);
    }
    if paper::is_paper_model(model) {
        out.push(analyze(
            model,
            "DEFC-paper",
            &paper::table_iii(&paper::DEFC_K),
            wedge,
        )?);
    }
    Ok(out)
}
