//! `heli run SCENARIO... [--log-dir DIR] [--json] [--jobs N] [--no-preflight]
//! [--log-compression C] [--log-encoding json|cdr]`:
//! fly scenario files in lockstep (JSBSim host or linear model), one MCAP
//! log each, a summary per run. Each law is checked first on the plant's
//! full discrete linearization ([`crate::run::preflight`]); an unstable one
//! is not flown (exit 2) unless `--no-preflight` is given. The logs of one invocation go into its own run
//! directory `DIR/<UTC stamp>-<scenario>/`, and `DIR/latest` points at it
//! ([`crate::run::log_name`]). Exit codes and `--json` keys: [`crate::run`]
//! and [`crate::run::report`]; `--json` adds `log_dir` (the run directory,
//! or null when no run wrote a log).

use super::exit::Exit;
use super::{CliResult, Failure};
use crate::link::Fault;
use crate::log::{LogCompression, LogEncoding};
use crate::run::flight::{LogFormat, PreflightPolicy};
use crate::run::log_name::{what_of_scenarios, RunDir, LATEST};
use crate::run::report::{exit_of, to_json, to_text};
use crate::run::{fly_all, interrupt, FlightOptions, HOST_FAULT_ENV};
use crate::sim::scenario::Scenario;
use anyhow::anyhow;
use serde_json::json;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scenario files (TOML, see `scripts/scenarios/`).
    #[arg(required = true)]
    scenarios: Vec<PathBuf>,
    /// Directory for the run directories of MCAP logs (created if missing):
    /// each invocation writes into DIR/<UTC stamp>-<scenario>/, and
    /// DIR/latest points at the newest.
    #[arg(long, default_value = "logs")]
    log_dir: PathBuf,
    /// Print one JSON object for all runs instead of text.
    #[arg(long)]
    json: bool,
    /// Runs in parallel, one plant each [default: number of cores].
    #[arg(long)]
    jobs: Option<usize>,
    #[command(flatten)]
    log: LogFormatArgs,
    /// Fly even a law whose small-signal loop is unstable on the plant's
    /// full discrete linearization at the run's rate and delay (the
    /// preflight check, `crate::run::preflight`, otherwise refuses it with
    /// exit 2).
    #[arg(long)]
    no_preflight: bool,
}

/// How the logs are written (`heli run`, `heli sweep run`).
#[derive(Debug, clap::Args)]
pub(crate) struct LogFormatArgs {
    /// Chunk compression of the logs [default: none for JSBSim runs, which
    /// log while the host steps and have no time to compress; zstd for
    /// linear runs].
    #[arg(long, value_enum)]
    log_compression: Option<Compression>,
    /// Encoding of the logs' frame messages: `json` (log schema 1.4, what
    /// every JSON tool and older heli read) or `cdr` (log schema 2.0:
    /// binary ROS 2 CDR, which Foxglove reads; 0.4-0.6 of the bytes
    /// uncompressed, and several times faster to replay or plot).
    #[arg(long, value_enum, default_value_t = Encoding::Json)]
    log_encoding: Encoding,
}

impl LogFormatArgs {
    pub(crate) fn log_format(&self) -> LogFormat {
        LogFormat {
            compression: self.log_compression.map(LogCompression::from),
            encoding: self.log_encoding.into(),
        }
    }
}

/// `--log-compression` (also of `heli bench run`).
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub(crate) enum Compression {
    Zstd,
    Lz4,
    None,
}

impl From<Compression> for LogCompression {
    fn from(c: Compression) -> Self {
        match c {
            Compression::Zstd => LogCompression::Zstd,
            Compression::Lz4 => LogCompression::Lz4,
            Compression::None => LogCompression::None,
        }
    }
}

/// `--log-encoding` (also of `heli bench run` and `heli bench replay`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub(crate) enum Encoding {
    Json,
    Cdr,
}

impl From<Encoding> for LogEncoding {
    fn from(e: Encoding) -> Self {
        match e {
            Encoding::Json => LogEncoding::Json,
            Encoding::Cdr => LogEncoding::Cdr,
        }
    }
}

/// The test-only host fault from the environment, if set.
pub fn host_fault_from_env() -> Result<Option<Fault>, Failure> {
    match std::env::var(HOST_FAULT_ENV) {
        Ok(text) => text
            .parse()
            .map(Some)
            .map_err(|e: String| Failure::input(anyhow!("{HOST_FAULT_ENV}: {e}"))),
        Err(_) => Ok(None),
    }
}

/// Reads and checks every scenario before anything flies.
pub fn load_scenarios(paths: &[PathBuf]) -> Result<Vec<(Scenario, String)>, Failure> {
    paths
        .iter()
        .map(|p| Scenario::load_with_text(p).map_err(Failure::input))
        .collect()
}

pub fn run(args: Args) -> CliResult {
    interrupt::install();
    let scenarios = load_scenarios(&args.scenarios)?;
    if args.jobs == Some(0) {
        return Err(Failure::input(anyhow!("--jobs must be at least 1")));
    }
    let jobs = args
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let what = what_of_scenarios(scenarios.iter().map(|(s, _)| s.name.as_str()));
    let run_dir = RunDir::create(&args.log_dir, &what).map_err(Failure::input)?;
    if let Some(w) = &run_dir.latest_warning {
        eprintln!("heli: warning: {w}");
    }
    let options = FlightOptions {
        log_dir: Some(run_dir.path.clone()),
        fault: host_fault_from_env()?,
        log_format: args.log.log_format(),
        preflight: if args.no_preflight {
            PreflightPolicy::Skip
        } else {
            PreflightPolicy::Refuse
        },
        ..FlightOptions::default()
    };
    let flown = fly_all(&scenarios, &options, jobs);
    let log_dir = (!run_dir.discard_if_empty()).then_some(&run_dir.path);
    let exit = Exit::worst(flown.iter().map(exit_of));
    // A scenario that could not fly is an error on stderr in either mode.
    for ((s, _), f) in scenarios.iter().zip(&flown) {
        if f.is_err() {
            eprint!("heli: error: {}", to_text(s, f));
        }
    }
    if args.json {
        let runs: Vec<_> = scenarios
            .iter()
            .zip(&flown)
            .map(|((s, _), f)| to_json(s, f))
            .collect();
        println!(
            "{}",
            serde_json::to_string_pretty(
                &json!({"runs": runs, "log_dir": log_dir, "exit_code": exit.code()})
            )
            .expect("a JSON value serializes")
        );
    } else {
        for ((s, _), f) in scenarios.iter().zip(&flown) {
            if f.is_ok() {
                print!("{}", to_text(s, f));
            }
        }
        if let Some(dir) = log_dir {
            println!(
                "logs in {} ({} points there)",
                dir.display(),
                args.log_dir.join(LATEST).display()
            );
        }
    }
    if exit == Exit::Interrupted {
        eprintln!("heli: interrupted; the logs are closed and readable");
    }
    Ok(exit)
}
