//! `heli bench replay [--log PATH] [--duration-s S] [--log-encoding json|cdr]
//! [--model PATH] [--repeats N] [--plot-repeats N] [--json]`: the wall time, CPU time and peak memory of
//! `heli replay` on a long linear log, against the goals for an hour at
//! 1 kHz (3.6 M frames): at most [`GOAL_WALL_S`] and [`GOAL_RSS_MB`].
//!
//! Without `--log` the log is the shipped `paper-defc-linear` scenario
//! flown for `--duration-s` (default 3,600 s, at its 1 kHz), written once
//! to `logs/bench/replay-<S>s.mcap` under the project root and reused by
//! later runs: flying it takes minutes. `--log-encoding cdr` flies and
//! replays `replay-<S>s-cdr.mcap` instead, the same flight in the CDR
//! encoding (log schema 2), to time the two encodings against each other. It is flown under a `-partial` name
//! and renamed when complete, so an interrupted flight is never reused.
//!
//! Each repeat runs `heli replay LOG --json` (with `--model`, also the
//! re-simulation) as a child process, end to end. Its CPU time (user +
//! system) and peak resident set (`ru_maxrss`) are the `wait4` resource
//! usage of that child alone, not of the benchmark or the flight. The
//! figures are the median over the repeats, each repeat printed too, with
//! the 1-minute load average (on a shared machine wall time measures the
//! other load as well).
//!
//! Then `heli plot LOG` (the default figure, into a temporary PNG) is timed
//! the same way `--plot-repeats` times (default 1, 0 to skip): plotting
//! streams the log too (`crate::plot::stream`), so its peak memory should
//! not grow with the log either. Its figures are extra keys (`plot_*`) of
//! the `--json` object.

use super::median;
use crate::cli::exit::Exit;
use crate::cli::run::{load_scenarios, Encoding};
use crate::cli::{CliResult, Failure};
use crate::log::LogEncoding;
use crate::pyenv::project_root;
use crate::run::{fly, FlightOptions, LogFormat};
use crate::sim::scenario::MAX_PLAIN_FRAMES;
use anyhow::{anyhow, Context};
use serde_json::json;
use std::ffi::OsStr;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

/// The goals of the hardening issue for an hour's log at 1 kHz.
pub const GOAL_WALL_S: f64 = 5.0;
pub const GOAL_RSS_MB: f64 = 200.0;
/// The log length the goals are for: 3,600 s at 1 kHz.
pub const GOAL_FRAMES: u64 = 3_600_000;

/// The scenario flown for the log, relative to the project root.
const SCENARIO: &str = "scripts/scenarios/paper-defc-linear.toml";

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Replay this log instead of the benchmark's own.
    #[arg(long)]
    log: Option<PathBuf>,
    /// Length of the benchmark's own log, s (at the scenario's 1 kHz).
    #[arg(long, default_value_t = 3600.0)]
    duration_s: f64,
    /// Encoding of the benchmark's own log (ignored with `--log`).
    #[arg(long, value_enum, default_value_t = Encoding::Json)]
    log_encoding: Encoding,
    /// Also re-simulate this linear model (`heli replay --model`).
    #[arg(long)]
    model: Option<PathBuf>,
    /// Replays timed.
    #[arg(long, default_value_t = 3)]
    repeats: usize,
    /// Plots timed (`heli plot LOG`), after the replays; 0: none.
    #[arg(long, default_value_t = 1)]
    plot_repeats: usize,
    #[arg(long)]
    json: bool,
}

/// One timed replay.
struct Sample {
    wall_s: f64,
    cpu_s: f64,
    max_rss_mb: f64,
}

pub fn run(args: Args) -> CliResult {
    if args.repeats == 0 {
        return Err(Failure::input(anyhow!("--repeats must be at least 1")));
    }
    crate::run::interrupt::install();
    let log = match &args.log {
        Some(p) => p.clone(),
        None => own_log(args.duration_s, args.log_encoding.into())?,
    };
    let bytes = std::fs::metadata(&log)
        .with_context(|| format!("reading {}", log.display()))
        .map_err(Failure::Input)?
        .len();
    let mut samples = Vec::with_capacity(args.repeats);
    let mut frames = None;
    for _ in 0..args.repeats {
        let (sample, report) = replay_once(&log, args.model.as_deref())?;
        frames = report["frames"].as_u64();
        samples.push(sample);
    }
    let mut plots = Vec::with_capacity(args.plot_repeats);
    for _ in 0..args.plot_repeats {
        plots.push(plot_once(&log)?);
    }
    let (wall_s, cpu_s, rss_mb) = medians(&samples).unwrap_or((f64::NAN, f64::NAN, f64::NAN));
    let plot_medians = medians(&plots);
    // The goals are for an hour's log; a shorter one is timed, not judged.
    let met = frames
        .filter(|&f| f >= GOAL_FRAMES)
        .map(|_| wall_s <= GOAL_WALL_S && rss_mb <= GOAL_RSS_MB);
    let load = super::load_average().map(|l| l[0]);
    if args.json {
        let each = |samples: &[Sample]| -> Vec<_> {
            samples
                .iter()
                .map(|s| json!({"wall_s": s.wall_s, "cpu_s": s.cpu_s, "max_rss_mb": s.max_rss_mb}))
                .collect()
        };
        let plot = |f: fn(&(f64, f64, f64)) -> f64| plot_medians.as_ref().map(f);
        println!(
            "{}",
            json!({
                "log": log, "log_bytes": bytes, "frames": frames, "model": args.model,
                "repeats": each(&samples), "wall_s": wall_s, "cpu_s": cpu_s, "max_rss_mb": rss_mb,
                "goal_wall_s": GOAL_WALL_S, "goal_rss_mb": GOAL_RSS_MB, "met": met,
                "load_average_1min": load,
                "plot_repeats": each(&plots), "plot_wall_s": plot(|m| m.0),
                "plot_cpu_s": plot(|m| m.1), "plot_max_rss_mb": plot(|m| m.2),
            })
        );
    } else {
        println!(
            "bench replay: {} ({:.0} MB, {} frames){}",
            log.display(),
            bytes as f64 / 1e6,
            frames.map_or_else(|| "?".into(), |f| f.to_string()),
            if args.model.is_some() {
                ", with a re-simulation"
            } else {
                ""
            }
        );
        for (i, s) in samples.iter().enumerate() {
            println!(
                "  replay {}: {:.2} s wall, {:.2} s CPU, {:.1} MB max RSS",
                i + 1,
                s.wall_s,
                s.cpu_s,
                s.max_rss_mb
            );
        }
        println!(
            "  median: {wall_s:.2} s wall (goal {GOAL_WALL_S} s), {cpu_s:.2} s CPU, {rss_mb:.1} MB max RSS \
             (goal {GOAL_RSS_MB} MB): {}; load average {}",
            match met {
                Some(true) => "met",
                Some(false) => "not met",
                None => "the goals are for a log of 3.6 M frames",
            },
            load.map_or_else(|| "unknown".into(), |l| format!("{l:.2}"))
        );
        for (i, s) in plots.iter().enumerate() {
            println!(
                "  plot {}: {:.2} s wall, {:.2} s CPU, {:.1} MB max RSS",
                i + 1,
                s.wall_s,
                s.cpu_s,
                s.max_rss_mb
            );
        }
        if let Some((w, c, r)) = plot_medians {
            println!("  plot median: {w:.2} s wall, {c:.2} s CPU, {r:.1} MB max RSS");
        }
    }
    Ok(Exit::Success)
}

/// The medians of wall time, CPU time and max RSS; None without samples.
fn medians(samples: &[Sample]) -> Option<(f64, f64, f64)> {
    if samples.is_empty() {
        return None;
    }
    let med = |f: fn(&Sample) -> f64| median(&samples.iter().map(f).collect::<Vec<_>>());
    Some((med(|s| s.wall_s), med(|s| s.cpu_s), med(|s| s.max_rss_mb)))
}

/// The benchmark's own log of `duration_s`, flown unless it exists.
fn own_log(duration_s: f64, encoding: LogEncoding) -> Result<PathBuf, Failure> {
    let root = project_root();
    let mut loaded = load_scenarios(&[root.join(SCENARIO)])?;
    let (mut scenario, text) = loaded.remove(0);
    let frames = duration_s * scenario.rate_hz;
    if !(duration_s.is_finite() && (1.0..=MAX_PLAIN_FRAMES).contains(&frames)) {
        return Err(Failure::input(anyhow!(
            "--duration-s {duration_s}: at {} Hz it must give 1 to {MAX_PLAIN_FRAMES} frames",
            scenario.rate_hz
        )));
    }
    let dir = root.join("logs/bench");
    let name = match encoding {
        LogEncoding::Json => format!("replay-{duration_s}s"),
        LogEncoding::Cdr => format!("replay-{duration_s}s-cdr"),
    };
    let log = dir.join(format!("{name}.mcap"));
    if log.is_file() {
        return Ok(log);
    }
    std::fs::create_dir_all(&dir)
        .with_context(|| format!("creating {}", dir.display()))
        .map_err(Failure::Runtime)?;
    let partial = dir.join(format!("{name}-partial.mcap"));
    // A partial log of an earlier, interrupted flight is flown again.
    match std::fs::remove_file(&partial) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            return Err(Failure::Runtime(anyhow!(
                "removing {}: {e}",
                partial.display()
            )))
        }
        _ => {}
    }
    scenario.name = format!("{name}-partial");
    scenario.duration_s = duration_s;
    let text =
        format!("{text}\n# flown by `heli bench replay` with run.duration_s = {duration_s}\n");
    eprintln!(
        "heli bench replay: flying {SCENARIO} for {duration_s} s into {} (once; later runs reuse it)",
        log.display()
    );
    let options = FlightOptions {
        log_dir: Some(dir.clone()),
        log_format: LogFormat {
            compression: None,
            encoding,
        },
        ..FlightOptions::default()
    };
    let report = fly(&scenario, &text, &options)
        .context("flying the benchmark's log")
        .map_err(Failure::Runtime)?;
    let written = report
        .log
        .ok_or_else(|| Failure::Runtime(anyhow!("the benchmark's flight wrote no log")))?;
    std::fs::rename(&written, &log)
        .with_context(|| format!("renaming {} to {}", written.display(), log.display()))
        .map_err(Failure::Runtime)?;
    Ok(log)
}

/// Runs `heli replay LOG --json` once as a child and measures it.
fn replay_once(log: &Path, model: Option<&Path>) -> Result<(Sample, serde_json::Value), Failure> {
    let mut args: Vec<&OsStr> = vec!["replay".as_ref(), log.as_os_str(), "--json".as_ref()];
    if let Some(m) = model {
        args.extend(["--model".as_ref(), m.as_os_str()]);
    }
    let (sample, stdout) = time_child(&args, log)?;
    let report: serde_json::Value = serde_json::from_slice(&stdout)
        .context("heli replay --json printed no JSON object")
        .map_err(Failure::Runtime)?;
    Ok((sample, report))
}

/// Runs `heli plot LOG` once as a child, into a temporary PNG, and
/// measures it.
fn plot_once(log: &Path) -> Result<Sample, Failure> {
    let out = std::env::temp_dir().join(format!("heli-bench-plot-{}.png", std::process::id()));
    let args: [&OsStr; 4] = [
        "plot".as_ref(),
        log.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
    ];
    let timed = time_child(&args, log);
    // The picture is not the benchmark's result: removed either way.
    let _ = std::fs::remove_file(&out);
    Ok(timed?.0)
}

/// Runs `heli ARGS` once as a child on `log` and measures it: its stdout,
/// wall time and `wait4` resource usage.
fn time_child(args: &[&OsStr], log: &Path) -> Result<(Sample, Vec<u8>), Failure> {
    let what = args.first().map_or("heli".into(), |a| a.to_string_lossy());
    let exe = std::env::current_exe()
        .context("finding the heli executable")
        .map_err(Failure::Runtime)?;
    let started = Instant::now();
    let mut child = Command::new(exe)
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .with_context(|| format!("starting heli {what}"))
        .map_err(Failure::Runtime)?;
    let mut stdout = Vec::new();
    if let Some(mut out) = child.stdout.take() {
        out.read_to_end(&mut stdout)
            .with_context(|| format!("reading heli {what}'s output"))
            .map_err(Failure::Runtime)?;
    }
    let (status, usage) = wait_with_usage(child.id()).map_err(Failure::Runtime)?;
    let wall_s = started.elapsed().as_secs_f64();
    if status != 0 {
        return Err(Failure::Runtime(anyhow!(
            "heli {what} {} exited with status {status}",
            log.display()
        )));
    }
    let secs = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    Ok((
        Sample {
            wall_s,
            cpu_s: secs(usage.ru_utime) + secs(usage.ru_stime),
            // Linux reports ru_maxrss in KiB.
            max_rss_mb: usage.ru_maxrss as f64 * 1024.0 / 1e6,
        },
        stdout,
    ))
}

/// Waits for the child `pid` and returns its exit status (the raw wait
/// status, 0 for a clean exit 0) and its own resource usage.
fn wait_with_usage(pid: u32) -> anyhow::Result<(i32, libc::rusage)> {
    let pid = libc::pid_t::try_from(pid)?;
    let mut status = 0;
    // SAFETY: an all-zero rusage is a valid value for wait4 to fill.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    loop {
        // SAFETY: pid is our own child, not yet waited for; both pointers
        // point to live locals.
        let got = unsafe { libc::wait4(pid, &mut status, 0, &mut usage) };
        if got == pid {
            return Ok((status, usage));
        }
        let e = std::io::Error::last_os_error();
        if e.kind() != std::io::ErrorKind::Interrupted {
            return Err(anyhow!("waiting for heli: {e}"));
        }
    }
}
