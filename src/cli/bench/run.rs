//! `heli bench run [--frames N] [--pairs N] [--json]`: closed-loop lockstep frames/s
//! through the real JSBSim host with the MCAP log on and off (the shipped
//! `jsbsim-de-10mph` scenario: DE designed at start-up, Table IV's offsets,
//! lateral stabilizer, limits), and the logging overhead.
//!
//! The runs come in pairs, one of each mode back to back (the order
//! alternating from pair to pair), each with its own host. The overhead is
//! `(t_on − t_off) / t_off` with `t_on` including closing the log (the
//! final flush). Two figures are printed, because this 2-vCPU
//! virtual machine's speed drifts by a third from second to second: the
//! best run of each mode against each other (`overhead_percent`; on a
//! shared machine the slower runs mostly measure other load), and the
//! median over the pairs of each pair's own overhead
//! (`overhead_percent_median_pair`; both runs of a pair see about the same
//! machine). The 1-minute load average is printed with the figures.

use super::median;
use crate::cli::run::load_scenarios;
use crate::cli::{CliResult, Failure};
use crate::pyenv::project_root;
use crate::run::{fly, FlightOptions, FlightReport};
use anyhow::anyhow;
use serde_json::json;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Frames per run.
    #[arg(long, default_value_t = 20_000)]
    pub frames: u64,
    /// Pairs of runs (one with logging, one without).
    #[arg(long, default_value_t = 5)]
    pub pairs: usize,
    /// Print the figures as JSON.
    #[arg(long)]
    pub json: bool,
}

/// The scenario benchmarked, relative to the project root.
pub const BENCH_SCENARIO: &str = "scripts/scenarios/jsbsim-de-10mph.toml";
/// The goal and the hard floor of issue 4, frames/s with logging on.
const GOAL_FRAMES_PER_S: f64 = 25_000.0;
const FLOOR_FRAMES_PER_S: f64 = 10_000.0;

fn load_average() -> Option<[f64; 3]> {
    let text = std::fs::read_to_string("/proc/loadavg").ok()?;
    let v: Vec<f64> = text
        .split_whitespace()
        .take(3)
        .filter_map(|s| s.parse().ok())
        .collect();
    (v.len() == 3).then(|| [v[0], v[1], v[2]])
}

pub fn run(args: Args) -> CliResult {
    if args.frames == 0 {
        return Err(Failure::input(anyhow!("--frames must be at least 1")));
    }
    if args.pairs == 0 {
        return Err(Failure::input(anyhow!("--pairs must be at least 1")));
    }
    crate::run::interrupt::install();
    let path = project_root().join(BENCH_SCENARIO);
    let mut loaded = load_scenarios(&[path])?;
    let (mut scenario, text) = loaded.remove(0);
    // The last recorded frame is the final state: N frames are N − 1 steps.
    scenario.duration_s = args.frames.saturating_sub(1).max(1) as f64 / scenario.rate_hz;
    let log_dir = std::env::temp_dir().join(format!("heli-bench-run-{}", std::process::id()));
    std::fs::create_dir_all(&log_dir).map_err(Failure::runtime)?;
    let load_before = load_average();
    let mut best: [Option<FlightReport>; 2] = [None, None];
    let mut pair_overheads = Vec::with_capacity(args.pairs);
    let total = |r: &FlightReport| r.loop_s + r.log_close_s;
    for pair in 0..args.pairs {
        let mut seconds = [0.0; 2];
        let modes = if pair % 2 == 0 { [0, 1] } else { [1, 0] };
        for mode in modes {
            let options = FlightOptions {
                log_dir: (mode == 1).then(|| log_dir.clone()),
                ..FlightOptions::default()
            };
            let r = fly(&scenario, &text, &options).map_err(Failure::runtime)?;
            if r.stop != crate::log::schema::StopReason::Completed {
                return Err(Failure::runtime(anyhow!(
                    "benchmark run stopped: {}",
                    r.message
                )));
            }
            seconds[mode] = total(&r);
            if best[mode].as_ref().is_none_or(|b| total(&r) < total(b)) {
                best[mode] = Some(r);
            }
        }
        pair_overheads.push(100.0 * (seconds[1] - seconds[0]) / seconds[0]);
    }
    let load_after = load_average();
    let log_bytes = best[1]
        .as_ref()
        .and_then(|r| r.log.as_ref())
        .and_then(|p| std::fs::metadata(p).ok())
        .map(|m| m.len());
    let _ = std::fs::remove_dir_all(&log_dir);
    let [Some(off), Some(on)] = best else {
        return Err(Failure::runtime(anyhow!("no benchmark run finished")));
    };
    let t_off = off.loop_s;
    let t_on = total(&on);
    let on_fps = on.frames as f64 / t_on;
    let median_pair = median(&pair_overheads);
    let figures = json!({
        "scenario": BENCH_SCENARIO, "frames": on.frames, "repeats": args.pairs, "pairs": args.pairs,
        "off": {"frames_per_s": off.frames as f64 / t_off, "loop_s": t_off},
        "on": {"frames_per_s": on_fps, "loop_s": on.loop_s, "log_close_s": on.log_close_s, "log_bytes": log_bytes},
        "overhead_percent": 100.0 * (t_on - t_off) / t_off,
        "overhead_percent_pairs": pair_overheads, "overhead_percent_median_pair": median_pair,
        "goal_frames_per_s": GOAL_FRAMES_PER_S, "floor_frames_per_s": FLOOR_FRAMES_PER_S,
        "load_average_before": load_before, "load_average_after": load_after,
    });
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&figures).expect("JSON serializes")
        );
    } else {
        println!(
            "{}: {} frames, {} pairs of runs, one host each",
            BENCH_SCENARIO, on.frames, args.pairs
        );
        println!(
            "logging off: {:>8.0} frames/s ({:.3} s)",
            off.frames as f64 / t_off,
            t_off
        );
        println!(
            "logging on:  {:>8.0} frames/s ({:.3} s loop + {:.3} s closing the log, {} bytes)",
            on_fps,
            on.loop_s,
            on.log_close_s,
            log_bytes.map_or("?".into(), |b| b.to_string())
        );
        println!(
            "logging overhead: {:.1} % of the run time without logging (best runs); \
             median over pairs {:.1} % (pairs: {})",
            100.0 * (t_on - t_off) / t_off,
            median_pair,
            pair_overheads
                .iter()
                .map(|p| format!("{p:.1}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
        println!(
            "goal {GOAL_FRAMES_PER_S:.0} frames/s (floor {FLOOR_FRAMES_PER_S:.0}): {}",
            if on_fps >= GOAL_FRAMES_PER_S {
                "met"
            } else if on_fps >= FLOOR_FRAMES_PER_S {
                "floor met, goal not"
            } else {
                "NOT met"
            }
        );
        if let (Some(b), Some(a)) = (load_before, load_after) {
            println!(
                "load average (1/5/15 min): before {:.2} {:.2} {:.2}, after {:.2} {:.2} {:.2}",
                b[0], b[1], b[2], a[0], a[1], a[2]
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}
