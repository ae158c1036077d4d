//! `heli study paper`: the paper's whole study, transplanted to the JSBSim
//! plant, in one command.
//!
//! 1. **Design** on the paper's model: LQR1 and LQR2 from its Q/R, its
//!    printed DEFC gain, a fresh DE search — Table III, plus the stability
//!    radius with input-structured perturbations (`E = B`).
//! 2. **Trim** the JSBSim plant at 4, 10 and 16 mph and linearize there
//!    (models written to `DIR/models/`).
//! 3. **Design** LQR1, LQR2 and DE by the paper's method on the JSBSim
//!    10 mph linearization, and check each closed loop on the 4 and 16 mph
//!    linearizations.
//! 4. **Fly** the shipped scenarios ([`scenarios`]): each of the three on the
//!    JSBSim plant at 4, 10 and 16 mph from Table IV's offsets, and the
//!    paper's printed gains on the paper's linear model; every run logged to
//!    MCAP (`DIR/logs/`).
//! 5. **Fly the realistic plant** ([`realistic`]): the same designs, and
//!    the robust preset's `DE-robust`, `LQR1-d` and `LQR2-d`, on the
//!    `realistic` profile at 100 Hz with its sensor noise, at 4, 10, 13 and
//!    16 mph and into a head-wind gust (`DIR/realistic/`); and the front of
//!    settling against robustness ([`pareto`]): the preset redesigned at
//!    each level of its decay bound, each flown at 10 mph.
//! 6. **Report**: `DIR/report.md` and the paper's Figures 3–5 as PNGs, with
//!    the linear-vs-JSBSim errors of every run and a plain verdict on each
//!    of the paper's claims ([`claims`]).
//!
//! The designs in step 3 are the ones the runs make at start-up: the
//! scenarios design on the shipped 10 mph linearization with the same
//! method, seed and bound, DE is deterministic, and the study checks that
//! its fresh linearization equals the shipped one ([`Study::design_model_diff`]).

pub mod claims;
pub mod pareto;
pub mod realistic;
pub mod report;
pub mod scenarios;

use crate::control::Wedge;
use crate::design::{self, ControllerReport, DeDesign, DesignError};
use crate::link::{self, BlockingSession, HostConfig, Timeouts};
use crate::model::LinearModel;
use crate::replay::{replay_log, Comparison};
use crate::run::{fly_all, FlightOptions, FlightReport, LogFormat};
use crate::sim::scenario::Scenario;
use crate::units::{Speed, SpeedUnit};
use nalgebra::DMatrix;
use scenarios::StudyRun;
use std::path::{Path, PathBuf};
use std::time::Instant;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum StudyError {
    #[error("cannot write {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("the paper's model {path}: {source}")]
    Model {
        path: PathBuf,
        source: crate::model::ModelError,
    },
    #[error("design: {0}")]
    Design(#[from] DesignError),
    #[error("JSBSim host: {0}")]
    Link(#[from] link::LinkError),
    #[error("trim and linearization: {0}")]
    OperatingPoint(#[from] link::OperatingPointError),
    #[error("the study's scenario {file} does not load: {message}")]
    Scenario { file: PathBuf, message: String },
    #[error("the study needs {what} at {speed}; it is not among its speeds or scenarios")]
    Missing { what: String, speed: Speed },
    #[error("the robust preset's integral action: {0}")]
    Integral(#[from] crate::design::integral::IntegralError),
    #[error("{0}")]
    Preset(#[from] crate::design::preset::PresetError),
    #[error("the robust schedule: {0}")]
    Schedule(#[from] crate::design::schedule::ScheduleDesignError),
    #[error("the study has no {0} design on the JSBSim model")]
    NoDesign(String),
    #[error("plot {path}: {source}")]
    Plot {
        path: PathBuf,
        source: crate::plot::PlotError,
    },
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> StudyError + '_ {
    move |source| StudyError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// What the study does and where it writes.
#[derive(Debug, Clone)]
pub struct StudyOptions {
    pub out_dir: PathBuf,
    /// The paper's model file.
    pub paper_model: PathBuf,
    /// DE seed of every DE design.
    pub seed: u64,
    /// Operating points; the nominal one is designed on.
    pub speeds: Vec<Speed>,
    pub nominal: Speed,
    /// Where the shipped scenario files are.
    pub scenarios_dir: PathBuf,
    /// Runs flown at once (one JSBSim host each).
    pub jobs: usize,
    /// How the run logs are written (`heli run`'s `--log-encoding`, `--log-compression`).
    pub log_format: LogFormat,
}

impl StudyOptions {
    /// The paper's study: 4, 10, 16 mph, nominal 10 mph, the shipped scenarios.
    pub fn paper(out_dir: PathBuf) -> Self {
        let root = crate::pyenv::project_root();
        let mph = |v| Speed {
            value: v,
            unit: SpeedUnit::MilesPerHour,
        };
        StudyOptions {
            out_dir,
            paper_model: root.join("aircraft/xcell60/linear/paper-10mph.json"),
            seed: 1,
            speeds: vec![mph(4.0), mph(10.0), mph(16.0)],
            nominal: mph(10.0),
            scenarios_dir: root.join("scripts/scenarios"),
            jobs: std::thread::available_parallelism().map_or(1, |n| n.get()),
            log_format: LogFormat::default(),
        }
    }
}

/// Wall time of each stage, s.
#[derive(Debug, Clone, Default)]
pub struct Timings {
    pub design_s: f64,
    pub trim_s: f64,
    pub runs_s: f64,
    pub report_s: f64,
}

/// One controller's design and robustness on one model.
#[derive(Debug, Clone)]
pub struct Robustness {
    pub report: ControllerReport,
    /// r_c with input-structured perturbations: `E = B`, `H = I`.
    pub rc_input: f64,
}

/// A fixed gain's closed loop on another operating point's linear model.
#[derive(Debug, Clone)]
pub struct OffDesignCheck {
    pub controller: String,
    pub speed: Speed,
    pub max_real: f64,
    pub in_region: bool,
    pub rc: f64,
}

/// One flown run with what was measured from its log.
#[derive(Debug, Clone)]
pub struct FlownRun {
    pub run: StudyRun,
    pub outcome: Result<FlightReport, String>,
    /// The logged plant against the logged linear prediction.
    pub prediction: Option<Comparison>,
}

/// Everything the report is written from.
#[derive(Debug, Clone)]
pub struct Study {
    pub options: StudyOptions,
    pub paper_model: LinearModel,
    /// LQR1, LQR2, DEFC-paper, DE on the paper's model.
    pub paper_designs: Vec<Robustness>,
    /// The models at each speed, in `options.speeds` order.
    pub models: Vec<(Speed, PathBuf, LinearModel)>,
    pub trim_residuals: Vec<(Speed, f64)>,
    /// LQR1, LQR2, DE on the nominal JSBSim model.
    pub jsbsim_designs: Vec<Robustness>,
    /// The DE gain bound of the JSBSim designs (from the nominal DE scenario).
    pub jsbsim_de_bound: f64,
    /// Largest |difference| between the fresh nominal linearization's A, B
    /// and those of the model file the scenarios design on.
    pub design_model_diff: Option<f64>,
    pub off_design: Vec<OffDesignCheck>,
    pub runs: Vec<FlownRun>,
    /// The realistic profile's section.
    pub realistic: realistic::Realistic,
    pub timings: Timings,
}

/// Progress messages for the terminal.
pub trait Progress {
    fn stage(&mut self, message: &str);
}

/// The `r_c` of `report`'s gain on `model` with `E = B`, `H = I`.
fn with_input_structure(
    model: &LinearModel,
    report: ControllerReport,
    wedge: Wedge,
) -> Result<Robustness, DesignError> {
    let mut structured = model.clone();
    structured.e = model.b.clone();
    structured.h = DMatrix::identity(model.n(), model.n());
    structured.e_given = true;
    let k = design::gains::gain_from_rows(&report.k)?;
    let rc_input = design::analyze(&structured, &report.name, &k, wedge)?.rc;
    Ok(Robustness { report, rc_input })
}

/// LQR1, LQR2 (and DEFC-paper on the paper's model), then DE, each with
/// its input-structured radius.
fn design_all(model: &LinearModel, seed: u64, bound: f64) -> Result<Vec<Robustness>, DesignError> {
    let wedge = Wedge::PAPER;
    let mut reports = design::baseline_controllers(model, wedge)?;
    let de = design::de_design(
        model,
        &DeDesign {
            seed,
            bound,
            ..DeDesign::default()
        },
        &mut (),
    )?;
    reports.push(de.report);
    reports
        .into_iter()
        .map(|r| with_input_structure(model, r, wedge))
        .collect()
}

/// Runs the whole study; see the module doc.
pub fn paper_study(
    options: &StudyOptions,
    progress: &mut dyn Progress,
) -> Result<Study, StudyError> {
    let out = &options.out_dir;
    for sub in ["models", "logs"] {
        let dir = out.join(sub);
        std::fs::create_dir_all(&dir).map_err(io_err(&dir))?;
    }
    let mut timings = Timings::default();

    let planned = scenarios::study_files(&options.speeds)
        .into_iter()
        .map(|file| {
            let path = options.scenarios_dir.join(&file);
            scenarios::load(&path).map_err(|message| StudyError::Scenario {
                file: path,
                message,
            })
        })
        .collect::<Result<Vec<StudyRun>, _>>()?;
    let jsbsim_de_bound =
        scenarios::de_bound(&planned, options.nominal).ok_or_else(|| StudyError::Missing {
            what: "a DE design scenario".into(),
            speed: options.nominal,
        })?;
    let template = planned
        .iter()
        .find(|r| r.jsbsim && r.speed == options.nominal && r.controller == "DE")
        .cloned()
        .ok_or_else(|| StudyError::Missing {
            what: "a DE scenario on JSBSim".into(),
            speed: options.nominal,
        })?;
    let design_model_path = planned.iter().find_map(|r| match &r.scenario.controller {
        crate::sim::scenario::ControllerSpec::Design { model_path, .. } => Some(model_path.clone()),
        _ => None,
    });

    progress.stage("design on the paper's model (LQR1, LQR2, DEFC, DE)");
    let t = Instant::now();
    let paper_model =
        LinearModel::load(&options.paper_model).map_err(|source| StudyError::Model {
            path: options.paper_model.clone(),
            source,
        })?;
    let paper_designs = design_all(&paper_model, options.seed, design::paper::DE_BOUND)?;
    timings.design_s += t.elapsed().as_secs_f64();

    progress.stage("trim and linearize the JSBSim plant");
    let t = Instant::now();
    let config = HostConfig::from_project()?;
    let mut session = BlockingSession::connect(&config, Timeouts::default())?;
    let mut models = Vec::new();
    let mut trim_residuals = Vec::new();
    for speed in &options.speeds {
        let op = link::trim_and_linearize(&mut session, *speed, 100.0, None)?;
        for (stem, model) in [
            (op.stem.clone(), &op.lon),
            (format!("{}-full", op.stem), &op.full),
        ] {
            let path = out.join("models").join(format!("{stem}.json"));
            std::fs::write(&path, model.to_json_string() + "\n").map_err(io_err(&path))?;
        }
        trim_residuals.push((*speed, op.trim.reply.residual));
        models.push((
            *speed,
            out.join("models").join(format!("{}.json", op.stem)),
            op.lon,
        ));
    }
    session.bye()?;
    timings.trim_s = t.elapsed().as_secs_f64();

    progress.stage("design on the JSBSim nominal linearization (LQR1, LQR2, DE)");
    let t = Instant::now();
    let (nominal_file, nominal) = models
        .iter()
        .find(|(s, _, _)| *s == options.nominal)
        .map(|(_, p, m)| (p.clone(), m.clone()))
        .ok_or(StudyError::Missing {
            what: "a linearization".into(),
            speed: options.nominal,
        })?;
    let jsbsim_designs = design_all(&nominal, options.seed, jsbsim_de_bound)?;
    let design_model_diff = design_model_path
        .and_then(|p| LinearModel::load(p).ok())
        .filter(|m| m.a.shape() == nominal.a.shape() && m.b.shape() == nominal.b.shape())
        .map(|m| (&m.a - &nominal.a).amax().max((&m.b - &nominal.b).amax()));
    let mut off_design = Vec::new();
    for r in &jsbsim_designs {
        let k = design::gains::gain_from_rows(&r.report.k).map_err(DesignError::from)?;
        for (speed, _, model) in &models {
            let a = design::analyze(model, &r.report.name, &k, Wedge::PAPER)?;
            off_design.push(OffDesignCheck {
                controller: r.report.name.clone(),
                speed: *speed,
                max_real: a.max_real,
                in_region: a.in_region,
                rc: a.rc,
            });
        }
    }
    timings.design_s += t.elapsed().as_secs_f64();

    progress.stage("fly every run (JSBSim at each speed, the paper's gains on its linear model)");
    let t = Instant::now();
    let loaded: Vec<(Scenario, String)> = planned
        .iter()
        .map(|r| (r.scenario.clone(), r.text.clone()))
        .collect();
    let flight = FlightOptions {
        log_dir: Some(out.join("logs")),
        log_format: options.log_format,
        ..FlightOptions::default()
    };
    let flown = fly_all(&loaded, &flight, options.jobs);
    let runs: Vec<FlownRun> = planned
        .into_iter()
        .zip(flown)
        .map(|(run, outcome)| {
            let outcome = outcome.map_err(|e| e.to_string());
            let prediction = outcome
                .as_ref()
                .ok()
                .and_then(|r| r.log.as_ref())
                .and_then(|log| replay_log(log, None, None).ok())
                .and_then(|replayed| replayed.comparisons.into_iter().next());
            FlownRun {
                run,
                outcome,
                prediction,
            }
        })
        .collect();
    timings.runs_s = t.elapsed().as_secs_f64();

    let transition_file = options.scenarios_dir.join(realistic::TRANSITION_SCENARIO);
    let transition = scenarios::load(&transition_file).map_err(|message| StudyError::Scenario {
        file: transition_file.clone(),
        message,
    })?;
    let realistic = realistic::fly_realistic(
        out,
        &crate::pyenv::project_root(),
        realistic::Templates {
            nominal: &template,
            transition: &transition,
        },
        (&jsbsim_designs, &nominal, &nominal_file),
        (options.jobs, options.log_format),
        progress,
    )?;
    timings.design_s += realistic.design_s;
    timings.runs_s += realistic.runs_s;

    Ok(Study {
        options: options.clone(),
        paper_model,
        paper_designs,
        models,
        trim_residuals,
        jsbsim_designs,
        jsbsim_de_bound,
        design_model_diff,
        off_design,
        runs,
        realistic,
        timings,
    })
}
