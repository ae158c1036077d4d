//! `heli design`: the paper's study on one linear model — LQR1 and LQR2 from
//! the paper's Q/R, the printed DEFC gain (on the paper's model), and a fresh
//! DE search — reported side by side. With `--models` (several models) or
//! `--rate-hz` (discrete-time evaluation, `--delay-frames`), the DE runs the
//! robust problem over those design points (`design::robust`) and every
//! controller, LQR1-d/LQR2-d included in discrete time, is assessed at
//! every point (`controllers[].points[]` in `--json`).

use super::args::{default_model_path, load_model, with_threads, IntegralArgs, WedgeArgs};
use super::exit::Exit;
use super::progress::DeProgress;
use super::report::{model_json, print_point_reports, print_reports};
use super::{CliResult, Failure};
use crate::design::defaults::{de_defaults, servo_caveat, DeDefaults, TABLE_II};
use crate::design::gains::{DeRecord, GainsFile};
use crate::design::integral::{augment, Integral};
use crate::design::point::Timing;
use crate::design::reduced::design_state_model;
use crate::design::{
    analyze_points, baseline_controllers, de_design, design_points, paper, point_baselines, preset,
    robust_de_design, DeDesign,
};
use crate::optim::Strategy;
use serde_json::json;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Linear model file (default: the paper's nominal model).
    #[arg(long, conflicts_with = "models")]
    pub model: Option<PathBuf>,
    /// Multi-point design: comma-separated model files; the DE maximizes
    /// the smallest robustness over them, the region at every one.
    #[arg(long, value_delimiter = ',')]
    pub models: Option<Vec<PathBuf>>,
    /// Evaluate every gain in discrete time at this controller rate (Hz):
    /// ZOH plant, input delay and servo states, z-plane region, r_d.
    #[arg(long)]
    pub rate_hz: Option<f64>,
    /// Input delay in frames of the discrete evaluation (with --rate-hz).
    #[arg(long, default_value_t = crate::design::point::DEFAULT_DELAY_FRAMES, requires = "rate_hz")]
    pub delay_frames: usize,
    /// DE random seed; the result depends on it and on nothing else.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Population size.
    #[arg(long, default_value_t = paper::DE_NP)]
    pub np: usize,
    /// Generations.
    #[arg(long, default_value_t = paper::DE_GENERATIONS)]
    pub gens: usize,
    /// Mutation scaling constant F.
    #[arg(long, default_value_t = paper::DE_F)]
    pub f: f64,
    /// Crossover rate CR.
    #[arg(long, default_value_t = paper::DE_CR)]
    pub cr: f64,
    /// DE strategy.
    #[arg(long, value_enum, default_value_t = StrategyArg::Rand1bin)]
    pub strategy: StrategyArg,
    #[command(flatten)]
    pub wedge: WedgeArgs,
    /// Every gain is searched in [-bound, bound] [default: per model
    /// (`design::defaults`): Table II's 10; 2 for a continuous design on a
    /// JSBSim linearization; 0.3, the preset's, for a discrete design on a
    /// JSBSim `-servo` one and with --robust]. Likewise an --omega-max left at inf becomes 30 rad/s for a
    /// continuous design on a realistic-profile one.
    #[arg(long)]
    pub bound: Option<f64>,
    /// Worker threads for the DE population (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Write the DE gain to this gains file.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The robust preset: multi-point over the realistic JSBSim 4/10/16 mph
    /// linearizations with their servo states
    /// (`jsbsim-realistic-<v>mph-servo.json`) unless --models is given, at
    /// 100 Hz with one frame of delay, ω_max 30 rad/s unless --omega-max is
    /// given, integral action on u unless --integral is given; adds
    /// DE-robust (and LQR1-d, LQR2-d) to the report.
    #[arg(long, conflicts_with = "model")]
    pub robust: bool,
    #[command(flatten)]
    pub integral: IntegralArgs,
    /// Noise bound of a discrete design (rad/s RMS): the IMU-class sensor
    /// noise of the realistic plant may drive each servo command's rate to
    /// at most this RMS at every point (`design::noise`); `inf` for no
    /// bound. Default: the preset's 0.13 with --robust (with or without
    /// integral action), else none.
    #[arg(long, value_name = "RADPS")]
    pub max_noise_rate: Option<f64>,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum StrategyArg {
    Rand1bin,
    Best1bin,
}

impl StrategyArg {
    pub fn strategy(self) -> Strategy {
        match self {
            StrategyArg::Rand1bin => Strategy::Rand1Bin,
            StrategyArg::Best1bin => Strategy::Best1Bin,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            StrategyArg::Rand1bin => "rand1bin",
            StrategyArg::Best1bin => "best1bin",
        }
    }
}

pub fn run(mut args: Args) -> CliResult {
    if args.robust {
        args.models
            .get_or_insert_with(|| preset::models(&crate::pyenv::project_root()));
        args.rate_hz.get_or_insert(preset::RATE_HZ);
        if args.wedge.omega_max.is_infinite() {
            args.wedge.omega_max = preset::OMEGA_MAX_RADPS;
        }
    }
    let wedge = args.wedge.wedge()?;
    let integral = args.integral.integral(args.robust)?;
    if args.models.is_some() || args.rate_hz.is_some() {
        return run_points(args, wedge, &integral);
    }
    if args.max_noise_rate.is_some() {
        return Err(Failure::input(anyhow::anyhow!(
            "--max-noise-rate needs a discrete design (--rate-hz or --robust): the noise rate is per frame"
        )));
    }
    let path = args.model.clone().unwrap_or_else(default_model_path);
    let raw = load_model(&path)?;
    warn_servo_caveat(&raw);
    let model = augmented(&raw, &integral)?;
    let (settings, wedge) = settings(&args, wedge, de_defaults(&raw, Timing::Continuous))?;
    let mut reports = baseline_controllers(&model, wedge).map_err(Failure::design)?;
    let mut progress = DeProgress::new("DE", settings.generations);
    let outcome = with_threads(args.threads, || de_design(&model, &settings, &mut progress))?;
    progress.finish();
    let outcome = outcome.map_err(Failure::design)?;
    if let Some(out) = &args.out {
        let file = GainsFile::of_report(&outcome.report, &model, &path)
            .with_de(DeRecord::of(args.strategy.name(), &settings));
        file.save(out).map_err(Failure::runtime)?;
        if !args.json {
            eprintln!("heli: wrote the DE gain to {}", out.display());
        }
    }
    reports.push(outcome.report);
    if args.json {
        let doc = json!({ "model": model_json(&model, &path), "controllers": reports });
        println!("{doc}");
    } else {
        print_reports(&model, &path, &reports);
    }
    Ok(Exit::Success)
}

/// Says on stderr why a design on `model` will not fly, if it will not
/// (`design::defaults::servo_caveat`); the design is still made, as asked.
fn warn_servo_caveat(model: &crate::model::LinearModel) {
    if let Some(caveat) = servo_caveat(model) {
        eprintln!("heli: warning: {caveat}");
    }
}

/// `model` with the integrators of `integral` (`design::integral`).
fn augmented(
    model: &crate::model::LinearModel,
    integral: &Integral,
) -> Result<crate::model::LinearModel, Failure> {
    augment(model, integral).map_err(Failure::input)
}

/// The DE settings of the flags, with the design model's `defaults` for
/// the bound and region's speed limit the flags leave open (the bound is
/// the preset's with --robust); and the region.
fn settings(
    args: &Args,
    mut wedge: crate::control::Wedge,
    defaults: DeDefaults,
) -> Result<(DeDesign, crate::control::Wedge), Failure> {
    let default_bound = if args.robust {
        preset::BOUND
    } else {
        defaults.bound
    };
    let bound = args.bound.unwrap_or(default_bound);
    if !(bound.is_finite() && bound > 0.0) {
        return Err(Failure::input(anyhow::anyhow!(
            "--bound {bound} must be positive"
        )));
    }
    if wedge.omega_max_radps.is_infinite() {
        wedge.omega_max_radps = defaults.omega_max_radps;
    }
    let max_noise_rate_radps = match (args.max_noise_rate, args.robust) {
        (Some(x), _) => x,
        (None, true) => preset::MAX_NOISE_RATE_RADPS,
        (None, false) => f64::INFINITY,
    };
    if max_noise_rate_radps.is_nan() || max_noise_rate_radps <= 0.0 {
        return Err(Failure::input(anyhow::anyhow!(
            "--max-noise-rate {max_noise_rate_radps} must be positive (rad/s RMS), or inf for no bound"
        )));
    }
    let settings = DeDesign {
        np: args.np,
        f: args.f,
        cr: args.cr,
        generations: args.gens,
        strategy: args.strategy.strategy(),
        bound,
        wedge,
        seed: args.seed,
        max_noise_rate_radps,
    };
    Ok((settings, wedge))
}

/// `heli design --models ... / --rate-hz ...`: the robust design over design
/// points (`design::robust`), with the baselines assessed at every point.
fn run_points(args: Args, wedge: crate::control::Wedge, integral: &Integral) -> CliResult {
    let paths = match (&args.models, &args.model) {
        (Some(paths), _) => paths.clone(),
        (None, Some(path)) => vec![path.clone()],
        (None, None) => vec![default_model_path()],
    };
    let plain = paths
        .iter()
        .map(|p| load_model(p))
        .collect::<Result<Vec<_>, _>>()?;
    plain.iter().for_each(warn_servo_caveat);
    let models = plain
        .iter()
        .map(|m| augmented(m, integral))
        .collect::<Result<Vec<_>, _>>()?;
    let timing = match args.rate_hz {
        None => Timing::Continuous,
        Some(rate_hz) => {
            if !(rate_hz.is_finite() && rate_hz > 0.0) {
                return Err(Failure::input(anyhow::anyhow!(
                    "--rate-hz {rate_hz} must be finite and positive"
                )));
            }
            Timing::Discrete {
                rate_hz,
                delay_frames: args.delay_frames,
            }
        }
    };
    let defaults = models
        .first()
        .map_or(TABLE_II, |first| de_defaults(first, timing));
    let (settings, wedge) = settings(&args, wedge, defaults)?;
    let points = design_points(&models, timing).map_err(Failure::design)?;
    let mut reports = point_baselines(&models, &points, wedge).map_err(Failure::design)?;
    let name = if args.robust { preset::NAME } else { "DE" };
    if args.robust {
        // The paper's design (continuous, paper region, no integral
        // action, the bound given or Table II's) on the first model's
        // design states beside it; its integrator columns are zero.
        let paper_settings = DeDesign {
            wedge: crate::control::Wedge::PAPER,
            bound: args.bound.unwrap_or(paper::DE_BOUND),
            max_noise_rate_radps: f64::INFINITY,
            ..settings.clone()
        };
        let design_states = design_state_model(&plain[0]).map_err(|e| Failure::design(e.into()))?;
        let de = with_threads(args.threads, || {
            de_design(&design_states, &paper_settings, &mut ())
        })?
        .map_err(Failure::design)?;
        let mut k = nalgebra::DMatrix::zeros(de.k.nrows(), points[0].n_k());
        k.columns_mut(0, de.k.ncols()).copy_from(&de.k);
        let mut report = analyze_points(&points, "DE", &k, wedge).map_err(Failure::design)?;
        (report.evaluations, report.seconds, report.seed) =
            (de.report.evaluations, de.report.seconds, de.report.seed);
        reports.push(report);
    }
    let mut progress = DeProgress::new(name, settings.generations);
    let outcome = with_threads(args.threads, || {
        robust_de_design(&models, timing, &settings, name, &mut progress)
    })?;
    progress.finish();
    let outcome = outcome.map_err(Failure::design)?;
    if let Some(out) = &args.out {
        let file = GainsFile::of_report(&outcome.report, &models[0], &paths[0])
            .with_de(DeRecord::of(args.strategy.name(), &settings));
        file.save(out).map_err(Failure::runtime)?;
        if !args.json {
            eprintln!("heli: wrote the DE gain to {}", out.display());
        }
    }
    reports.push(outcome.report);
    let timing_json = match timing {
        Timing::Continuous => json!({"kind": "continuous"}),
        Timing::Discrete {
            rate_hz,
            delay_frames,
        } => {
            json!({"kind": "discrete", "rate_hz": rate_hz, "delay_frames": delay_frames})
        }
    };
    if args.json {
        let doc = json!({
            "model": model_json(&models[0], &paths[0]),
            "models": models.iter().zip(&paths).map(|(m, p)| model_json(m, p)).collect::<Vec<_>>(),
            "timing": timing_json,
            "integral": integral.label(),
            "controllers": reports,
        });
        println!("{doc}");
    } else {
        println!("timing: {timing_json}, integral: {}", integral.label());
        print_point_reports(&models, &paths, &reports);
    }
    Ok(Exit::Success)
}
