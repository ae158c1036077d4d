//! `heli bench run [--frames N] [--pairs N] [--log-compression C]
//! [--log-encoding json|cdr] [--json]`: closed-loop lockstep frames/s
//! through the real JSBSim host with the MCAP log on and off (the shipped
//! `jsbsim-de-10mph` scenario: DE designed at start-up, Table IV's offsets,
//! lateral stabilizer, limits), and the logging overhead.
//!
//! One host is started and the scenario prepared once; then the runs come
//! in pairs, one of each mode back to back (the order alternating from pair
//! to pair), each a whole run from the reset to the trim plus the offsets,
//! through its own log file (created, written, finished, then deleted).
//! Reusing the host keeps a pair's two runs under a second apart: this
//! 2-vCPU virtual machine's speed drifts by a third over tens of seconds,
//! which is what made pairs that each started their own hosts spread from
//! −40 % to +60 %.
//!
//! The overhead is `(t_on − t_off) / t_off` with `t_on` including opening
//! the log (its metadata and set-up events) and closing it (the final
//! flush). Three figures are printed: the median over
//! the pairs of each pair's own overhead (`overhead_percent_median_pair`),
//! with its distribution-free 95 % interval
//! (`overhead_percent_median_pair_ci95`, from 6 pairs on); and the best
//! run of each mode against each other (`overhead_percent`; on a shared
//! machine the slower runs mostly measure other load). The 1-minute load
//! average is printed with the figures.

use super::{load_average, median, median_ci95};
use crate::cli::exit::Exit;
use crate::cli::run::{load_scenarios, Compression, Encoding};
use crate::cli::{CliResult, Failure};
use crate::log::{LogCompression, LogOptions};
use crate::pyenv::project_root;
use crate::run::flight::{FlightOptions, FlightReport, LogFormat};
use crate::run::prepare::prepare;
use anyhow::anyhow;
use serde_json::json;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Frames per run.
    #[arg(long, default_value_t = 20_000)]
    pub frames: u64,
    /// Pairs of runs (one with logging, one without), all on one host.
    #[arg(long, default_value_t = 10)]
    pub pairs: usize,
    /// Chunk compression of the logged runs [default: none, what JSBSim
    /// runs use].
    #[arg(long, value_enum)]
    pub log_compression: Option<Compression>,
    /// Encoding of the logged runs' frame messages.
    #[arg(long, value_enum, default_value_t = Encoding::Json)]
    pub log_encoding: Encoding,
    /// Print the figures as JSON.
    #[arg(long)]
    pub json: bool,
}

/// The scenario benchmarked, relative to the project root.
pub const BENCH_SCENARIO: &str = "scripts/scenarios/jsbsim-de-10mph.toml";
/// The goal and the hard floor of issue 4, frames/s with logging on.
const GOAL_FRAMES_PER_S: f64 = 25_000.0;
const FLOOR_FRAMES_PER_S: f64 = 10_000.0;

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
    let compression = args
        .log_compression
        .map_or(LogOptions::lockstep().compression, LogCompression::from);
    let format = LogFormat {
        compression: Some(compression),
        encoding: args.log_encoding.into(),
    };
    let measured = measure(&scenario, &text, &log_dir, args.pairs, format);
    let _ = std::fs::remove_dir_all(&log_dir);
    let Measured {
        best,
        pair_overheads,
        log_bytes,
        load_before,
        load_after,
    } = measured?;
    let [Some(off), Some(on)] = best else {
        return Err(Failure::runtime(anyhow!("no benchmark run finished")));
    };
    let t_off = total_s(&off);
    let t_on = total_s(&on);
    let on_fps = on.frames as f64 / t_on;
    let median_pair = median(&pair_overheads);
    let median_ci = median_ci95(&pair_overheads);
    let figures = json!({
        "scenario": BENCH_SCENARIO, "frames": on.frames, "repeats": args.pairs, "pairs": args.pairs,
        "off": {"frames_per_s": off.frames as f64 / t_off, "loop_s": off.loop_s},
        "on": {"frames_per_s": on_fps, "loop_s": on.loop_s, "log_open_s": on.log_open_s, "log_close_s": on.log_close_s, "log_bytes": log_bytes,
                "log_compression": compression.as_str(), "log_encoding": format.encoding.as_str()},
        "overhead_percent": 100.0 * (t_on - t_off) / t_off,
        "overhead_percent_pairs": pair_overheads, "overhead_percent_median_pair": median_pair,
        "overhead_percent_median_pair_ci95": median_ci.map(|(lo, hi)| [lo, hi]), "host_starts": 1,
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
            "{}: {} frames, {} pairs of runs on one host",
            BENCH_SCENARIO, on.frames, args.pairs
        );
        println!(
            "logging off: {:>8.0} frames/s ({:.3} s)",
            off.frames as f64 / t_off,
            t_off
        );
        println!(
            "logging on:  {:>8.0} frames/s ({:.4} s opening the log + {:.3} s loop + {:.4} s closing it, {} bytes, compression {}, encoding {})",
            on_fps,
            on.log_open_s,
            on.loop_s,
            on.log_close_s,
            log_bytes.map_or("?".into(), |b| b.to_string()),
            compression.as_str(),
            format.encoding.as_str()
        );
        println!(
            "logging overhead, % of the run time without logging: median over pairs {:.1} ({}); \
             best runs {:.1}; pairs: {}",
            median_pair,
            median_ci.map_or(
                "too few pairs for a 95 % interval".into(),
                |(lo, hi)| format!("95 % interval {lo:.1} to {hi:.1}")
            ),
            100.0 * (t_on - t_off) / t_off,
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
    Ok(Exit::Success)
}

/// A run's time: opening its log, its loop, and closing its log.
fn total_s(r: &FlightReport) -> f64 {
    r.log_open_s + r.loop_s + r.log_close_s
}

/// What the pairs of runs measured.
struct Measured {
    /// The fastest run without the log and with it.
    best: [Option<FlightReport>; 2],
    pair_overheads: Vec<f64>,
    log_bytes: Option<u64>,
    load_before: Option<[f64; 3]>,
    load_after: Option<[f64; 3]>,
}

/// Flies `pairs` pairs of runs on one host, logs into `log_dir`.
fn measure(
    scenario: &crate::sim::scenario::Scenario,
    text: &str,
    log_dir: &std::path::Path,
    pairs: usize,
    format: LogFormat,
) -> Result<Measured, Failure> {
    let mut prepared =
        prepare(scenario, text, &FlightOptions::default()).map_err(Failure::runtime)?;
    let load_before = load_average();
    let mut best: [Option<FlightReport>; 2] = [None, None];
    let mut pair_overheads = Vec::with_capacity(pairs);
    let mut log_bytes = None;
    for pair in 0..pairs {
        let mut seconds = [0.0; 2];
        let modes = if pair % 2 == 0 { [0, 1] } else { [1, 0] };
        for mode in modes {
            let r = prepared
                .fly((mode == 1).then_some(log_dir), format)
                .map_err(Failure::runtime)?;
            if r.stop != crate::log::schema::StopKind::Completed {
                return Err(Failure::runtime(anyhow!(
                    "benchmark run stopped: {}",
                    r.message
                )));
            }
            if let Some(path) = &r.log {
                // Deleted at once: forty runs of 37 MB would otherwise
                // fill the page cache the later runs write through.
                log_bytes = std::fs::metadata(path).ok().map(|m| m.len());
                let _ = std::fs::remove_file(path);
            }
            seconds[mode] = total_s(&r);
            if best[mode].as_ref().is_none_or(|b| total_s(&r) < total_s(b)) {
                best[mode] = Some(r);
            }
        }
        pair_overheads.push(100.0 * (seconds[1] - seconds[0]) / seconds[0]);
    }
    let load_after = load_average();
    prepared.close().map_err(Failure::runtime)?;
    Ok(Measured {
        best,
        pair_overheads,
        log_bytes,
        load_before,
        load_after,
    })
}
