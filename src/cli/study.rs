//! `heli study paper`: the main job — the paper's design study on the JSBSim
//! plant, end to end, into one directory with a report (see [`crate::study`]):
//! by default a fresh run directory `logs/<UTC stamp>-study-paper/`, which
//! `logs/latest` points at.

use super::exit::Exit;
use super::run::LogFormatArgs;
use super::{CliResult, Failure};
use crate::run::log_name::RunDir;
use crate::study::{self, claims::Verdict, Progress, StudyOptions};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    which: Which,
}

#[derive(Debug, clap::Subcommand)]
enum Which {
    /// The paper's study: design, trim at 4/10/16 mph, fly, report.
    Paper(PaperArgs),
}

#[derive(Debug, clap::Args)]
struct PaperArgs {
    /// Output directory (report.md, figures, models, scenarios, logs)
    /// [default: a fresh run directory logs/<UTC stamp>-study-paper/, which
    /// logs/latest then points at]. A DIR whose logs/ already holds run logs
    /// is refused, so that two studies' logs are never mixed.
    #[arg(long)]
    out: Option<PathBuf>,
    /// DE seed of every DE design.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Runs flown at once (default: all cores).
    #[arg(long)]
    jobs: Option<usize>,
    /// The scenario files to fly (default: the project's scripts/scenarios).
    #[arg(long)]
    scenarios_dir: Option<PathBuf>,
    /// Also fly the envelope sweep (scripts/sweeps/envelope.toml) into
    /// OUT/sweep and add its report to the study's.
    #[arg(long)]
    sweep: bool,
    #[command(flatten)]
    log: LogFormatArgs,
}

/// Where the default run directories go.
const DEFAULT_ROOT: &str = "logs";

/// Exit 2 when `dir/logs` already holds `.mcap` files.
fn refuse_earlier_logs(dir: &Path) -> Result<(), Failure> {
    let logs = dir.join("logs");
    let earlier = std::fs::read_dir(&logs).is_ok_and(|mut d| {
        d.any(|e| e.is_ok_and(|e| e.path().extension().is_some_and(|x| x == "mcap")))
    });
    if earlier {
        return Err(Failure::input(anyhow::anyhow!(
            "--out {}: {} already holds the run logs of an earlier study, which would be mixed \
             with this one's; give a new directory, or leave --out out for a fresh one under logs/",
            dir.display(),
            logs.display()
        )));
    }
    Ok(())
}

struct Stages {
    start: Instant,
}

impl study::Progress for Stages {
    fn stage(&mut self, message: &str) {
        eprintln!(
            "heli study [{:>6.2} s] {message}",
            self.start.elapsed().as_secs_f64()
        );
    }
}

pub fn run(args: Args) -> CliResult {
    let Which::Paper(args) = args.which;
    let out = match &args.out {
        Some(dir) => {
            refuse_earlier_logs(dir)?;
            dir.clone()
        }
        None => {
            let run_dir =
                RunDir::create(Path::new(DEFAULT_ROOT), "study-paper").map_err(Failure::input)?;
            if let Some(w) = &run_dir.latest_warning {
                eprintln!("heli: warning: {w}");
            }
            run_dir.path
        }
    };
    eprintln!("heli study: writing into {}", out.display());
    let mut options = StudyOptions::paper(out);
    options.seed = args.seed;
    options.log_format = args.log.log_format();
    if let Some(dir) = args.scenarios_dir {
        options.scenarios_dir = dir;
    }
    if let Some(jobs) = args.jobs {
        if jobs == 0 {
            return Err(Failure::input(anyhow::anyhow!("--jobs must be at least 1")));
        }
        options.jobs = jobs;
    }
    crate::run::interrupt::install();
    let start = Instant::now();
    let mut stages = Stages { start };
    let mut result = study::paper_study(&options, &mut stages).map_err(Failure::runtime)?;
    stages.stage("write the report and figures");
    let t = Instant::now();
    let written = study::report::write(&result).map_err(Failure::runtime)?;
    result.timings.report_s = t.elapsed().as_secs_f64();
    let count = |v: Verdict| written.claims.iter().filter(|c| c.verdict == v).count();
    let front_runs = || {
        result
            .realistic
            .front
            .iter()
            .flat_map(|l| l.flown.iter().chain(&l.flown_noise_free))
    };
    let realistic_runs = || {
        result
            .realistic
            .runs
            .iter()
            .map(|(_, r)| r)
            .chain(front_runs())
    };
    let failed_runs = result.runs.iter().filter(|r| r.outcome.is_err()).count();
    let realistic_failed = realistic_runs().filter(|r| r.outcome.is_err()).count();
    let t = &result.timings;
    println!(
        "study done in {:.2} s (design {:.2} s, trim {:.2} s, runs {:.2} s, report {:.2} s): \
         {} runs ({} failed) on the ideal plant and the paper's model, {} on the realistic plant ({} of them for the settling-robustness front; {} failed), \
         claims: {} hold, {} do not hold, {} not tested",
        start.elapsed().as_secs_f64(),
        t.design_s,
        t.trim_s,
        t.runs_s,
        t.report_s,
        result.runs.len(),
        failed_runs,
        realistic_runs().count(),
        front_runs().count(),
        realistic_failed,
        count(Verdict::Holds),
        count(Verdict::DoesNotHold),
        count(Verdict::NotTested),
    );
    if args.sweep {
        stages.stage("fly the envelope sweep");
        envelope_sweep(&options, &written.report)?;
    }
    println!("report: {}", written.report.display());
    Ok(Exit::Success)
}

/// The shipped envelope sweep, relative to the project root.
pub const ENVELOPE_SWEEP: &str = "scripts/sweeps/envelope.toml";

/// Flies the envelope sweep into `out/sweep`, writes its report there and
/// appends its summary to the study's `report`.
fn envelope_sweep(options: &StudyOptions, report: &std::path::Path) -> Result<(), Failure> {
    let (out, jobs) = (&options.out_dir, options.jobs);
    let plan = super::sweep::load_plan(&crate::pyenv::project_root().join(ENVELOPE_SWEEP))?;
    let dir = out.join("sweep");
    let failure = |e: crate::sweep::SweepError| Failure::runtime(e);
    let opts = crate::sweep::exec::ExecOptions {
        out: dir.clone(),
        shard: crate::sweep::plan::Shard::WHOLE,
        jobs,
        keep_logs: crate::sweep::exec::KeepLogs::Failed,
        flight: crate::run::FlightOptions {
            log_format: options.log_format,
            ..crate::run::FlightOptions::default()
        },
        progress: true,
        refly: vec![],
    };
    let outcome = crate::sweep::exec::run_shard(&plan, &opts).map_err(failure)?;
    if outcome.interrupted {
        return Err(Failure::runtime(anyhow::anyhow!(
            "the envelope sweep was interrupted; run the study again to finish it"
        )));
    }
    let merged = crate::sweep::report::merge(std::slice::from_ref(&dir)).map_err(failure)?;
    crate::sweep::report::write_report(&merged, &dir).map_err(failure)?;
    let section =
        crate::sweep::report::summary_markdown(&merged, "sweep/sweep.md").map_err(failure)?;
    let mut text = std::fs::read_to_string(report).map_err(Failure::runtime)?;
    text.push_str(&section);
    std::fs::write(report, text).map_err(Failure::runtime)?;
    println!(
        "envelope sweep: {} cases, {} failing the criteria -> {}",
        merged.ran(),
        merged.failed.len(),
        dir.join("sweep.md").display()
    );
    Ok(())
}
