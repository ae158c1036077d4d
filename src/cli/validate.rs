//! `heli validate (--scenario FILE | --gains FILE | --schedule FILE)
//! [--plant-profile ideal|realistic] [--sensor-noise] [--speeds LIST]
//! [--scales LIST] [--rates LIST] [--max-nrmse X] [--out DIR] [--json]
//! [--jobs N]`: a controller over
//! speeds × offset scales × rates on the plant, with margins measured and
//! predicted ([`crate::validate`]). Exit 1 when the verdict fails.
//!
//! `--gains`/`--schedule` make the template: the JSBSim X-Cell 60 at
//! 10 mph, 4 s, the shipped scenarios' actuator limits (collective
//! −12.5..18 deg, cyclic ±8 deg), on the `ideal` profile unless
//! `--plant-profile` says otherwise. `--plant-profile` sets the JSBSim
//! profile of any template (default: the template's). Sensors fly as
//! `none` unless `--sensor-noise` keeps the template's sensor model
//! ([`crate::validate`], "Sensor noise").

use super::args::speed_list;
use super::{CliResult, Failure};
use crate::cli::exit::Exit;
use crate::link::Profile;
use crate::run::interrupt;
use crate::sim::scenario::Scenario;
use crate::units::{SpeedUnit, MPS_PER_MPH};
use crate::validate::report::{to_json, write_all};
use crate::validate::{validate, Case, Grid, PlantChoice, Validation};
use anyhow::anyhow;
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The template scenario (its controller, plant, limits, duration).
    #[arg(long, conflicts_with_all = ["gains", "schedule"])]
    scenario: Option<PathBuf>,
    /// A gains file (the JSBSim template, see the module doc).
    #[arg(long, conflicts_with = "schedule")]
    gains: Option<PathBuf>,
    /// A gain-schedule file (the JSBSim template).
    #[arg(long)]
    schedule: Option<PathBuf>,
    /// The JSBSim plant profile, `ideal` or `realistic` [default: the template's].
    #[arg(long)]
    plant_profile: Option<String>,
    /// Fly the template's sensor model (default: none, the true state).
    #[arg(long)]
    sensor_noise: bool,
    /// Cruise speeds, each with its unit ("10 mph") or a bare number in mph
    /// [default: 4,6,8,10,12,13,14,16].
    #[arg(long)]
    speeds: Option<String>,
    /// Multiples of Table IV's offsets [default: 0.01,0.1,0.3,1].
    #[arg(long, value_delimiter = ',')]
    scales: Option<Vec<f64>>,
    /// Controller rates, Hz [default: 50,100,200].
    #[arg(long, value_delimiter = ',')]
    rates: Option<Vec<f64>>,
    /// Largest closed-loop NRMSE per state at the smallest scale.
    #[arg(long, default_value_t = 0.05)]
    max_nrmse: f64,
    /// Directory for validate.md, validate.json and the heatmaps.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print the validation as one JSON object.
    #[arg(long)]
    json: bool,
    /// Speed-rate pairs flown at once, one host each [default: cores].
    #[arg(long)]
    jobs: Option<usize>,
}

/// The template scenario for `--gains`/`--schedule` (module doc).
fn template_text(kind: &str, file: &Path) -> String {
    format!(
        r#"name = "validate-{kind}"
[plant]
kind = "jsbsim"
aircraft = "xcell60"
profile = "ideal"
[trim]
speed = "10 mph"
[controller]
kind = "{kind}"
file = {file:?}
[initial]
u = "5 mph"
w = "5 mph"
[run]
rate_hz = 100
duration_s = 4
[limits]
actuators = {{ delta_coll = ["-12.5 deg", "18 deg"], delta_lon = ["-8 deg", "8 deg"] }}
"#
    )
}

/// The template scenario the flags name.
pub fn template(
    scenario: Option<&Path>,
    gains: Option<&Path>,
    schedule: Option<&Path>,
) -> Result<Scenario, Failure> {
    if let Some(p) = scenario {
        return Scenario::load(p).map_err(Failure::input);
    }
    let (kind, file) = match (gains, schedule) {
        (Some(g), None) => ("gains", g),
        (None, Some(s)) => ("schedule", s),
        _ => {
            return Err(Failure::input(anyhow!(
                "give one of --scenario, --gains or --schedule"
            )))
        }
    };
    let file = std::fs::canonicalize(file)
        .map_err(|e| Failure::input(anyhow!("{}: {e}", file.display())))?;
    let text = template_text(kind, &file);
    Scenario::parse(&text, Path::new("<validate template>"), Path::new(".")).map_err(Failure::input)
}

/// The profile flag, checked.
pub fn check_profile(profile: Option<&str>) -> Result<Option<Profile>, Failure> {
    profile
        .map(|p| {
            p.parse::<Profile>()
                .map_err(|e| Failure::input(anyhow!("--plant-profile: {e}")))
        })
        .transpose()
}

/// A bar on a terminal, a line per case otherwise (stderr).
fn progress(total_hint: usize) -> (Option<ProgressBar>, impl Fn(&Case, usize, usize) + Sync) {
    let bar = std::io::stderr().is_terminal().then(|| {
        let bar = ProgressBar::new(total_hint as u64);
        bar.set_style(
            ProgressStyle::with_template("validate [{bar:30}] {pos}/{len} {msg}")
                .expect("static template")
                .progress_chars("=> "),
        );
        bar
    });
    let b = bar.clone();
    let on_case = move |c: &Case, n: usize, total: usize| {
        let line = format!(
            "{} mph, scale {}, {} Hz: {}",
            c.speed_mph,
            c.scale,
            c.rate_hz,
            c.outcome.as_str()
        );
        match &b {
            Some(bar) => {
                bar.set_length(total as u64);
                bar.set_position(n as u64);
                bar.set_message(line);
            }
            None => eprintln!("[{n}/{total}] {line}"),
        }
    };
    (bar, on_case)
}

/// Runs a validation as the flags say (also for `heli bench validate`).
pub fn run_validation(
    template: &Scenario,
    choice: &PlantChoice,
    grid: &Grid,
    max_nrmse: f64,
    jobs: Option<usize>,
) -> Result<Validation, Failure> {
    if jobs == Some(0) {
        return Err(Failure::input(anyhow!("--jobs must be at least 1")));
    }
    let jobs = jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let total = grid.speeds_mph.len() * grid.scales.len() * grid.rates_hz.len();
    let (bar, on_case) = progress(total);
    let v = validate(template, choice, grid, max_nrmse, jobs, &on_case);
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    v.map_err(|e| {
        if e.is_input() {
            Failure::input(e)
        } else {
            Failure::runtime(e)
        }
    })
}

pub fn run(args: Args) -> CliResult {
    interrupt::install();
    let choice = PlantChoice {
        profile: check_profile(args.plant_profile.as_deref())?,
        sensor_noise: args.sensor_noise,
    };
    let template = template(
        args.scenario.as_deref(),
        args.gains.as_deref(),
        args.schedule.as_deref(),
    )?;
    let d = Grid::default();
    let grid = Grid {
        speeds_mph: match &args.speeds {
            Some(list) => speed_list("--speeds", list, SpeedUnit::MilesPerHour)?
                .iter()
                .map(|s| s.mps() / MPS_PER_MPH)
                .collect(),
            None => d.speeds_mph,
        },
        scales: args.scales.unwrap_or(d.scales),
        rates_hz: args.rates.unwrap_or(d.rates_hz),
    };
    if !(args.max_nrmse.is_finite() && args.max_nrmse > 0.0) {
        return Err(Failure::input(anyhow!(
            "--max-nrmse {} must be finite and positive",
            args.max_nrmse
        )));
    }
    let v = run_validation(&template, &choice, &grid, args.max_nrmse, args.jobs)?;
    if let Some(dir) = &args.out {
        write_all(&v, dir).map_err(Failure::runtime)?;
    }
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&to_json(&v)).expect("a JSON value serializes")
        );
    } else {
        println!("{}", v.verdict());
        if let Some(dir) = &args.out {
            println!("wrote {}", dir.join("validate.md").display());
        }
    }
    Ok(if v.passed() {
        Exit::Success
    } else {
        Exit::CheckFailed
    })
}
