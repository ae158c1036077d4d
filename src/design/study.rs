//! The paper's design study on one linear model: LQR1 and LQR2 from the
//! paper's weights, the paper's printed DEFC gain (on the paper's own model
//! only), and a fresh DE search — each assessed the same way.

use super::paper;
use super::problem::GainProblem;
use crate::control::{self, ControlError, Wedge};
use crate::model::LinearModel;
use crate::optim::{DifferentialEvolution, Observer, OptimError, Strategy};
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
    #[error("gain is {rows}×{cols} but model {model:?} needs {m}×{n} (inputs × states)")]
    GainShape {
        rows: usize,
        cols: usize,
        m: usize,
        n: usize,
        model: String,
    },
    #[error("the paper's {which} weights are for 5 states and 2 inputs; model {model:?} has {n} states and {m} inputs")]
    WeightShape {
        which: &'static str,
        model: String,
        n: usize,
        m: usize,
    },
    #[error("DE found no gain inside the pole region (best total violation {violation:.3e}); widen --bound or relax --zeta/--rho")]
    NoFeasibleGain { violation: f64 },
}

impl DesignError {
    /// Whether what the user gave is at fault (a gain or model of the wrong
    /// shape, bad DE settings, a bad gains file), not the numerics.
    pub fn is_input(&self) -> bool {
        matches!(
            self,
            DesignError::GainShape { .. }
                | DesignError::WeightShape { .. }
                | DesignError::Gains(_)
                | DesignError::Optim(_)
        )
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
    #[serde(skip_serializing_if = "Option::is_none")]
    pub evaluations: Option<usize>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seconds: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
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
    let mut poles: Vec<[f64; 2]> = assessment.poles.iter().map(|p| [p.re, p.im]).collect();
    poles.sort_by(|x, y| x[0].total_cmp(&y[0]).then(x[1].total_cmp(&y[1])));
    Ok(ControllerReport {
        name: name.to_string(),
        k: super::gains::rows_of(k),
        rc: assessment.rc,
        poles,
        in_region: assessment.region.inside,
        min_damping: assessment.region.min_damping,
        max_real: assessment.region.max_real,
        max_speed_radps: assessment.region.max_speed_radps,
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

    fn weights(self) -> (&'static [f64; 5], &'static [f64; 2]) {
        match self {
            PaperLqr::Lqr1 => (&paper::LQR1_Q_DIAG, &paper::LQR1_R_DIAG),
            PaperLqr::Lqr2 => (&paper::LQR2_Q_DIAG, &paper::LQR2_R_DIAG),
        }
    }
}

/// LQR1 or LQR2: the paper's Q/R on `model` (which must have 5 states and 2 inputs).
pub fn paper_lqr(model: &LinearModel, which: PaperLqr) -> Result<DMatrix<f64>, DesignError> {
    let (q, r) = which.weights();
    if model.n() != q.len() || model.m() != r.len() {
        return Err(DesignError::WeightShape {
            which: which.name(),
            model: model.name.clone(),
            n: model.n(),
            m: model.m(),
        });
    }
    let q = DMatrix::from_diagonal(&nalgebra::DVector::from_row_slice(q));
    let r = DMatrix::from_diagonal(&nalgebra::DVector::from_row_slice(r));
    Ok(control::lqr(&model.a, &model.b, &q, &r)?.k)
}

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
    let de = DifferentialEvolution {
        population_size: settings.np,
        mutation_factor: settings.f,
        crossover_rate: settings.cr,
        max_generations: settings.generations,
        strategy: settings.strategy,
        seed: settings.seed,
        ..DifferentialEvolution::default()
    };
    let result = de.minimize_observed(&problem, observer)?;
    if !result.evaluation.is_feasible() {
        return Err(DesignError::NoFeasibleGain {
            violation: result.evaluation.violation,
        });
    }
    let k = problem.gain(&result.x);
    let mut report = analyze(model, "DE", &k, settings.wedge)?;
    report.evaluations = Some(result.evaluations);
    report.seconds = Some(result.elapsed_s);
    report.seed = Some(settings.seed);
    Ok(DeOutcome { k, report })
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
