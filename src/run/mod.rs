//! Flying scenarios: the closed-loop runs behind `heli run`, `heli bench run`.
//!
//! - [`resolve`]    — scenario → controller (designs made at start-up), flown trim put in;
//! - [`stabilizer`] — the lateral/directional LQR that holds the JSBSim lateral motion;
//! - [`jsbsim`]     — the JSBSim host as a [`crate::sim::runner::Plant`];
//! - [`plant`]      — JSBSim or linear, with the Ctrl-C check;
//! - [`recorder`]   — the runner's frames and events into the MCAP log;
//! - [`preflight`]  — the law's small-signal loop on the plant's full
//!   discrete linearization, checked before flying;
//! - [`watch`]      — the limit-cycle detector and the closed-loop prediction fed from the frames;
//! - [`log_name`]   — run directories `<log dir>/<UTC stamp>-<what>/`, `latest`, safe log names;
//! - [`prepare`]    — a scenario made ready to fly: plant started, law built, preflight checked;
//!   with `commands` (the commands the controller does not drive, and the limits) and
//!   `header` (what a run's log starts with);
//! - [`flight`]     — one run of a prepared scenario and its report;
//!
//! [`fly`] is one scenario end to end: [`prepare`] it, fly it once
//! ([`flight`]), shut the plant down.
//! - [`report`]     — the per-run summary (text and the `--json` object);
//! - [`batch`]      — several scenarios in parallel, one host each;
//! - [`progress`]   — simulated time against the total, on stderr;
//! - [`interrupt`]  — Ctrl-C.
//!
//! # Exit codes of `heli run`
//!
//! The worst run decides: 130 a run was interrupted (Ctrl-C), 3 a runtime
//! failure (host exited, hung past the frame timeout, sent a malformed
//! packet, a log or design failure), 2 bad input (scenario file, gains file,
//! a law the preflight finds unstable, [`preflight`]),
//! 1 a run diverged (NaN, attitude or speed beyond the
//! scenario's limits) or ended in a limit cycle, 0 every run completed ([`crate::cli::exit::Exit`]).
//! A host that does not exit after `bye` once every frame was flown is
//! killed, and the run keeps its stop and code (0 when completed) with the
//! warning "the host was killed after the run: ...": the log is complete
//! and the results stand; only the host misbehaved.
//!
//! # Test-only fault injection
//!
//! `HELI_HOST_FAULT=MODE@FRAME` (`exit`, `hang`, `garbage`, `nan`; see the
//! link protocol) is passed to every JSBSim host `heli run` starts. It
//! exists for `tests/run_faults.rs`; nothing else should set it.

pub mod batch;
mod commands;
pub mod flight;
mod header;
pub mod interrupt;
pub mod jsbsim;
pub mod log_name;
pub mod plant;
pub mod preflight;
pub mod prepare;
pub mod progress;
pub mod recorder;
pub mod report;
pub mod resolve;
pub mod stabilizer;
pub mod watch;

pub use batch::{fly_all, Flown};
pub use flight::{FlightError, FlightOptions, FlightReport, LogFormat};

use crate::log::schema::StopKind;
use crate::sim::scenario::Scenario;

/// Flies `scenario` (whose file text is `text`) once, as `options` say.
pub fn fly(
    scenario: &Scenario,
    text: &str,
    options: &FlightOptions,
) -> Result<FlightReport, FlightError> {
    let mut prepared = prepare::prepare(scenario, text, options)?;
    let mut report = prepared.fly(options.log_dir.as_deref(), options.log_format)?;
    // A host that already failed is killed by the drop instead. One that
    // fails only on the way out (no exit after `bye`) is killed too, but the
    // run was flown and its log is complete: its stop and exit code stand,
    // with a warning (module doc, "Exit codes").
    if matches!(report.stop, StopKind::Completed | StopKind::Diverged) {
        if let Err(e) = prepared.close() {
            report
                .warnings
                .push(format!("the host was killed after the run: {e}"));
        }
    }
    Ok(report)
}

/// The environment variable that injects a host fault (tests only).
pub const HOST_FAULT_ENV: &str = "HELI_HOST_FAULT";
