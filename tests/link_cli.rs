//! `heli trim` and `heli bench link` as a user runs them, against the real
//! JSBSim host: the JSON shapes, the model files, and the exit codes.

use heli::model::LinearModel;
use std::process::{Command, Output};

/// The trim residual the task asks for (max abs body acceleration).
const TRIM_RESIDUAL_TOL: f64 = 1e-6;

fn heli(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_heli"))
        .args(args)
        .output()
        .expect("the heli binary runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn trim_json_lists_each_speed_and_writes_loadable_models() {
    let dir = tempfile::tempdir().unwrap();
    let out = heli(&[
        "trim",
        "--speeds",
        "4,10",
        "--unit",
        "mph",
        "--json",
        "--out-dir",
        dir.path().to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value =
        serde_json::from_slice(&out.stdout).expect("stdout is exactly one JSON document");
    let trims = v["trims"].as_array().unwrap();
    assert_eq!(trims.len(), 2);
    for (t, speed) in trims.iter().zip([4.0, 10.0]) {
        assert_eq!(t["speed"], speed);
        assert_eq!(t["unit"], "mph");
        assert!((t["speed_mps"].as_f64().unwrap() - speed * 0.44704).abs() < 1e-12);
        assert!(t["residual"].as_f64().unwrap() <= TRIM_RESIDUAL_TOL, "{t}");
        for key in [
            "delta_coll_rad",
            "delta_lon_rad",
            "delta_lat_rad",
            "delta_ped_rad",
        ] {
            assert!(t["controls"][key].is_f64(), "{key} in {t}");
        }
        assert!(t["theta_rad"].is_f64() && t["phi_rad"].is_f64());
        assert_eq!(t["eigenvalues"].as_array().unwrap().len(), 5);
        let model = LinearModel::load(t["model_file"].as_str().unwrap()).unwrap();
        let names: Vec<&str> = model.states.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(names, ["u", "w", "q", "theta", "a1"]);
        assert_eq!(model.m(), 2);
        assert_eq!(model.operating_point.speed, speed);
        assert!(
            model.source.contains("JSBSim") && model.source.contains("xcell60"),
            "{}",
            model.source
        );
        let full = LinearModel::load(t["full_model_file"].as_str().unwrap()).unwrap();
        assert!(full.n() > 5 && full.m() == 4);
        // The longitudinal model is the full one's sub-matrix, by name.
        let (i, j) = (
            full.state_index("theta").unwrap(),
            full.state_index("q").unwrap(),
        );
        assert_eq!(model.a[(3, 2)], full.a[(i, j)]);
    }
    assert!(dir.path().join("jsbsim-10mph.json").is_file());
    assert!(dir.path().join("jsbsim-10mph-full.json").is_file());
}

#[test]
fn trim_rejects_bad_input_with_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path().to_str().unwrap();
    for args in [
        vec!["trim", "--speeds", "4,,16", "--out-dir", d],
        vec!["trim", "--speeds", "10", "--unit", "mps", "--out-dir", d],
        vec!["trim", "--speeds", "-3", "--out-dir", d],
        vec!["trim", "--speeds", "10", "--dt", "0", "--out-dir", d],
        // Beyond the host's trim range: the host's out_of_range is an input error.
        vec!["trim", "--speeds", "500", "--unit", "mph", "--out-dir", d],
        vec![
            "trim",
            "--speeds",
            "10",
            "--profile",
            "realist",
            "--out-dir",
            d,
        ],
        vec![
            "bench",
            "link",
            "--profile",
            "realistic",
            "--rate-hz",
            "300",
        ],
        vec!["bench", "link", "--profile", "bogus"],
    ] {
        let out = heli(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", stderr(&out));
        let msg = stderr(&out);
        // One message: ours, or clap's for a flag value it parses itself.
        let errors = msg
            .lines()
            .filter(|l| l.starts_with("heli: error") || l.starts_with("error:"));
        assert_eq!(errors.count(), 1, "{msg}");
    }
}

#[test]
fn realistic_trim_reports_the_rotor_and_writes_the_servo_model() {
    let dir = tempfile::tempdir().unwrap();
    let out = heli(&[
        "trim",
        "--speeds",
        "10",
        "--profile",
        "realistic",
        "--json",
        "--out-dir",
        dir.path().to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let t = &v["trims"][0];
    assert!(t["residual"].as_f64().unwrap() <= TRIM_RESIDUAL_TOL, "{t}");
    // 167 rad/s, the governor's set point (Gavrilets' nominal rotor speed).
    assert!(
        (t["rotor_rpm"].as_f64().unwrap() - 1594.7325).abs() < 1e-3,
        "{t}"
    );
    let power = t["power_w"].as_f64().unwrap();
    assert!(power > 0.0 && power < 2000.0, "{t}");
    let ct = t["ct"].as_f64().unwrap();
    assert!(ct > 0.0 && ct <= 0.0055, "{t}");
    let servo = LinearModel::load(t["servo_model_file"].as_str().unwrap()).unwrap();
    let names: Vec<&str> = servo.states.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(
        names,
        ["u", "w", "q", "theta", "a1", "servo_coll", "servo_lon"]
    );
    let full = LinearModel::load(t["full_model_file"].as_str().unwrap()).unwrap();
    for name in ["servo_coll", "servo_ped", "omega", "gov_int"] {
        assert!(full.state_index(name).is_some(), "{name}");
    }
    // The design model's inputs are the servo positions: its B is the full
    // model's A in the servo columns.
    let lon = LinearModel::load(t["model_file"].as_str().unwrap()).unwrap();
    let (w, coll) = (
        full.state_index("w").unwrap(),
        full.state_index("servo_coll").unwrap(),
    );
    assert_eq!(lon.b[(1, 0)], full.a[(w, coll)]);
    assert!(dir
        .path()
        .join("jsbsim-realistic-10mph-servo.json")
        .is_file());
}

#[test]
fn bench_link_reports_positive_rates_and_the_median_of_paired_trials() {
    let out = heli(&[
        "bench", "link", "--frames", "301", "--trials", "7", "--json",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        (v["frames"].as_u64(), v["trials"].as_u64()),
        (Some(301), Some(7))
    );
    for key in [
        "lockstep_frames_per_s",
        "bare_steps_per_s",
        "ratio",
        "ratio_pooled",
        "codec_us_per_frame",
    ] {
        let x = v[key].as_f64().unwrap_or_else(|| panic!("{key} in {v}"));
        assert!(x.is_finite() && x > 0.0, "{key} = {x}");
    }
    let mut pairs: Vec<f64> = v["ratio_pairs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(pairs.len(), 7);
    pairs.sort_by(f64::total_cmp);
    // Seven trials: the median is the fourth, and the 95 % interval of the
    // median is the whole range (the sign test's rank 1 for n = 7).
    assert_eq!(v["ratio"].as_f64(), Some(pairs[3]), "{v}");
    assert_eq!(
        (v["ratio_min"].as_f64(), v["ratio_max"].as_f64()),
        (Some(pairs[0]), Some(pairs[6]))
    );
    let ci = &v["ratio_median_ci95"];
    assert_eq!(
        (ci[0].as_f64(), ci[1].as_f64()),
        (Some(pairs[0]), Some(pairs[6]))
    );
}

#[test]
fn bench_link_refuses_trials_without_frames() {
    for args in [
        ["bench", "link", "--trials", "0"],
        ["bench", "link", "--frames", "3"],
    ] {
        let out = heli(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", stderr(&out));
        assert!(stderr(&out).contains("--trials"), "{}", stderr(&out));
    }
}

#[test]
fn bench_run_reports_pairs_on_one_host_and_the_median_interval() {
    let out = heli(&["bench", "run", "--frames", "200", "--pairs", "6", "--json"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        (v["frames"].as_u64(), v["pairs"].as_u64()),
        (Some(200), Some(6))
    );
    assert_eq!(v["host_starts"], 1);
    let pairs: Vec<f64> = v["overhead_percent_pairs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(pairs.len(), 6);
    // With 6 pairs the 95 % interval of the median is the whole range.
    let lo = pairs.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = pairs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let ci = &v["overhead_percent_median_pair_ci95"];
    assert_eq!(
        (ci[0].as_f64(), ci[1].as_f64()),
        (Some(lo), Some(hi)),
        "{v}"
    );
    let median = v["overhead_percent_median_pair"].as_f64().unwrap();
    assert!(lo <= median && median <= hi, "{v}");
    for key in ["/on/frames_per_s", "/off/frames_per_s", "/on/log_bytes"] {
        let x = v.pointer(key).and_then(|x| x.as_f64());
        assert!(x.is_some_and(|x| x > 0.0), "{key} in {v}");
    }
}
