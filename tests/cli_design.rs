//! The `heli design` / `heli analyze` command-line contract: JSON keys,
//! exit codes, error messages.

use std::process::Command;

fn heli(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_heli"))
        .args(args)
        .output()
        .expect("heli runs")
}

/// `heli args` run to success, its stdout the one JSON object it prints.
fn heli_json(args: &[&str]) -> serde_json::Value {
    let out = heli(args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("exactly one JSON object")
}

const PAPER: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/aircraft/xcell60/linear/paper-10mph.json"
);

#[test]
fn design_json_has_the_documented_shape() {
    let dir = tempfile::tempdir().unwrap();
    let out_path = dir.path().join("de.json");
    let v = heli_json(&[
        "design",
        "--json",
        "--gens",
        "30",
        "--seed",
        "2",
        "--out",
        out_path.to_str().unwrap(),
    ]);
    let names: Vec<&str> = v["controllers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["LQR1", "LQR2", "DEFC-paper", "DE"]);
    for c in v["controllers"].as_array().unwrap() {
        for key in [
            "name",
            "k",
            "rc",
            "poles",
            "in_region",
            "min_damping",
            "max_real",
        ] {
            assert!(c.get(key).is_some(), "missing {key} in {c}");
        }
        assert_eq!(c["k"].as_array().unwrap().len(), 2);
        assert_eq!(c["poles"].as_array().unwrap().len(), 5);
    }
    let de = &v["controllers"][3];
    assert_eq!(de["evaluations"], 100 + 100 * 30);
    assert_eq!(de["seed"], 2);
    assert!(de["seconds"].as_f64().unwrap() > 0.0);
    let gains: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out_path).unwrap()).unwrap();
    assert_eq!(gains["k"], de["k"]);
    assert_eq!(gains["rc"], de["rc"]);
    // The file written by design is read back by analyze with the same result.
    let a = heli_json(&[
        "analyze",
        "--model",
        PAPER,
        "--gains",
        out_path.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(a["controllers"][0]["rc"], de["rc"]);
}

#[test]
fn analyze_reports_the_printed_defc_gain() {
    let v = heli_json(&[
        "analyze",
        "--model",
        PAPER,
        "--k",
        "-7.25 -0.04 5.24 -6.22 -0.40; -5.45 0.59 3.76 8.16 5.45",
        "--json",
    ]);
    let rc = v["controllers"][0]["rc"].as_f64().unwrap();
    // The printed DEFC gain (Table III) gives r_c = 1.0005 with E = H = I
    // (see tests/design_paper.rs).
    assert!((rc - 1.0005).abs() < 0.5e-4, "{rc}");
    assert_eq!(v["controllers"][0]["in_region"], true);
}

/// The shipped robust gain, bound by name to a `-servo` model (a zero
/// column for each servo state), is assessed in discrete time as it was
/// designed: on the states before the servos, with the servos in the loop.
#[test]
fn analyze_assesses_a_named_gain_on_a_servo_model_in_discrete_time() {
    let root = env!("CARGO_MANIFEST_DIR");
    let model = format!("{root}/aircraft/xcell60/linear/jsbsim-realistic-10mph-servo.json");
    let gains = format!("{root}/aircraft/xcell60/gains/de-robust-int-u.json");
    let v = heli_json(&[
        "analyze",
        "--model",
        &model,
        "--gains",
        &gains,
        "--rate-hz",
        "100",
        "--json",
    ]);
    let c = &v["controllers"][0];
    assert!(c["rc"].as_f64().is_some_and(|rc| rc > 0.0), "{c}");
}

#[test]
fn bad_input_exits_2_with_one_clear_message() {
    let dir = tempfile::tempdir().unwrap();
    let bad_model = dir.path().join("bad.json");
    std::fs::write(&bad_model, r#"{"name":"x","source":"s","operating_point":{"speed":1,"unit":"mph"},
        "states":[{"name":"a","unit":"m/s"}],"inputs":[{"name":"b","unit":"rad"}],"a":[[1,2]],"b":[[1]]}"#).unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["design", "--np", "x"], "invalid value"),
        (
            vec!["design", "--model", "/nonexistent/model.json"],
            "/nonexistent/model.json",
        ),
        (
            vec!["design", "--model", bad_model.to_str().unwrap()],
            "`a`",
        ),
        (vec!["design", "--np", "2"], "population size 2"),
        (vec!["design", "--zeta", "1.5"], "--zeta"),
        (
            vec!["analyze", "--model", PAPER, "--k", "1 2 3; 4 5 6"],
            "2×5",
        ),
        (
            vec!["analyze", "--model", PAPER, "--k", "1 2; x"],
            "not a number",
        ),
        (vec!["analyze", "--model", PAPER], "--gains"),
    ];
    for (args, needle) in cases {
        let out = heli(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(
            stderr.contains(needle),
            "{args:?}: {stderr:?} lacks {needle:?}"
        );
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    }
}
