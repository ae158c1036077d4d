//! `heli replay --model` on a log written by `heli run` itself (model
//! states logged by their plain names, units from the logged design model):
//! re-simulating the very model the linear plant is must reproduce the run,
//! and so must the logged closed-loop prediction.

use std::process::Command;

fn heli(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_heli"))
        .args(args)
        .output()
        .expect("heli runs")
}

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// The re-simulation and the run step the same discrete model with the same
/// inputs; what is left is rounding in the log's JSON (shortest round-trip
/// floats, so none) and in the two summation orders.
const SAME_MODEL_NRMSE_TOL: f64 = 1e-9;

#[test]
fn replay_of_a_linear_run_against_its_own_model_is_exact() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = format!("{ROOT}/scripts/scenarios/paper-defc-linear.toml");
    let out = heli(&["run", &scenario, "--log-dir", dir.path().to_str().unwrap()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // The invocation's own run directory, which `latest` points at.
    let log = std::fs::read_dir(dir.path().join("latest"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.extension().is_some_and(|x| x == "mcap"))
        .expect("a log");
    let model = format!("{ROOT}/aircraft/xcell60/linear/paper-10mph.json");
    let tol = SAME_MODEL_NRMSE_TOL.to_string();
    let out = heli(&[
        "replay",
        log.to_str().unwrap(),
        "--model",
        &model,
        "--tol",
        &tol,
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["within_tol"], true);
    let resim = v["comparisons"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["against"] == "model")
        .expect("a model comparison");
    let states: Vec<&str> = resim["states"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["name"].as_str().unwrap())
        .collect();
    assert_eq!(states, ["u", "w", "q", "theta", "a1"]);
    // The logged closed-loop prediction flies the same law on the model the
    // plant is: compared too, and within the same tolerance (`within_tol`).
    let closed_loop = v["comparisons"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["against"] == "closed_loop")
        .expect("a closed-loop comparison");
    assert_eq!(closed_loop["frames"], resim["frames"]);
    // A model with inputs the log lacks (the full model's lateral ones, on
    // a longitudinal linear plant) is refused as bad input.
    let full = format!("{ROOT}/aircraft/xcell60/linear/jsbsim-10mph-full.json");
    let out = heli(&["replay", log.to_str().unwrap(), "--model", &full]);
    assert_eq!(
        out.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
