//! The per-run summary `heli run` prints: a text block per run, or with
//! `--json` one object for all runs, and the exit code of the batch.
//!
//! # `--json` keys
//!
//! `{"runs": [RUN, ...], "log_dir": DIR, "exit_code": N}`, one RUN per
//! scenario in the order given (`log_dir`: the invocation's run directory,
//! null when no run wrote a log). A run that flew:
//!
//! - `scenario` (name), `file` (scenario path), `controller` (what the gains are);
//! - `log`: the MCAP file, or null without logging;
//! - `stop`: `completed`, `diverged`, `limit_cycle`, `host_exited`,
//!   `timeout`, `interrupted` or `error` (the log's stop reason); `message`:
//!   why;
//! - `limit_cycle` (bool): the run kept a limit cycle (chatter between the
//!   actuator stops or a sustained oscillation, [`crate::sim::limit_cycle`]);
//!   the message then says which;
//! - `frames` (frames recorded, including the final state), `seconds`
//!   (simulated), `wall_s` (lockstep loop), `frames_per_s`, `log_open_s`,
//!   `log_close_s`;
//! - `trim`: `{"speed_mps", "residual", "controls", "perturbation"}`
//!   (residual null on a linear plant; `controls` the trim commands by
//!   command field; `perturbation` the JSBSim plant's, null on a linear one);
//! - `metrics` (null when the loop did not finish): `{"states": [{"state",
//!   "unit", "settling_time_s" (null: not settled), "overshoot" (fraction of
//!   the initial error, null for a state starting at trim), "peak_abs",
//!   "final_error", "band"}], "peak_q" (peak |q| in the state's unit, null
//!   without q), "saturation": [{"field", "saturated_s"}], "command_rate":
//!   [{"field", "rms_per_s"}] (RMS of the command's frame-to-frame rate in
//!   the field's unit per second, [`crate::sim::metrics`])}`;
//! - `prediction_error`: `[{"state", "unit", "max_abs"}]`, largest
//!   |plant − linear prediction|;
//! - `closed_loop`: `[{"state", "nrmse"}]`, the closed-loop linear
//!   prediction's normalized RMS error (null: undefined, or it diverged);
//! - `preflight`: the preflight check ([`crate::run::preflight`]), null
//!   when skipped (`--no-preflight`): `{"stable", "plant", "rate_hz",
//!   "delay_frames", "loop_states", "spectral_radius", "worst_pole_z":
//!   [re, im], "worst_pole_s_per_s": [re, im]}`;
//! - `warnings`: the scenario's.
//!
//! A scenario that could not fly: `{"scenario", "file", "stop": "not_run",
//! "error": message, "input_error": bool}`, plus `preflight` (the object
//! above) when the preflight refused it.

use super::batch::Flown;
use super::flight::{FlightError, FlightReport};
use crate::cli::exit::Exit;
use crate::log::schema::StopKind;
use crate::number::plain;
use crate::shown::shown;
use crate::sim::scenario::Scenario;
use serde_json::{json, Value};
use std::fmt::Write;

/// The exit of one run (see [`crate::run`]).
pub fn exit_of(flown: &Flown) -> Exit {
    match flown {
        Ok(r) => match r.stop {
            StopKind::Completed => Exit::Success,
            StopKind::Diverged | StopKind::LimitCycle => Exit::CheckFailed,
            StopKind::Interrupted => Exit::Interrupted,
            StopKind::HostExited | StopKind::Timeout | StopKind::Error => Exit::RuntimeFailure,
        },
        Err(FlightError::Interrupted(_)) => Exit::Interrupted,
        Err(e) if e.is_input() => Exit::BadInput,
        Err(_) => Exit::RuntimeFailure,
    }
}

fn stop_name(s: StopKind) -> Value {
    Value::from(s.as_str())
}

/// Non-finite numbers as null (JSON has no NaN).
fn num(v: f64) -> Value {
    if v.is_finite() {
        json!(v)
    } else {
        Value::Null
    }
}

fn unit_of<'a>(r: &'a FlightReport, state: &str) -> &'a str {
    r.state_units
        .iter()
        .find(|(n, _)| n == state)
        .map_or("", |(_, u)| u.symbol())
}

/// One run as its `--json` object.
pub fn to_json(scenario: &Scenario, flown: &Flown) -> Value {
    let r = match flown {
        Ok(r) => r,
        Err(e) => {
            let mut not_run = json!({
                "scenario": scenario.name, "file": scenario.path, "stop": "not_run",
                "error": format!("{e}"), "input_error": e.is_input(),
            });
            if let FlightError::Unstable { preflight, .. } = e {
                not_run["preflight"] = preflight.to_json();
            }
            return not_run;
        }
    };
    let metrics = r.metrics.as_ref().map(|m| {
        json!({
            "states": m.states.iter().map(|s| json!({
                "state": s.name, "unit": unit_of(r, &s.name),
                "settling_time_s": s.settling_time_s.map(num), "overshoot": s.overshoot.map(num),
                "peak_abs": num(s.peak_abs), "final_error": num(s.final_error), "band": num(s.band),
            })).collect::<Vec<_>>(),
            "peak_q": m.state("q").map(|q| num(q.peak_abs)),
            "saturation": m.saturation.iter().map(|s| json!({
                "field": s.field, "saturated_s": num(s.saturated_s),
            })).collect::<Vec<_>>(),
            "command_rate": m.command_rate.iter().map(|c| json!({
                "field": c.field, "rms_per_s": c.rms_per_s.map(num),
            })).collect::<Vec<_>>(),
        })
    });
    json!({
        "scenario": r.scenario, "file": r.file, "controller": r.controller, "log": r.log,
        "stop": stop_name(r.stop), "message": r.message, "limit_cycle": r.limit_cycle.is_some(),
        "frames": r.frames, "seconds": num(r.sim_s), "wall_s": num(r.loop_s),
        "frames_per_s": num(r.frames_per_s()), "log_open_s": num(r.log_open_s), "log_close_s": num(r.log_close_s),
        "trim": {"speed_mps": num(r.trim_speed_mps), "residual": r.trim_residual.map(num),
                 "controls": r.trim_controls, "perturbation": r.perturbation},
        "metrics": metrics,
        "prediction_error": r.prediction_error.iter().map(|p| json!({
            "state": p.state, "unit": p.unit.to_string(), "max_abs": num(p.max_abs),
        })).collect::<Vec<_>>(),
        "closed_loop": r.closed_loop.iter().map(|c| json!({
            "state": c.state, "nrmse": c.nrmse.map(num),
        })).collect::<Vec<_>>(),
        "preflight": r.preflight.as_ref().map(|p| p.to_json()),
        "warnings": r.warnings,
    })
}

fn opt(v: Option<f64>, precision: usize) -> String {
    v.map_or_else(|| "-".to_string(), |x| format!("{x:.precision$}"))
}

/// One run as text for a terminal.
pub fn to_text(scenario: &Scenario, flown: &Flown) -> String {
    let mut out = String::new();
    let r = match flown {
        Ok(r) => r,
        Err(e) => {
            let _ = writeln!(out, "{}: not run: {e}", shown(&scenario.name));
            return out;
        }
    };
    let _ = writeln!(
        out,
        "{}: {} ({}); {} frames, {:.3} s simulated in {:.3} s ({:.0} frames/s)",
        shown(&r.scenario),
        stop_name(r.stop).as_str().unwrap_or("?"),
        r.message,
        r.frames,
        r.sim_s,
        r.loop_s,
        r.frames_per_s()
    );
    let _ = writeln!(out, "  controller: {}", r.controller);
    if let Some(p) = &r.preflight {
        let _ = writeln!(
            out,
            "  preflight: {} on {} {}, worst {}",
            if p.stable { "stable" } else { "UNSTABLE" },
            p.plant,
            p.timing_text(),
            p.worst_pole_text()
        );
    }
    if let Some(m) = &r.metrics {
        let _ = writeln!(
            out,
            "  {:<8} {:>8} {:>11} {:>10} {:>12} {:>12}",
            "state", "unit", "settle (s)", "overshoot", "peak |e|", "final e"
        );
        for s in &m.states {
            let _ = writeln!(
                out,
                "  {:<8} {:>8} {:>11} {:>10} {:>12} {:>12}",
                s.name,
                unit_of(r, &s.name),
                opt(s.settling_time_s, 3),
                opt(s.overshoot.map(|o| 100.0 * o), 1).to_string()
                    + if s.overshoot.is_some() { "%" } else { "" },
                plain(s.peak_abs, 5),
                plain(s.final_error, 5)
            );
        }
        if let Some(q) = m.state("q") {
            let _ = writeln!(out, "  peak |q|: {:.4} {}", q.peak_abs, unit_of(r, "q"));
        }
        let saturated: Vec<String> = m
            .saturation
            .iter()
            .filter(|s| s.saturated_s > 0.0)
            .map(|s| format!("{} {:.3} s", s.field, s.saturated_s))
            .collect();
        let _ = writeln!(
            out,
            "  saturation: {}",
            if saturated.is_empty() {
                "none".to_string()
            } else {
                saturated.join(", ")
            }
        );
    }
    for w in &r.warnings {
        let _ = writeln!(out, "  warning: {w}");
    }
    if let Some(log) = &r.log {
        let _ = writeln!(out, "  log: {}", log.display());
    }
    out
}
