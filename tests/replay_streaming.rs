//! `heli replay` streams its log (`src/replay/stream.rs`): its report must
//! be the one the fully-loaded replay gave. The reference reports below were
//! recorded with the fully-loaded replay of commit 45f5cba (every channel
//! read into columns, then compared) on the same two logs, which are
//! deterministic: many chunks each, non-trivial errors, a
//! non-finite frame, and a re-simulation with the wrong delay. The same
//! logs written in the CDR encoding (log schema 2) must give the same
//! reports to the bit, but for the schema version they state.

mod replay_support;

use heli::log::{LogEncoding, LogOptions};
use replay_support::{
    heli, json_of, paper_model_path, small_header, write_frames_with, write_linear_run_with,
};
use std::path::{Path, PathBuf};

const STATES: [&str; 5] = ["u_mps", "w_mps", "q_radps", "theta_rad", "a1_rad"];
const WAVE_FRAMES: usize = 20_000;

/// x_err and a prediction off by a slow drift and a ripple, with one
/// non-finite prediction value in the middle.
fn wave_log(dir: &Path, encoding: LogEncoding) -> PathBuf {
    let path = dir.join("wave.mcap");
    let wave = |k: usize, i: usize, phase: f64| {
        (k as f64 * 1e-3 * (1.0 + i as f64) + phase).sin() * (0.1 + 0.05 * i as f64)
    };
    let x_err: Vec<Vec<f64>> = (0..WAVE_FRAMES)
        .map(|k| (0..STATES.len()).map(|i| wave(k, i, 0.0)).collect())
        .collect();
    let prediction: Vec<Vec<f64>> = (0..WAVE_FRAMES)
        .map(|k| {
            (0..STATES.len())
                .map(|i| {
                    if k == 7_777 && i == 2 {
                        f64::NAN
                    } else {
                        wave(k, i, 0.01 * i as f64) + 1e-6 * k as f64 * (i as f64 - 2.0)
                    }
                })
                .collect()
        })
        .collect();
    write_frames_with(
        &path,
        &small_header(&STATES, 0.001, 20.0),
        &x_err,
        &prediction,
        options(encoding),
    );
    path
}

fn options(encoding: LogEncoding) -> LogOptions {
    LogOptions {
        encoding,
        ..LogOptions::default()
    }
}

/// A reference report as a log in `encoding` states it: a CDR log is log
/// schema 2, the references were recorded from JSON logs (1).
fn reference_in(text: &str, encoding: LogEncoding) -> serde_json::Value {
    let mut v = reference(text);
    if encoding == LogEncoding::Cdr {
        v["versions"]["log_schema"] = 2.into();
    }
    v
}

const ENCODINGS: [LogEncoding; 2] = [LogEncoding::Json, LogEncoding::Cdr];

/// The `--json` report of a replay that exits 0, without its `log` path.
fn replay_json(args: &[&str]) -> serde_json::Value {
    let out = heli(args);
    assert!(
        matches!(out.status.code(), Some(0)),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut v = json_of(&out);
    v.as_object_mut().unwrap().remove("log");
    v
}

/// `heli replay wave.mcap --json` of the fully-loaded replay (commit
/// 45f5cba), without its `log` path.
const WAVE_REPORT: &str = r#"{"comparisons":[{"against":"prediction","delay_frames":null,"frames":20000,"model":null,"states":[{"frames":20000,"max_abs":0.039998,"name":"u_mps","nrmse":0.11546572537994809,"rms":0.023093144740376957,"skipped":0,"t_max_s":19.999,"unit":"m/s"},{"frames":20000,"max_abs":0.021002751412532536,"name":"w_mps","nrmse":0.038497217441407376,"rms":0.011549165222683065,"skipped":0,"t_max_s":19.999,"unit":"m/s"},{"frames":19999,"max_abs":0.003999933322384146,"name":"q_radps","nrmse":0.0070881004455804735,"rms":0.0028352401758412965,"skipped":1,"t_max_s":17.799,"unit":"rad/s"},{"frames":20000,"max_abs":0.026349690689551786,"name":"theta_rad","nrmse":0.025115127570222773,"rms":0.012557563357181304,"skipped":0,"t_max_s":18.854,"unit":"rad"},{"frames":20000,"max_abs":0.05043510891654018,"name":"a1_rad","nrmse":0.040832846696359705,"rms":0.024499707862321186,"skipped":0,"t_max_s":19.999,"unit":"rad"}]}],"dt_s":0.001,"duration_s":20.0,"frames":20000,"plant":"linear","scenario":"hand-made.toml","stop":{"message":"hand-made frames written","reason":"completed","t_s":19.999},"tol":null,"truncated":false,"truncation":null,"versions":{"jsbsim":null,"link_protocol":null,"log_schema":1,"software":"0.1.0"},"within_tol":null}"#;

/// `heli replay linear.mcap --model paper-10mph.json --delay-frames 5
/// --json` of the fully-loaded replay (commit 45f5cba), without `log`.
const LINEAR_REPORT: &str = r#"{"comparisons":[{"against":"prediction","delay_frames":null,"frames":3001,"model":null,"states":[{"frames":3001,"max_abs":0.0,"name":"u_mps","nrmse":0.0,"rms":0.0,"skipped":0,"t_max_s":0.0,"unit":"m/s"},{"frames":3001,"max_abs":0.0,"name":"w_mps","nrmse":0.0,"rms":0.0,"skipped":0,"t_max_s":0.0,"unit":"m/s"},{"frames":3001,"max_abs":0.0,"name":"q_radps","nrmse":0.0,"rms":0.0,"skipped":0,"t_max_s":0.0,"unit":"rad/s"},{"frames":3001,"max_abs":0.0,"name":"theta_rad","nrmse":0.0,"rms":0.0,"skipped":0,"t_max_s":0.0,"unit":"rad"},{"frames":3001,"max_abs":0.0,"name":"a1_rad","nrmse":0.0,"rms":0.0,"skipped":0,"t_max_s":0.0,"unit":"rad"}]},{"against":"model","delay_frames":5,"frames":3001,"model":"paper-10mph","states":[{"frames":3001,"max_abs":0.20732913365746652,"name":"u_mps","nrmse":0.011975781226724049,"rms":0.02676826619797359,"skipped":0,"t_max_s":0.005,"unit":"m/s"},{"frames":3001,"max_abs":0.4762406806405295,"name":"w_mps","nrmse":0.014530599738492675,"rms":0.04567743427622194,"skipped":0,"t_max_s":0.006,"unit":"m/s"},{"frames":3001,"max_abs":2.877722518322804,"name":"q_radps","nrmse":0.03891286557763164,"rms":0.1126496392496193,"skipped":0,"t_max_s":0.004,"unit":"rad/s"},{"frames":3001,"max_abs":0.00829346862014347,"name":"theta_rad","nrmse":0.026310042471590404,"rms":0.0014198226415393202,"skipped":0,"t_max_s":0.05,"unit":"rad"},{"frames":3001,"max_abs":0.41962159211540695,"name":"a1_rad","nrmse":0.03166864856760112,"rms":0.020806544944614536,"skipped":0,"t_max_s":0.002,"unit":"rad"}]}],"dt_s":0.001,"duration_s":3.0,"frames":3001,"plant":"linear","scenario":"replay-linear.toml","stop":{"message":"completed","reason":"completed","t_s":3.0},"tol":null,"truncated":false,"truncation":null,"versions":{"jsbsim":null,"link_protocol":null,"log_schema":1,"software":"0.1.0"},"within_tol":null}"#;

fn reference(text: &str) -> serde_json::Value {
    serde_json::from_str(text).expect("a recorded report")
}

/// `report` without its closed-loop comparison, which replay gained after
/// the references were recorded, and that comparison.
fn split_closed_loop(mut report: serde_json::Value) -> (serde_json::Value, serde_json::Value) {
    let comparisons = report["comparisons"].as_array_mut().expect("comparisons");
    let at = comparisons
        .iter()
        .position(|c| c["against"] == "closed_loop")
        .expect("a closed-loop comparison: the log has /linear/closed_loop");
    let closed_loop = comparisons.remove(at);
    (report, closed_loop)
}

#[test]
fn a_streamed_replay_reports_what_the_fully_loaded_one_did() {
    for encoding in ENCODINGS {
        let dir = tempfile::tempdir().unwrap();
        let wave = wave_log(dir.path(), encoding);
        let (report, closed_loop) =
            split_closed_loop(replay_json(&["replay", wave.to_str().unwrap(), "--json"]));
        // Exact: the same sums in the same order, so the same bits.
        assert_eq!(report, reference_in(WAVE_REPORT, encoding), "{encoding:?}");
        // The hand-made log writes one series as both predictions.
        assert_eq!(closed_loop["states"], report["comparisons"][0]["states"]);
    }
}

#[test]
fn a_streamed_re_simulation_reports_what_the_fully_loaded_one_did() {
    for encoding in ENCODINGS {
        let dir = tempfile::tempdir().unwrap();
        let log = dir.path().join("linear.mcap");
        write_linear_run_with(&log, 3000, options(encoding));
        let model = paper_model_path();
        let report = replay_json(&[
            "replay",
            log.to_str().unwrap(),
            "--model",
            model.to_str().unwrap(),
            "--delay-frames",
            "5",
            "--json",
        ]);
        let (report, closed_loop) = split_closed_loop(report);
        assert_eq!(
            report,
            reference_in(LINEAR_REPORT, encoding),
            "{encoding:?}"
        );
        assert_eq!(closed_loop["frames"], 3001);
    }
}
