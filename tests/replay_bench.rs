//! Replay cost, measured (not asserted): run with
//! `cargo test --release --test replay_bench -- --ignored --nocapture`.
//!
//! Writes two 60 s runs at 1 kHz (60,001 frames) with `RunLogWriter` and
//! times `heli replay LOG --model paper-10mph.json --json` on each, end to
//! end (process start, reading, comparing, re-simulating):
//! - the paper's linear model flown by DEFC (5 states, 2 commands);
//! - a JSBSim-sized run: the log tests' 13 plant states and 4 commands,
//!   smooth values (about 1.9 kB of JSON per frame, as a real run).
//!
//! Set `HELI_REPLAY_BENCH_DIR` to keep the logs for timing by hand.
//!
//! Measured on the 2-core build machine at load average 2.4–3.3 (median of
//! 5 wall times; `perf stat -r 10` task-clock in brackets): linear run
//! 11.0 MB, 0.30–0.37 s (0.31–0.37 s CPU); JSBSim-sized run 21.5 MB,
//! 0.42–0.47 s (0.36–0.38 s CPU).

mod log_support;
mod replay_support;

use heli::log::{LogFrame, RunLogWriter, StopKind};
use replay_support::{paper_model_path, write_linear_run};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

const FRAMES: u64 = 60_000;
const REPEATS: usize = 5;

/// A JSBSim-sized run: smooth, finite values in every field.
fn write_jsbsim_sized(path: &Path) {
    let h = log_support::header();
    let s = &h.setup;
    let (ns, ni) = (s.model_states.len(), s.model_inputs.len());
    let mut w = RunLogWriter::create(path, &h).unwrap();
    let wave = |k: u64, i: usize, n: usize| -> Vec<f64> {
        (0..n)
            .map(|j| (k as f64 * 1e-3 * (1.0 + (i + j) as f64)).sin() * 0.1)
            .collect()
    };
    let gains = vec![0.5; ns * ni];
    for k in 0..=FRAMES {
        let plant = wave(k, 0, s.state_fields.len());
        let commands = wave(k, 20, s.command_fields.len());
        let x_err = wave(k, 40, ns);
        let u_cmd = wave(k, 60, ni);
        let prediction = wave(k, 41, ns);
        w.frame(&LogFrame {
            k,
            t_s: k as f64 * s.dt_s,
            plant_state: &plant,
            commands: &commands,
            saturated: &[false; 4],
            airspeed_mps: 4.47,
            x_err: &x_err,
            u_cmd: &u_cmd,
            u_trim: &[0.05, 0.05],
            gains: &gains,
            prediction: &prediction,
            closed_loop: &prediction,
            measured: &plant,
            pose: None,
        })
        .unwrap();
    }
    w.finish(StopKind::Completed, "60 s written").unwrap();
}

fn time_replay(log: &Path) -> Vec<f64> {
    let model = paper_model_path();
    let mut secs: Vec<f64> = (0..REPEATS)
        .map(|_| {
            let start = Instant::now();
            let out = Command::new(env!("CARGO_BIN_EXE_heli"))
                .args(["replay", log.to_str().unwrap(), "--model"])
                .arg(&model)
                .arg("--json")
                .output()
                .unwrap();
            let s = start.elapsed().as_secs_f64();
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
            s
        })
        .collect();
    secs.sort_by(f64::total_cmp);
    secs
}

#[test]
#[ignore = "measurement, run by hand"]
fn replay_of_a_60_s_run() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = std::env::var_os("HELI_REPLAY_BENCH_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| tmp.path().to_path_buf());
    let linear = dir.join("linear-60s.mcap");
    let jsbsim = dir.join("jsbsim-sized-60s.mcap");
    write_linear_run(&linear, FRAMES);
    write_jsbsim_sized(&jsbsim);
    for log in [&linear, &jsbsim] {
        let secs = time_replay(log);
        let bytes = std::fs::metadata(log).unwrap().len();
        println!(
            "{}: {} bytes, heli replay --model --json wall s: min {:.3} median {:.3} max {:.3}",
            log.display(),
            bytes,
            secs[0],
            secs[REPEATS / 2],
            secs[REPEATS - 1]
        );
    }
}
