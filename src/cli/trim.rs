//! `heli trim`: trim and linearize the JSBSim plant at a list of speeds and
//! write the linear models (`jsbsim-{speed}{unit}.json`, the paper's
//! longitudinal 5-state model, and `jsbsim-{speed}{unit}-full.json`, every
//! state the host linearizes), with a table or JSON summary.

use super::{CliResult, Failure};
use crate::link::linear::{self, Provenance, LONGITUDINAL_INPUTS, LONGITUDINAL_STATES};
use crate::link::protocol::COMMAND_FIELDS;
use crate::link::{BlockingSession, HostConfig, Timeouts, TrimRequest};
use crate::model::{LinearModel, OperatingPoint};
use crate::units::{parse_speed_list, Speed, SpeedUnit};
use anyhow::Context;
use nalgebra::DMatrix;
use num_complex::Complex;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

/// Where the models go unless `--out-dir` says otherwise (under the
/// project root).
pub const DEFAULT_OUT_DIR: &str = "aircraft/xcell60/linear";

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Comma-separated trim speeds, in `--unit`.
    #[arg(long, default_value = "4,10,16")]
    speeds: String,
    /// The unit of `--speeds`: m/s, mph, kt, km/h, ft/s.
    #[arg(long, default_value = "mph")]
    unit: SpeedUnit,
    /// Output directory for the model files [default: <project>/aircraft/xcell60/linear].
    #[arg(long)]
    out_dir: Option<PathBuf>,
    /// Print the summary as JSON instead of a table.
    #[arg(long)]
    json: bool,
    /// Simulation step of the host, s.
    #[arg(long, default_value_t = crate::link::host::DEFAULT_DT_S)]
    dt: f64,
    /// Trim altitude above sea level, m.
    #[arg(long, default_value_t = 100.0)]
    altitude_m: f64,
}

/// One row of the summary (the `--json` shape).
#[derive(Debug, Serialize)]
struct TrimRow {
    speed: f64,
    unit: SpeedUnit,
    speed_mps: f64,
    controls: BTreeMap<String, f64>,
    theta_rad: f64,
    phi_rad: f64,
    residual: f64,
    iterations: u32,
    model_file: PathBuf,
    full_model_file: PathBuf,
    /// Of the longitudinal model, sorted by real part.
    eigenvalues: Vec<[f64; 2]>,
    /// Wall time of trim plus linearization, seen from here.
    seconds: f64,
    /// The host's own timings.
    trim_seconds: f64,
    linearize_seconds: f64,
}

#[derive(Debug, Serialize)]
struct Summary {
    trims: Vec<TrimRow>,
}

pub fn run(args: Args) -> CliResult {
    let speeds = parse_speed_list(&args.speeds, args.unit).map_err(Failure::input)?;
    if let Some(bad) = speeds.iter().find(|s| s.value < 0.0) {
        return Err(Failure::input(anyhow::anyhow!("speed {bad} is negative")));
    }
    if !(args.dt.is_finite() && args.dt > 0.0) {
        return Err(Failure::input(anyhow::anyhow!(
            "--dt {} must be a positive number of seconds",
            args.dt
        )));
    }
    if !args.altitude_m.is_finite() {
        return Err(Failure::input(anyhow::anyhow!(
            "--altitude-m {} is not finite",
            args.altitude_m
        )));
    }
    let out_dir = args
        .out_dir
        .clone()
        .unwrap_or_else(|| crate::pyenv::project_root().join(DEFAULT_OUT_DIR));
    std::fs::create_dir_all(&out_dir)
        .with_context(|| format!("cannot create the output directory {}", out_dir.display()))
        .map_err(Failure::input)?;

    let mut config = HostConfig::from_project().map_err(Failure::runtime)?;
    config.dt_s = args.dt;
    let mut session =
        BlockingSession::connect(&config, Timeouts::default()).map_err(Failure::link)?;
    let mut rows = Vec::with_capacity(speeds.len());
    for speed in &speeds {
        let row = trim_one(&mut session, *speed, &args, &out_dir)?;
        if !args.json {
            print_row(&row);
        }
        rows.push(row);
    }
    session.bye().map_err(Failure::link)?;
    if args.json {
        let text =
            serde_json::to_string_pretty(&Summary { trims: rows }).expect("the summary serializes");
        println!("{text}");
    }
    Ok(ExitCode::SUCCESS)
}

/// Trims and linearizes at one speed and writes its two model files.
fn trim_one(
    session: &mut BlockingSession,
    speed: Speed,
    args: &Args,
    out_dir: &Path,
) -> Result<TrimRow, Failure> {
    let t0 = Instant::now();
    let request = TrimRequest {
        altitude_m: Some(args.altitude_m),
        ..TrimRequest::at(speed.mps())
    };
    let trim = session.trim(&request).map_err(Failure::link)?;
    let lin = session.linearize().map_err(Failure::link)?;
    let seconds = t0.elapsed().as_secs_f64();

    let stem = format!("jsbsim-{}{}", speed.value, file_tag(speed.unit));
    let info = session.info();
    let provenance = Provenance {
        name: format!("{stem}-full"),
        source: format!(
            "JSBSim {} via the heli-link host: aircraft {}, dt {} s, level trim at {} ({} m/s) and {} m altitude, \
             central-difference linearization about the trim",
            info.jsbsim, info.aircraft, info.dt_s, speed, speed.mps(), args.altitude_m
        ),
        operating_point: OperatingPoint {
            speed: speed.value,
            unit: speed.unit,
            altitude_m: Some(args.altitude_m),
        },
        notes: Some(
            "Continuous-time A, B about the trim. JSBSim applies a command one frame late \
             against a zero-order-hold model (the host's protocol doc gives the frame)."
                .to_string(),
        ),
    };
    let bad_model = |e: crate::model::ModelError| {
        Failure::runtime(anyhow::anyhow!("the host's linearization at {speed}: {e}"))
    };
    let full = linear::full_model(&lin, &provenance).map_err(bad_model)?;
    let mut lon = linear::select(&full, &stem, &LONGITUDINAL_STATES, &LONGITUDINAL_INPUTS)
        .map_err(bad_model)?;
    lon.notes = Some(format!(
        "The longitudinal states and inputs of {stem}-full.json, picked out by name. {}",
        provenance.notes.as_deref().unwrap_or_default()
    ));
    let full_model_file = out_dir.join(format!("{stem}-full.json"));
    let model_file = out_dir.join(format!("{stem}.json"));
    write_model(&full_model_file, &full)?;
    write_model(&model_file, &lon)?;

    let mut eig = eigenvalues(&lon.a)
        .map_err(|e| Failure::runtime(anyhow::anyhow!("the longitudinal model at {speed}: {e}")))?;
    eig.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
    let r = trim.reply;
    Ok(TrimRow {
        speed: speed.value,
        unit: speed.unit,
        speed_mps: speed.mps(),
        controls: r.controls,
        theta_rad: r.theta_rad,
        phi_rad: r.phi_rad,
        residual: r.residual,
        iterations: r.iterations,
        model_file,
        full_model_file,
        eigenvalues: eig.iter().map(|z| [z.re, z.im]).collect(),
        seconds,
        trim_seconds: r.seconds,
        linearize_seconds: lin.seconds,
    })
}

/// The unit as it appears in a file name (no `/`).
pub(crate) fn file_tag(unit: SpeedUnit) -> &'static str {
    match unit {
        SpeedUnit::MetresPerSecond => "m_per_s",
        SpeedUnit::MilesPerHour => "mph",
        SpeedUnit::Knots => "kt",
        SpeedUnit::KilometresPerHour => "km_per_h",
        SpeedUnit::FeetPerSecond => "ft_per_s",
    }
}

fn write_model(path: &Path, model: &LinearModel) -> Result<(), Failure> {
    std::fs::write(path, model.to_json_string() + "\n")
        .with_context(|| format!("cannot write {}", path.display()))
        .map_err(Failure::runtime)
}

fn print_row(row: &TrimRow) {
    println!(
        "{} {} ({:.4} m/s): residual {:.2e} after {} iterations, {:.2} s (host: trim {:.2} s, linearize {:.2} s)",
        row.speed, row.unit, row.speed_mps, row.residual, row.iterations, row.seconds, row.trim_seconds, row.linearize_seconds
    );
    let controls: Vec<String> = COMMAND_FIELDS
        .iter()
        .filter_map(|name| row.controls.get(*name).map(|v| format!("{name} {v:+.5}")))
        .collect();
    println!("  controls  {}", controls.join("  "));
    println!(
        "  attitude  theta_rad {:+.5}  phi_rad {:+.5}",
        row.theta_rad, row.phi_rad
    );
    let eig: Vec<String> = row
        .eigenvalues
        .iter()
        .map(|[re, im]| {
            if *im == 0.0 {
                format!("{re:.4}")
            } else {
                format!("{re:.4}{im:+.4}j")
            }
        })
        .collect();
    println!("  eig(A_lon) {}", eig.join(", "));
    println!(
        "  wrote     {} and {}",
        row.model_file.display(),
        row.full_model_file.display()
    );
}

/// Convergence threshold of the Schur iteration (relative to machine
/// precision, nalgebra's usual choice).
const SCHUR_EPS: f64 = f64::EPSILON;
/// Iteration cap: Francis QR needs a few sweeps per eigenvalue; 1000 for a
/// 5x5 matrix only trips on a matrix that will not converge at all.
const SCHUR_MAX_ITER: usize = 1000;

/// Eigenvalues by a capped real Schur decomposition; `Err` instead of a
/// hang when the iteration does not converge. (A private stand-in until
/// `heli::control::eig` is merged.)
fn eigenvalues(a: &DMatrix<f64>) -> Result<Vec<Complex<f64>>, String> {
    if a.iter().any(|v| !v.is_finite()) {
        return Err("the matrix has non-finite entries".into());
    }
    nalgebra::Schur::try_new(a.clone(), SCHUR_EPS, SCHUR_MAX_ITER)
        .map(|s| s.complex_eigenvalues().iter().copied().collect())
        .ok_or_else(|| {
            format!("the Schur iteration did not converge in {SCHUR_MAX_ITER} iterations")
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Eigenvalue accuracy for these well-conditioned small matrices.
    const EIG_TOL: f64 = 1e-10;

    #[test]
    fn eigenvalues_of_a_known_matrix() {
        // Block diag([[0, 1], [-2, -2]], -3): eigenvalues -1 +- 1j and -3
        // (characteristic polynomial s^2 + 2 s + 2).
        let a = DMatrix::from_row_slice(3, 3, &[0.0, 1.0, 0.0, -2.0, -2.0, 0.0, 0.0, 0.0, -3.0]);
        let mut e = eigenvalues(&a).unwrap();
        e.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
        let want = [
            Complex::new(-3.0, 0.0),
            Complex::new(-1.0, -1.0),
            Complex::new(-1.0, 1.0),
        ];
        for (got, want) in e.iter().zip(want) {
            assert!((got - want).norm() < EIG_TOL, "{got} vs {want}");
        }
        assert!(eigenvalues(&DMatrix::from_element(2, 2, f64::NAN)).is_err());
    }

    #[test]
    fn file_tags_have_no_path_separators() {
        for u in [
            SpeedUnit::MetresPerSecond,
            SpeedUnit::MilesPerHour,
            SpeedUnit::Knots,
            SpeedUnit::KilometresPerHour,
            SpeedUnit::FeetPerSecond,
        ] {
            assert!(!file_tag(u).contains('/'));
        }
    }
}
