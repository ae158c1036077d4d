//! Logging cost, measured (not asserted): run with
//! `cargo test --test log_bench -- --ignored --nocapture`.
//!
//! - paced: a run stepping at 25,000 frames/s (40 µs of busy work per
//!   frame), with the time spent inside `RunLogWriter::frame` summed: the
//!   cost on the calling thread, and the run's slowdown against the same
//!   run without logging.
//! - flat out: frames pushed as fast as the writer takes them, per
//!   compression, chunk size, pacing and encoding: CPU time per frame
//!   (robust on a busy machine), throughput and bytes per frame.

mod log_support;

use heli::log::{LogCompression, LogEncoding, LogOptions, RunLogWriter, StopKind};
use log_support::{header, Frame};
use std::hint::black_box;
use std::time::{Duration, Instant};

/// Distinct frames cycled through, so the data is not one repeated frame.
const RING: u64 = 1024;
const FRAME_PERIOD: Duration = Duration::from_micros(40);

fn ring() -> Vec<Frame> {
    (0..RING).map(Frame::new).collect()
}

/// Busy work standing in for one 25 kHz simulation step.
fn step(until: Instant) {
    while Instant::now() < until {
        black_box(());
    }
}

/// CPU time (user + system) of this process so far, from /proc (Linux);
/// unlike wall time it does not depend on what else the machine runs.
fn process_cpu() -> Duration {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap();
    // Fields after the parenthesised command name; utime and stime are the
    // 12th and 13th, in clock ticks of 1/100 s on Linux.
    let rest = &stat[stat.rfind(')').unwrap() + 2..];
    let f: Vec<u64> = rest
        .split(' ')
        .skip(11)
        .take(2)
        .map(|x| x.parse().unwrap())
        .collect();
    Duration::from_millis(10 * (f[0] + f[1]))
}

/// Runs `n` paced frames; returns (wall time, time of each `frame` call).
fn paced(
    n: u64,
    frames: &[Frame],
    mut log: Option<&mut RunLogWriter>,
) -> (Duration, Vec<Duration>) {
    let start = Instant::now();
    let mut inside = Vec::with_capacity(n as usize);
    for k in 0..n {
        step(start + FRAME_PERIOD * (k as u32 + 1));
        if let Some(w) = log.as_deref_mut() {
            let mut r = frames[(k % RING) as usize].record();
            r.k = k;
            r.t_s = k as f64 * 4e-5;
            let t0 = Instant::now();
            w.frame(&r).unwrap();
            inside.push(t0.elapsed());
        }
    }
    (start.elapsed(), inside)
}

#[test]
#[ignore = "benchmark: run explicitly with --ignored --nocapture"]
fn log_cost_per_frame() {
    let dir = tempfile::tempdir().unwrap();
    let frames = ring();

    const PACED: u64 = 50_000; // 2 s of a 25 kHz run
    let mut w = RunLogWriter::create(dir.path().join("paced.mcap"), &header()).unwrap();
    let (wall_log, mut inside) = paced(PACED, &frames, Some(&mut w));
    let t_finish = Instant::now();
    let s = w.finish(StopKind::Completed, "bench").unwrap();
    let finish = t_finish.elapsed();
    let (wall_bare, _) = paced(PACED, &frames, None);
    let mean = inside.iter().sum::<Duration>() / PACED as u32;
    inside.sort();
    let pct = |p: f64| inside[((inside.len() - 1) as f64 * p) as usize].as_secs_f64() * 1e6;
    println!(
        "paced 25 kHz, {PACED} frames: frame() on the calling thread: mean {:.3} µs, median {:.3} µs, \
         p99 {:.3} µs, max {:.0} µs; run {:.3} s with logging vs {:.3} s without ({:+.2} %); \
         finish {:.1} ms; {} bytes ({:.0} B/frame)",
        mean.as_secs_f64() * 1e6,
        pct(0.5),
        pct(0.99),
        pct(1.0),
        wall_log.as_secs_f64(),
        wall_bare.as_secs_f64(),
        100.0 * (wall_log.as_secs_f64() / wall_bare.as_secs_f64() - 1.0),
        finish.as_secs_f64() * 1e3,
        s.bytes,
        s.bytes as f64 / PACED as f64,
    );

    const FLAT: u64 = 100_000;
    let json = LogEncoding::Json;
    let variants = [
        (LogCompression::Zstd, 256 * 1024, false, json),
        (LogCompression::Zstd, 1024 * 1024, false, json),
        (LogCompression::Lz4, 256 * 1024, false, json),
        (LogCompression::None, 256 * 1024, false, json),
        (LogCompression::Zstd, 16 * 1024, false, json),
        (LogCompression::None, 16 * 1024, false, json),
        (LogCompression::None, 64 * 1024, true, json),
        (LogCompression::Zstd, 256 * 1024, false, LogEncoding::Cdr),
        (LogCompression::None, 64 * 1024, true, LogEncoding::Cdr),
    ];
    for (compression, chunk_size_bytes, paced, encoding) in variants {
        let options = LogOptions {
            compression,
            chunk_size_bytes,
            paced,
            encoding,
        };
        let path = dir.path().join("flat.mcap");
        let start = Instant::now();
        let cpu0 = process_cpu();
        let mut w = RunLogWriter::create_with(&path, &header(), options).unwrap();
        for k in 0..FLAT {
            let mut r = frames[(k % RING) as usize].record();
            r.k = k;
            r.t_s = k as f64 * 4e-5;
            w.frame(&r).unwrap();
        }
        let s = w.finish(StopKind::Completed, "bench").unwrap();
        let wall = start.elapsed();
        let cpu = process_cpu() - cpu0;
        println!(
            "flat out {encoding:?} {compression:?} {} KiB chunks{}: {:.2} µs CPU/frame, {:.2} µs/frame wall \
             ({:.0} frames/s), {} chunks, {:.0} B/frame",
            chunk_size_bytes / 1024,
            if paced { ", paced" } else { "" },
            cpu.as_secs_f64() * 1e6 / FLAT as f64,
            wall.as_secs_f64() * 1e6 / FLAT as f64,
            FLAT as f64 / wall.as_secs_f64(),
            s.chunks,
            s.bytes as f64 / FLAT as f64,
        );
    }
}
