//! `heli replay LOG.mcap... [--model PATH] [--delay-frames N] [--json] [--tol X]`:
//! what a run was made with, and how far its plant error states were from
//! the linear predictions logged beside them (the open-loop one driven by
//! the plant's commands, and the closed-loop one that flies the same law on
//! the design model) and, with `--model`, from that model re-simulated from
//! the logged offset and commands. Several logs
//! (a shell glob) give one report each, in the order given.
//!
//! The normalized error is `RMS(other − plant) / (max − min of the logged
//! plant signal)` per state, as the plant validation defines it
//! (`aircraft/xcell60/README.md`); `--tol` checks it.
//!
//! Exit codes: 0 compared (and within `--tol`), 1 a normalized error above
//! `--tol` (stderr names each), 2 bad input (not a run log, a newer log
//! schema, a model that does not match the log, bad flags), 3 the
//! re-simulation failed. With several logs the worst decides (3, 2, 1, 0);
//! a log that cannot be read is reported on stderr and the others are still
//! replayed.
//!
//! `--json` prints one object per log (with several logs, `{"reports":
//! [OBJECT, ...], "exit_code": N}`, a failed log's OBJECT being `{"log",
//! "error", "exit_code"}`):
//!
//! - `log` (path), `truncated` (bool), `truncation` (where and why reading
//!   stopped early, or null);
//! - `scenario` (file name or null); `versions`: `software`, `log_schema`,
//!   `link_protocol`, `jsbsim` (null when unknown);
//! - `plant` (`"jsbsim"` | `"linear"`), `dt_s`, `duration_s` (planned),
//!   `frames` (plant frames read);
//! - `stop`: `{"reason", "message", "t_s"}` of the final stop event, or null
//!   (a truncated log has none);
//! - `comparisons`: `[{"against": "prediction" | "model" | "closed_loop",
//!   in that order, `closed_loop` when the log has the channel (log schema
//!   1.3 on), "model" (name or
//!   null), "delay_frames" (re-simulation only, else null), "frames"
//!   (frames compared), "states": [{"name", "unit", "rms", "max_abs",
//!   "t_max_s", "nrmse", "frames", "skipped"}]}]`; metrics are null when no
//!   frame had finite values, `nrmse` also when the logged signal is
//!   constant but the error is not;
//! - `tol` (or null), `within_tol` (bool, or null without `--tol`).

use super::exit::Exit;
use super::{args::load_model, CliResult, Failure};
use crate::log::{FrameChannel, RunInfo};
use crate::model::LinearModel;
use crate::number::plain;
use crate::replay::{exceeding, replay_log, Against, Comparison, Exceedance};
use crate::sim::scenario::MAX_DELAY_FRAMES;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The run logs (MCAP) to replay, one report each.
    #[arg(required = true)]
    pub logs: Vec<PathBuf>,
    /// Also compare with this linear model re-simulated from the log.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Input delay of the re-simulation in frames (default: the run's
    /// prediction delay from its scenario).
    #[arg(long, requires = "model")]
    pub delay_frames: Option<usize>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// Exit 1 when any normalized error exceeds this.
    #[arg(long, value_parser = parse_tol)]
    pub tol: Option<f64>,
}

fn parse_tol(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(x) if x.is_finite() && x >= 0.0 => Ok(x),
        _ => Err(format!("{text:?} is not a finite, non-negative number")),
    }
}

pub fn run(args: Args) -> CliResult {
    if let Some(d) = args.delay_frames.filter(|&d| d > MAX_DELAY_FRAMES) {
        return Err(Failure::input(anyhow::anyhow!(
            "--delay-frames {d} is more than {MAX_DELAY_FRAMES} (a scenario's longest delay)"
        )));
    }
    let model = args.model.as_deref().map(load_model).transpose()?;
    if let [log] = args.logs.as_slice() {
        let (exit, json) = replay_one(log, model.as_ref(), &args)?;
        if let Some(v) = json {
            println!("{v}");
        }
        return Ok(exit);
    }
    let mut reports = Vec::new();
    let mut exits = Vec::new();
    for (i, log) in args.logs.iter().enumerate() {
        if !args.json && i > 0 {
            println!();
        }
        let (exit, json) = match replay_one(log, model.as_ref(), &args) {
            Ok(done) => done,
            Err(failure) => {
                let (exit, e) = failure.into_exit();
                super::print_error(&format!("{}: {e:#}", log.display()));
                let failed =
                    json!({"log": log, "error": format!("{e:#}"), "exit_code": exit.code()});
                (exit, Some(failed))
            }
        };
        exits.push(exit);
        reports.extend(json);
    }
    let exit = Exit::worst(exits);
    if args.json {
        println!("{}", json!({"reports": reports, "exit_code": exit.code()}));
    } else {
        println!();
        println!(
            "{} logs replayed, exit code {}",
            args.logs.len(),
            exit.code()
        );
    }
    Ok(exit)
}

/// Replays one log: prints its text report (or returns its JSON object) and
/// its exit code.
fn replay_one(
    log: &Path,
    model: Option<&LinearModel>,
    args: &Args,
) -> Result<(Exit, Option<Value>), Failure> {
    let replayed = replay_log(log, model, args.delay_frames).map_err(|e| {
        if e.is_bad_input() {
            Failure::input(e)
        } else {
            Failure::runtime(e)
        }
    })?;
    let (run, comparisons) = (&replayed.info, &replayed.comparisons);
    let over = args.tol.map(|tol| exceeding(comparisons, tol));
    let json = args
        .json
        .then(|| to_json(run, comparisons, args.tol, over.as_deref()));
    if !args.json {
        print_text(run, comparisons);
    }
    match (args.tol, over) {
        (Some(tol), Some(over)) if !over.is_empty() => {
            for e in &over {
                eprintln!("heli: {}: {}", log.display(), describe(e, tol));
            }
            Ok((Exit::CheckFailed, json))
        }
        (Some(tol), _) => {
            if !args.json {
                println!("every normalized error is within --tol {tol}");
            }
            Ok((Exit::Success, json))
        }
        _ => Ok((Exit::Success, json)),
    }
}

fn describe(e: &Exceedance, tol: f64) -> String {
    let against = match (&e.model, e.against) {
        (Some(m), _) => format!("model `{m}`"),
        (None, Against::ClosedLoop) => "the logged closed-loop prediction".to_string(),
        (None, _) => "the logged prediction".to_string(),
    };
    match e.nrmse {
        Some(n) => format!(
            "state `{}` against {against}: normalized error {n:.4} exceeds --tol {tol}",
            e.state
        ),
        None => format!(
            "state `{}` against {against}: the logged signal is constant, so its non-zero error \
             cannot be normalized (counts as exceeding --tol {tol})",
            e.state
        ),
    }
}

fn stop_json(run: &RunInfo) -> Value {
    run.stop_event().map_or(
        Value::Null,
        |e| json!({"reason": e.data.get("reason"), "message": e.message, "t_s": e.t_s}),
    )
}

fn to_json(
    run: &RunInfo,
    comparisons: &[Comparison],
    tol: Option<f64>,
    over: Option<&[Exceedance]>,
) -> Value {
    let v = &run.versions;
    json!({
        "log": run.path,
        "truncated": run.truncated,
        "truncation": run.truncation,
        "scenario": run.scenario.as_ref().map(|s| &s.name),
        "versions": {
            "software": v.software,
            "log_schema": v.log_schema,
            "link_protocol": v.link_protocol,
            "jsbsim": v.jsbsim,
        },
        "plant": plant_name(run.setup.plant_kind),
        "dt_s": run.setup.dt_s,
        "duration_s": run.setup.duration_s,
        "frames": run.frames(FrameChannel::Plant),
        "stop": stop_json(run),
        "comparisons": comparisons.iter().map(|c| json!({
            "against": c.against.name(),
            "model": c.model,
            "delay_frames": c.delay_frames,
            "frames": c.frames,
            "states": c.states.iter().map(|s| json!({
                "name": s.name,
                "unit": s.unit.map(|u| u.symbol()),
                "rms": s.rms,
                "max_abs": s.max_abs,
                "t_max_s": s.t_max_s,
                "nrmse": s.nrmse,
                "frames": s.frames,
                "skipped": s.skipped,
            })).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
        "tol": tol,
        "within_tol": over.map(<[Exceedance]>::is_empty),
    })
}

/// Significant digits of the table's metrics.
const DIGITS: usize = 4;

/// A metric for the table, `-` when absent.
fn cell(x: Option<f64>) -> String {
    x.map_or_else(|| "-".to_string(), |v| plain(v, DIGITS))
}

fn print_text(run: &RunInfo, comparisons: &[Comparison]) {
    let v = &run.versions;
    let s = &run.setup;
    println!("run log   {}", run.path.display());
    if let Some(t) = &run.truncation {
        println!("TRUNCATED {t}");
    }
    println!(
        "scenario  {}",
        run.scenario.as_ref().map_or("(none)", |s| s.name.as_str())
    );
    println!(
        "versions  heli {}, log schema {}, link protocol {}, jsbsim {}",
        v.software,
        v.log_schema,
        v.link_protocol.as_deref().unwrap_or("(none)"),
        v.jsbsim.as_deref().unwrap_or("(none)")
    );
    let kind = plant_name(s.plant_kind);
    println!(
        "plant     {kind}, dt {} s, duration {} s, {} frames read",
        s.dt_s,
        s.duration_s,
        run.frames(FrameChannel::Plant)
    );
    match run.stop_event() {
        Some(e) => println!(
            "stop      {} at t = {} s: {}",
            e.data
                .get("reason")
                .and_then(Value::as_str)
                .unwrap_or("(no reason)"),
            e.t_s,
            e.message
        ),
        None => println!("stop      (no stop event: the log ends early)"),
    }
    for c in comparisons {
        let what = match (&c.model, c.delay_frames, c.against) {
            (Some(m), Some(d), _) => format!("model `{m}` re-simulated, input delay {d} frames"),
            (_, _, Against::ClosedLoop) => {
                "the logged closed-loop prediction (the same law on the design model)".to_string()
            }
            _ => {
                "the logged open-loop prediction (the design model driven by the plant's commands)"
                    .to_string()
            }
        };
        println!();
        println!("plant x_err against {what}: {} frames", c.frames);
        println!(
            "  {:<14} {:<6} {:>11} {:>11} {:>10} {:>11}",
            "state", "unit", "rms", "max |e|", "at t [s]", "nrmse"
        );
        for st in &c.states {
            println!(
                "  {:<14} {:<6} {:>11} {:>11} {:>10} {:>11}{}",
                st.name,
                st.unit.map_or("", |u| u.symbol()),
                cell(st.rms),
                cell(st.max_abs),
                st.t_max_s.map_or_else(|| "-".into(), |t| format!("{t:.3}")),
                cell(st.nrmse),
                if st.skipped > 0 {
                    format!("  ({} non-finite frames skipped)", st.skipped)
                } else {
                    String::new()
                }
            );
        }
    }
}

fn plant_name(kind: crate::log::PlantKind) -> &'static str {
    match kind {
        crate::log::PlantKind::Jsbsim => "jsbsim",
        crate::log::PlantKind::Linear => "linear",
    }
}
