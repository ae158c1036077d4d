//! `heli schedule --speeds 4,10,16 --unit mph [--out FILE] [--models-dir DIR] [--seed N] [--json]`:
//! the paper's DE design (objective `max r_c`, the pole wedge, Table II's
//! settings) on each JSBSim linearization `DIR/jsbsim-<speed><unit>.json`
//! written by `heli trim`, collected into a `heli-gain-schedule/1` file
//! (speed points, gains, trims, r_c, poles; [`crate::sim::schedule`]).

use super::trim::file_tag;
use super::{CliResult, Failure};
use crate::design::{de_design, DeDesign};
use crate::model::LinearModel;
use crate::pyenv::project_root;
use crate::sim::schedule::{GainPoint, GainSchedule, SchedulePoint};
use crate::units::{parse_speed_list, SpeedUnit};
use anyhow::{anyhow, Context};
use nalgebra::DVector;
use num_complex::Complex64;
use serde_json::json;
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Where the schedule goes unless `--out` says otherwise (project root).
pub const DEFAULT_OUT: &str = "aircraft/xcell60/schedule.json";

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Comma-separated design speeds, in `--unit`.
    #[arg(long, default_value = "4,10,16")]
    speeds: String,
    /// The unit of `--speeds`: m/s, mph, kt, km/h, ft/s.
    #[arg(long, default_value = "mph")]
    unit: SpeedUnit,
    /// The schedule file to write [default: <project>/aircraft/xcell60/schedule.json].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Where `heli trim` wrote the models [default: <project>/aircraft/xcell60/linear].
    #[arg(long)]
    models_dir: Option<PathBuf>,
    /// DE random seed (the same for every point).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
}

/// `path` relative to the directory `base` (both must exist).
fn relative_to(path: &Path, base: &Path) -> Result<PathBuf, Failure> {
    let parts = |p: &Path| -> Result<Vec<OsString>, Failure> {
        let canonical = p
            .canonicalize()
            .with_context(|| format!("cannot resolve {}", p.display()))
            .map_err(Failure::input)?;
        Ok(canonical.components().map(|c| c.as_os_str().to_os_string()).collect())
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

pub fn run(args: Args) -> CliResult {
    let mut speeds = parse_speed_list(&args.speeds, args.unit).map_err(Failure::input)?;
    speeds.sort_by(|a, b| a.mps().total_cmp(&b.mps()));
    let root = project_root();
    let models_dir = args
        .models_dir
        .clone()
        .unwrap_or_else(|| root.join(crate::cli::trim::DEFAULT_OUT_DIR));
    let out = args.out.clone().unwrap_or_else(|| root.join(DEFAULT_OUT));
    let out_dir = out.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(out_dir)
        .with_context(|| format!("cannot create {}", out_dir.display()))
        .map_err(Failure::input)?;

    let mut models: Vec<(PathBuf, LinearModel)> = Vec::new();
    for speed in &speeds {
        let path = models_dir.join(format!("jsbsim-{}{}.json", speed.value, file_tag(speed.unit)));
        if !path.is_file() {
            return Err(Failure::input(anyhow!(
                "no JSBSim linearization at {speed}: {} does not exist; run `heli trim --speeds {} --unit {}` first",
                path.display(),
                args.speeds,
                args.unit
            )));
        }
        let model = LinearModel::load(&path).map_err(Failure::input)?;
        if model.trim.is_none() {
            return Err(Failure::input(anyhow!(
                "{} has no trim; a schedule point needs the trim state and inputs (re-run `heli trim`)",
                path.display()
            )));
        }
        models.push((path, model));
    }
    let settings = DeDesign {
        seed: args.seed,
        ..DeDesign::default()
    };
    let mut points = Vec::new();
    let mut rows = Vec::new();
    for (path, model) in &models {
        let outcome = de_design(model, &settings, &mut ())
            .with_context(|| format!("DE design on {}", path.display()))
            .map_err(Failure::runtime)?;
        let trim = model.trim.as_ref().expect("checked above");
        let poles: Vec<Complex64> = outcome
            .report
            .poles
            .iter()
            .map(|[re, im]| Complex64::new(*re, *im))
            .collect();
        rows.push(json!({
            "speed": model.operating_point.speed, "unit": model.operating_point.unit,
            "model": path, "r_c": outcome.report.rc, "in_region": outcome.report.in_region,
            "max_real": outcome.report.max_real, "min_damping": outcome.report.min_damping,
            "poles": outcome.report.poles, "k": outcome.report.k,
        }));
        points.push(SchedulePoint {
            operating_point: model.operating_point.clone(),
            gains: GainPoint {
                k: outcome.k,
                x_trim: DVector::from_column_slice(&trim.x),
                u_trim: DVector::from_column_slice(&trim.u),
            },
            r_c: outcome.report.rc,
            poles,
            model: relative_to(path, out_dir)?.to_string_lossy().into_owned(),
        });
    }
    let (states, inputs) = match models.first() {
        Some((_, m)) => (m.states.clone(), m.inputs.clone()),
        None => return Err(Failure::input(anyhow!("--speeds is empty"))),
    };
    let schedule = GainSchedule::new(
        "de-jsbsim".into(),
        states,
        inputs,
        points,
        Some(format!(
            "heli schedule: DE/rand/1/bin (Np {}, F {}, CR {}, {} generations, gains in ±{}, seed {}) maximizing r_c \
             with every pole in Re <= {} and damping >= {}, on each JSBSim linearization; trims from the same files.",
            settings.np, settings.f, settings.cr, settings.generations, settings.bound, settings.seed,
            settings.wedge.rho, settings.wedge.zeta
        )),
    )
    .map_err(Failure::input)?;
    std::fs::write(&out, schedule.to_json_string() + "\n")
        .with_context(|| format!("cannot write {}", out.display()))
        .map_err(Failure::runtime)?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&json!({"out": out, "points": rows})).expect("JSON serializes")
        );
    } else {
        println!("{:>10} {:>10} {:>9} {:>10}  model", "speed", "r_c", "in region", "max real");
        for r in &rows {
            println!(
                "{:>6} {:<3} {:>10.6} {:>9} {:>10.4}  {}",
                r["speed"], r["unit"].as_str().unwrap_or(""), r["r_c"].as_f64().unwrap_or(f64::NAN),
                if r["in_region"].as_bool() == Some(true) { "yes" } else { "NO" },
                r["max_real"].as_f64().unwrap_or(f64::NAN),
                r["model"].as_str().unwrap_or("")
            );
        }
        println!("wrote {}", out.display());
    }
    Ok(ExitCode::SUCCESS)
}
