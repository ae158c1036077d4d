//! `heli bench run [--frames N] [--json]`: closed-loop lockstep frames/s
//! through the real JSBSim host with the MCAP log on and off (the shipped
//! `jsbsim-de-10mph` scenario: DE designed at start-up, Table IV's offsets,
//! lateral stabilizer, limits), and the logging overhead.
//!
//! Each mode runs three times, alternating (off, on, off, on, ...), each with its
//! own host; the faster run of each mode counts, since on a shared machine
//! the slower one mostly measures other load. The overhead is
//! `(t_on − t_off) / t_off` with `t_on` including closing the log (the
//! writer thread's flush). The 1-minute load average is printed with the
//! figures.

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
    /// Print the figures as JSON.
    #[arg(long)]
    pub json: bool,
}

/// The scenario benchmarked, relative to the project root.
pub const BENCH_SCENARIO: &str = "scripts/scenarios/jsbsim-de-10mph.toml";
/// Runs per mode (alternating).
const REPEATS: usize = 3;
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
    for _ in 0..REPEATS {
        for (mode, log) in [(0, None), (1, Some(log_dir.clone()))] {
            let options = FlightOptions {
                log_dir: log,
                ..FlightOptions::default()
            };
            let r = fly(&scenario, &text, &options).map_err(Failure::runtime)?;
            if r.stop != crate::log::schema::StopReason::Completed {
                return Err(Failure::runtime(anyhow!(
                    "benchmark run stopped: {}",
                    r.message
                )));
            }
            let total = |r: &FlightReport| r.loop_s + r.log_close_s;
            if best[mode].as_ref().is_none_or(|b| total(&r) < total(b)) {
                best[mode] = Some(r);
            }
        }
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
    let t_on = on.loop_s + on.log_close_s;
    let on_fps = on.frames as f64 / t_on;
    let figures = json!({
        "scenario": BENCH_SCENARIO, "frames": on.frames, "repeats": REPEATS,
        "off": {"frames_per_s": off.frames as f64 / t_off, "loop_s": t_off},
        "on": {"frames_per_s": on_fps, "loop_s": on.loop_s, "log_close_s": on.log_close_s, "log_bytes": log_bytes},
        "overhead_percent": 100.0 * (t_on - t_off) / t_off,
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
            "{}: {} frames, best of {} runs per mode, one host each",
            BENCH_SCENARIO, on.frames, REPEATS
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
            "logging overhead: {:.1} % of the run time without logging",
            100.0 * (t_on - t_off) / t_off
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
