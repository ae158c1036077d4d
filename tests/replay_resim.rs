//! `heli replay --model`: re-simulating the linear model a run was flown on
//! reproduces the run; the wrong delay or a model that does not match the
//! log is caught.

mod replay_support;

use replay_support::{heli, json_of, paper_model_path, write_linear_run};

/// The plant and the re-simulation are the same ZOH system stepped with
/// the same commands from the same offset; the log stores numbers exactly,
/// so they differ by rounding only (states of order 1).
const SAME_SYSTEM: f64 = 1e-9;

/// `heli replay --model <paper model> --json` on a fresh 2 s linear run.
fn replay_paper_run(extra: &[&str]) -> std::process::Output {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("run.mcap");
    write_linear_run(&log, 2000);
    let model = paper_model_path();
    let mut args = vec![
        "replay",
        log.to_str().unwrap(),
        "--model",
        model.to_str().unwrap(),
        "--json",
    ];
    args.extend_from_slice(extra);
    heli(&args)
}

#[test]
fn resimulating_the_plants_own_model_gives_zero_error() {
    let out = replay_paper_run(&["--tol", "1e-9"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v = json_of(&out);
    assert_eq!(v["within_tol"], true);
    let c = &v["comparisons"][1];
    assert_eq!(c["against"], "model");
    assert_eq!(c["model"], "paper-10mph");
    // The scenario gives no delay: a linear plant's default, 0.
    assert_eq!(c["delay_frames"], 0);
    assert_eq!(c["frames"], 2001);
    let states: Vec<&str> = c["states"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["name"].as_str().unwrap())
        .collect();
    assert_eq!(states, ["u_mps", "w_mps", "q_radps", "theta_rad", "a1_rad"]);
    for s in c["states"].as_array().unwrap() {
        assert!(s["max_abs"].as_f64().unwrap() < SAME_SYSTEM, "{s}");
        assert_eq!(s["skipped"], 0, "{s}");
    }
}

#[test]
fn a_wrong_delay_shows_up_as_error() {
    let out = replay_paper_run(&["--delay-frames", "5", "--tol", "1e-6"]);
    assert_eq!(out.status.code(), Some(1));
    let c = &json_of(&out)["comparisons"][1];
    assert_eq!(c["delay_frames"], 5);
    // DEFC's fast pole (−627 1/s) reacts within a few frames: 5 frames of
    // lag move q by far more than rounding.
    let q = &c["states"][2];
    assert!(q["max_abs"].as_f64().unwrap() > 1e-3, "{q}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("model `paper-10mph`"), "{err}");
}

#[test]
fn a_model_whose_names_do_not_match_is_an_input_error() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("run.mcap");
    write_linear_run(&log, 10);
    let full = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("aircraft/xcell60/linear/jsbsim-10mph-full.json");
    let out = heli(&[
        "replay",
        log.to_str().unwrap(),
        "--model",
        full.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("does not match the run log"), "{err}");
    let out = heli(&[
        "replay",
        log.to_str().unwrap(),
        "--model",
        "/nonexistent.json",
    ]);
    assert_eq!(out.status.code(), Some(2));
}
