//! The `heli` command line: argument parsing and dispatch, one file per
//! subcommand.
//!
//! Every subcommand returns a [`CliResult`]; [`main`] maps it to the exit
//! code of [`exit::Exit`] (the README's table): a subcommand that ran
//! returns its `Exit` (0, 1 or 130), a [`Failure::Input`] exits 2, a
//! [`Failure::Runtime`] 3.

mod analyze;
mod args;
mod bench;
mod design;
pub mod exit;
mod plot;
mod progress;
mod replay;
mod report;
pub(crate) mod run;
mod schedule;
mod setup;
mod study;
mod sweep;
mod trim;
pub(crate) mod validate;

use clap::{Parser, Subcommand};
use exit::Exit;
use std::process::ExitCode;

/// Why a subcommand failed, which decides the exit code.
#[derive(Debug)]
pub enum Failure {
    /// Bad flags, files or values given by the user: exit 2.
    Input(anyhow::Error),
    /// Something failed while running: exit 3.
    Runtime(anyhow::Error),
}

impl Failure {
    pub fn input(e: impl Into<anyhow::Error>) -> Self {
        Failure::Input(e.into())
    }
    pub fn runtime(e: impl Into<anyhow::Error>) -> Self {
        Failure::Runtime(e.into())
    }
    /// A design failure: input when the model or settings given are at
    /// fault ([`crate::design::DesignError::is_input`]).
    pub fn design(e: crate::design::DesignError) -> Self {
        if e.is_input() {
            Failure::input(e)
        } else {
            Failure::runtime(e)
        }
    }
    /// The exit code this failure promises, and its error.
    pub fn into_exit(self) -> (Exit, anyhow::Error) {
        match self {
            Failure::Input(e) => (Exit::BadInput, e),
            Failure::Runtime(e) => (Exit::RuntimeFailure, e),
        }
    }
    /// A link failure: input when the host refused a value we were given.
    pub fn link(e: crate::link::LinkError) -> Self {
        if e.is_bad_input() {
            Failure::input(e)
        } else {
            Failure::runtime(e)
        }
    }
}

/// What every subcommand returns.
pub type CliResult = Result<Exit, Failure>;

#[derive(Debug, Parser)]
#[command(
    name = "heli",
    version,
    about = "Robust helicopter cruise-control design by differential evolution, proven on JSBSim"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// The paper's design study on a linear model: LQR1, LQR2, DEFC (printed), DE.
    Design(design::Args),
    /// Evaluate any gain on any model: r_c, poles, pole region.
    Analyze(analyze::Args),
    /// Plot run logs: u, w, q, theta, a1 and the commands; plant solid, linear prediction dashed.
    Plot(plot::Args),
    /// Replay a run log: versions, stop, plant against the linear prediction or a model.
    Replay(replay::Args),
    /// The main job: the paper's study on the JSBSim plant, with a report (`study paper`).
    Study(study::Args),
    /// Create or check the project's Python environment (.venv/, JSBSim).
    Setup(setup::Args),
    /// Trim and linearize the JSBSim plant at a list of speeds; write the linear models.
    Trim(trim::Args),
    /// Fly scenario files in lockstep (JSBSim or linear plant), one MCAP log per run.
    Run(run::Args),
    /// DE gain schedule over the JSBSim linearizations at a list of speeds.
    Schedule(schedule::Args),
    /// Sweeps: a scenario over a grid and a Monte Carlo, sharded (`sweep plan|run|report`).
    Sweep(sweep::Args),
    /// Timing benchmarks (`bench design`, `bench link`, `bench run`, `bench sweep`, `bench validate`).
    Bench(bench::Args),
    /// Sweep a controller over speeds × offsets × rates on the plant, with its closed-loop prediction and margins.
    Validate(validate::Args),
}

/// Parses the command line, runs the subcommand and returns its exit code.
pub fn main() -> ExitCode {
    restore_sigpipe();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Design(args) => design::run(args),
        Command::Analyze(args) => analyze::run(args),
        Command::Plot(args) => plot::run(args),
        Command::Replay(args) => replay::run(args),
        Command::Study(args) => study::run(args),
        Command::Setup(args) => setup::run(args),
        Command::Trim(args) => trim::run(args),
        Command::Run(args) => run::run(args),
        Command::Schedule(args) => schedule::run(args),
        Command::Sweep(args) => sweep::run(args),
        Command::Bench(args) => bench::run(args),
        Command::Validate(args) => validate::run(args),
    };
    let exit = match result {
        Ok(exit) => exit,
        Err(failure) => {
            let (exit, e) = failure.into_exit();
            print_error(&error_text(&e));
            exit
        }
    };
    exit.into()
}

/// Prints an error as the terminal gets it ([`crate::shown::message`]).
pub fn print_error(text: &str) {
    eprintln!("heli: error: {}", crate::shown::message(text));
}

/// An error and its causes on one line. The library's error messages already
/// quote their cause (`"... {path}: {source}"`), so a cause whose text is
/// already there is not repeated.
fn error_text(e: &anyhow::Error) -> String {
    let mut out = e.to_string();
    for cause in e.chain().skip(1) {
        let text = cause.to_string();
        if !out.contains(&text) {
            out.push_str(": ");
            out.push_str(&text);
        }
    }
    out
}

/// Dies quietly on a closed pipe (`heli design | head`) like other Unix
/// tools, instead of Rust's default of ignoring SIGPIPE and panicking in
/// `println!`.
fn restore_sigpipe() {
    // SAFETY: resetting a signal disposition to its default at start-up,
    // before any other thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}
