//! `heli replay` metrics against hand-computed values on a 5-frame log, and
//! the `--tol` exit codes on it.

mod replay_support;

use heli::replay::{exceeding, replay_log};
use replay_support::{heli, json_of, small_header, write_frames};
use std::path::PathBuf;

/// Values pass through the log exactly (shortest round-trip JSON), so the
/// metrics differ from the hand computation by the rounding of a few
/// operations only.
const ROUNDING: f64 = 1e-15;

/// u: plant 0 1 2 3 4, prediction off by 0, 0.5, −0.5, 0, 2 →
/// RMS = √((0.25 + 0.25 + 4) / 5) = √0.9, max 2 at t = 0.4 s, range 4,
/// NRMSE = √0.9 / 4 = 0.2372.
/// θ: plant 0 −0.2 −0.1 0 0.1, prediction 0.1 −0.2 NaN 0 0.1 → frame 2
/// skipped; errors 0.1, 0, 0, 0 → RMS = √(0.01 / 4) = 0.05, max 0.1 at
/// t = 0, range over the compared frames 0.3, NRMSE = 1/6.
fn five_frame_log(dir: &std::path::Path) -> PathBuf {
    let path = dir.join("five.mcap");
    let x_err = vec![
        vec![0.0, 0.0],
        vec![1.0, -0.2],
        vec![2.0, -0.1],
        vec![3.0, 0.0],
        vec![4.0, 0.1],
    ];
    let prediction = vec![
        vec![0.0, 0.1],
        vec![1.5, -0.2],
        vec![1.5, f64::NAN],
        vec![3.0, 0.0],
        vec![6.0, 0.1],
    ];
    write_frames(
        &path,
        &small_header(&["u_mps", "theta_rad"], 0.1, 0.4),
        &x_err,
        &prediction,
    );
    path
}

fn close(found: f64, want: f64) {
    assert!(
        (found - want).abs() <= ROUNDING * want.abs().max(1.0),
        "{found} vs {want}"
    );
}

#[test]
fn metrics_match_the_hand_computation() {
    let dir = tempfile::tempdir().unwrap();
    let path = five_frame_log(dir.path());
    let c = replay_log(&path, None, None).unwrap().comparisons.remove(0);
    assert_eq!(c.frames, 5);
    let [u, theta] = &c.states[..] else {
        panic!("{:?}", c.states)
    };
    close(u.rms.unwrap(), 0.9f64.sqrt());
    close(u.max_abs.unwrap(), 2.0);
    close(u.t_max_s.unwrap(), 0.4);
    close(u.nrmse.unwrap(), 0.9f64.sqrt() / 4.0);
    assert_eq!((u.frames, u.skipped), (5, 0));
    close(theta.rms.unwrap(), 0.05);
    close(theta.max_abs.unwrap(), 0.1);
    close(theta.t_max_s.unwrap(), 0.0);
    close(theta.nrmse.unwrap(), 0.05 / 0.3);
    assert_eq!((theta.frames, theta.skipped), (4, 1));
    let over = exceeding(std::slice::from_ref(&c), 0.2);
    assert_eq!(over.len(), 1);
    assert_eq!(over[0].state, "u_mps");
}

#[test]
fn json_has_the_documented_keys_and_values() {
    let dir = tempfile::tempdir().unwrap();
    let path = five_frame_log(dir.path());
    let out = heli(&["replay", path.to_str().unwrap(), "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v = json_of(&out);
    for key in [
        "log",
        "truncated",
        "truncation",
        "scenario",
        "versions",
        "plant",
        "dt_s",
        "duration_s",
        "frames",
        "stop",
        "comparisons",
        "tol",
        "within_tol",
    ] {
        assert!(v.get(key).is_some(), "missing {key} in {v}");
    }
    assert_eq!(v["truncated"], false);
    assert_eq!(v["truncation"], serde_json::Value::Null);
    assert_eq!(v["scenario"], "hand-made.toml");
    assert_eq!(v["versions"]["log_schema"], 1);
    assert_eq!(v["versions"]["software"], env!("CARGO_PKG_VERSION"));
    assert_eq!(v["plant"], "linear");
    assert_eq!(v["dt_s"], 0.1);
    assert_eq!(v["frames"], 5);
    assert_eq!(v["stop"]["reason"], "completed");
    assert_eq!(v["within_tol"], serde_json::Value::Null);
    let c = &v["comparisons"][0];
    assert_eq!(c["against"], "prediction");
    assert_eq!(c["model"], serde_json::Value::Null);
    let u = &c["states"][0];
    assert_eq!(u["name"], "u_mps");
    assert_eq!(u["unit"], "m/s");
    close(u["rms"].as_f64().unwrap(), 0.9f64.sqrt());
    close(u["max_abs"].as_f64().unwrap(), 2.0);
    close(u["t_max_s"].as_f64().unwrap(), 0.4);
    close(u["nrmse"].as_f64().unwrap(), 0.9f64.sqrt() / 4.0);
    assert_eq!(c["states"][1]["unit"], "rad");
    assert_eq!(c["states"][1]["skipped"], 1);
}

#[test]
fn tol_exit_codes() {
    let dir = tempfile::tempdir().unwrap();
    let path = five_frame_log(dir.path());
    let p = path.to_str().unwrap();
    // Worst NRMSE is u's 0.237.
    let ok = heli(&["replay", p, "--tol", "0.3", "--json"]);
    assert_eq!(
        ok.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    assert_eq!(json_of(&ok)["within_tol"], true);
    let bad = heli(&["replay", p, "--tol", "0.2"]);
    assert_eq!(bad.status.code(), Some(1));
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(err.contains("`u_mps`") && err.contains("0.2372"), "{err}");
    assert!(!err.contains("theta_rad"), "{err}");
    let bad = heli(&["replay", p, "--tol", "0.2", "--json"]);
    assert_eq!(bad.status.code(), Some(1));
    assert_eq!(json_of(&bad)["within_tol"], false);
    for tol in ["-1", "nan", "x"] {
        let out = heli(&["replay", p, "--tol", tol]);
        assert_eq!(out.status.code(), Some(2), "--tol {tol}");
    }
}

#[test]
fn text_output_names_the_run_and_its_versions() {
    let dir = tempfile::tempdir().unwrap();
    let path = five_frame_log(dir.path());
    let out = heli(&["replay", path.to_str().unwrap()]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for want in [
        "hand-made.toml",
        "log schema 1",
        "linear, dt 0.1 s",
        "5 frames read",
        "stop      completed",
        "u_mps",
        "0.2372", // the u nrmse, 0.23717 (see metrics_match_the_hand_computation), to 4 digits
    ] {
        assert!(text.contains(want), "missing {want:?} in\n{text}");
    }
}
