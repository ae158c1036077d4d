//! `heli schedule --speeds 4,10,16 --unit mph [--out FILE | --in-place] [--models-dir DIR] [--seed N] [--json] [--profile P] [--robust] [--integral u[,w]|none]`:
//! the paper's DE design (objective `max r_c`, the pole wedge, Table II's
//! settings) on each JSBSim linearization `DIR/jsbsim-<speed><unit>.json`
//! (`jsbsim-realistic-...` with `--profile realistic`) written by `heli trim`, collected into a `heli-gain-schedule/1` file;
//! with `--robust`, the robust preset's one gain over every speed's servo model ([`crate::design::schedule::robust_schedule`])
//! (speed points, gains, trims, r_c, poles; [`crate::sim::schedule`]);
//! neighbouring points are kept on one branch ([`crate::design::schedule`]).
//! `--integral` augments every point's model with the integrators of
//! [`crate::design::integral`] (the robust preset's `u` by default with
//! `--robust`), so the schedule's gains and trims carry `int_u` by name.
//!
//! Where: `logs/<UTC stamp>-schedule/schedule.json` (a fresh run directory,
//! which `logs/latest` then points at) unless `--out FILE` says where, or
//! `--in-place` writes the project's own `aircraft/xcell60/schedule.json`
//! (saying which project root that is, [`crate::pyenv::project_root`]).

use super::args::{IntegralArgs, SpeedListArgs};
use super::exit::Exit;
use super::{CliResult, Failure};
use crate::design::integral::augment;
use crate::design::preset;
use crate::design::schedule::{design_schedule, robust_schedule, ScheduleDesignError};
use crate::design::DeDesign;
use crate::link::operating_point::model_stem;
use crate::model::LinearModel;
use crate::pyenv::{project_root_source, RootSource};
use crate::run::log_name::RunDir;
use anyhow::{anyhow, Context};
use serde_json::json;
use std::ffi::OsString;
use std::path::{Path, PathBuf};

/// Where `--in-place` writes the schedule, under the project root.
pub const DEFAULT_OUT: &str = "aircraft/xcell60/schedule.json";

/// Where the run directories go without `--out` or `--in-place`.
const RUNS_ROOT: &str = "logs";

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The design speeds.
    #[command(flatten)]
    speeds: SpeedListArgs,
    /// The schedule file to write [default: schedule.json in a fresh run
    /// directory logs/<UTC stamp>-schedule/, which logs/latest points at].
    #[arg(long, conflicts_with = "in_place")]
    out: Option<PathBuf>,
    /// Write the project's own schedule, <project>/aircraft/xcell60/schedule.json
    /// (a tracked file).
    #[arg(long)]
    in_place: bool,
    /// Where `heli trim` wrote the models [default: <project>/aircraft/xcell60/linear].
    #[arg(long)]
    models_dir: Option<PathBuf>,
    /// DE random seed of the first point. Each later point tries SEED,
    /// SEED+1, ... (at most 16) until the interpolation from the previous
    /// point is stable, so the seeds printed per point can differ.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Every gain is searched in [-bound, bound] [default: Table II's 10;
    /// with --robust the preset's ±0.3 (`heli design --robust`)]. The
    /// shipped JSBSim schedule uses 2, see the DE scenarios for why.
    #[arg(long)]
    bound: Option<f64>,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
    /// Design on this profile's linearizations (`heli trim --profile`).
    #[arg(long, value_enum, default_value_t = crate::link::Profile::Ideal)]
    profile: crate::link::Profile,
    /// The schedule of the robust preset (`heli design --robust`): one
    /// DE-robust gain over every speed's realistic servo model
    /// (`jsbsim-realistic-<speed><unit>-servo.json`) at 100 Hz with one
    /// frame of delay and ω_max 30 rad/s, held at every point with each
    /// point's trim, with integral action on u unless --integral is given.
    /// Implies --profile realistic.
    #[arg(long)]
    robust: bool,
    #[command(flatten)]
    integral: IntegralArgs,
}

/// `path` relative to the directory `base` (both must exist).
fn relative_to(path: &Path, base: &Path) -> Result<PathBuf, Failure> {
    let parts = |p: &Path| -> Result<Vec<OsString>, Failure> {
        let canonical = p
            .canonicalize()
            .with_context(|| format!("cannot resolve {}", p.display()))
            .map_err(Failure::input)?;
        Ok(canonical
            .components()
            .map(|c| c.as_os_str().to_os_string())
            .collect())
    };
    let (p, b) = (parts(path)?, parts(base)?);
    let common = p.iter().zip(&b).take_while(|(x, y)| x == y).count();
    let mut out = PathBuf::new();
    for _ in common..b.len() {
        out.push("..");
    }
    for c in &p[common..] {
        out.push(c);
    }
    Ok(out)
}

/// `--out`, the project's schedule with `--in-place`, or `schedule.json` in
/// a fresh run directory.
fn output_file(args: &Args, root: &Path, source: RootSource) -> Result<PathBuf, Failure> {
    if let Some(out) = &args.out {
        return Ok(out.clone());
    }
    if args.in_place {
        eprintln!(
            "heli: --in-place: writing the project's schedule under {} ({source})",
            root.display()
        );
        return Ok(root.join(DEFAULT_OUT));
    }
    let run_dir = RunDir::create(Path::new(RUNS_ROOT), "schedule").map_err(Failure::input)?;
    if let Some(w) = &run_dir.latest_warning {
        eprintln!("heli: warning: {w}");
    }
    Ok(run_dir.path.join("schedule.json"))
}

pub fn run(args: Args) -> CliResult {
    let mut speeds = args.speeds.speeds()?;
    speeds.sort_by(|a, b| a.mps().total_cmp(&b.mps()));
    let (root, source) = project_root_source();
    let models_dir = args
        .models_dir
        .clone()
        .unwrap_or_else(|| root.join(crate::cli::trim::DEFAULT_OUT_DIR));

    let profile = if args.robust {
        crate::link::Profile::Realistic
    } else {
        args.profile
    };
    let suffix = if args.robust { "-servo" } else { "" };
    let integral = args.integral.integral(args.robust)?;
    let mut models: Vec<(PathBuf, LinearModel)> = Vec::new();
    for speed in &speeds {
        let path = models_dir.join(format!("{}{suffix}.json", model_stem(*speed, profile)));
        if !path.is_file() {
            return Err(Failure::input(anyhow!(
                "no JSBSim linearization at {speed}: {} does not exist; run `heli trim --speeds {} --unit {} --profile {}` first and pass its directory (logs/latest) as --models-dir",
                path.display(),
                args.speeds.speeds,
                args.speeds.unit,
                profile
            )));
        }
        let model = LinearModel::load(&path).map_err(Failure::input)?;
        let model = augment(&model, &integral).map_err(Failure::input)?;
        models.push((path, model));
    }
    let bound = args.bound.unwrap_or(if args.robust {
        preset::BOUND
    } else {
        crate::design::paper::DE_BOUND
    });
    if !(bound.is_finite() && bound > 0.0) {
        return Err(Failure::input(anyhow!(
            "--bound {bound} must be finite and > 0"
        )));
    }
    // Made only once the input is known good, so a bad one leaves no
    // empty run directory.
    let out = output_file(&args, &root, source)?;
    let out_dir = out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(out_dir)
        .with_context(|| format!("cannot create {}", out_dir.display()))
        .map_err(Failure::input)?;
    let base = if args.robust {
        preset::settings()
    } else {
        DeDesign::default()
    };
    let settings = DeDesign {
        seed: args.seed,
        bound,
        ..base
    };
    // Model paths relative to the schedule file, as the format wants.
    let mut refs = Vec::new();
    for (path, _) in &models {
        refs.push((path.clone(), relative_to(path, out_dir)?));
    }
    let model_ref = |p: &PathBuf| {
        refs.iter().find(|(q, _)| q == p).map_or_else(
            || p.display().to_string(),
            |(_, r)| r.to_string_lossy().into_owned(),
        )
    };
    let designed = if args.robust {
        robust_schedule(&models, &settings, &model_ref)
    } else {
        design_schedule(&models, &settings, &model_ref)
    };
    let design = designed.map_err(|e| match e {
        ScheduleDesignError::NoTrim { .. } => Failure::input(e),
        ScheduleDesignError::Design { ref source, .. } if source.is_input() => Failure::input(e),
        other => Failure::runtime(other),
    })?;
    let schedule = design.schedule;
    let rows: Vec<_> = design
        .points
        .iter()
        .zip(schedule.points())
        .map(|(d, p)| {
            json!({
                "speed": p.operating_point.speed, "unit": p.operating_point.unit,
                "model": d.model, "seed": d.seed, "r_c": d.report.rc, "in_region": d.report.in_region,
                "max_real": d.report.max_real, "min_damping": d.report.min_damping,
                "poles": d.report.poles, "k": d.report.k, "segment_abscissa": d.segment_abscissa,
            })
        })
        .collect();
    std::fs::write(&out, schedule.to_json_string() + "\n")
        .with_context(|| format!("cannot write {}", out.display()))
        .map_err(Failure::runtime)?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&json!({"out": out, "points": rows}))
                .expect("JSON serializes")
        );
    } else {
        println!(
            "{:>10} {:>5} {:>10} {:>9} {:>10} {:>16}  model",
            "speed", "seed", "r_c", "in region", "max real", "segment abscissa"
        );
        for (d, p) in design.points.iter().zip(schedule.points()) {
            println!(
                "{:>10} {:>5} {:>10.6} {:>9} {:>10.4} {:>16}  {}",
                p.operating_point.speed().to_string(),
                d.seed,
                d.report.rc,
                if d.report.in_region { "yes" } else { "NO" },
                d.report.max_real,
                d.segment_abscissa
                    .map_or("-".to_string(), |s| format!("{s:.4}")),
                d.model.display()
            );
        }
        println!("wrote {}", out.display());
    }
    Ok(Exit::Success)
}
