//! `heli run` on the linear plant (no Python): the summary, the log's
//! controller view and prediction against identities, and batches.

use heli::log::{read_run, FrameChannel};
use serde_json::Value;
use std::process::Command;

mod run_support;

use run_support::{linear_plant, lqr1_10mph, ROOT, TABLE_IV_OFFSETS};

fn heli_run(scenarios: &[&str], logs: &std::path::Path, extra: &[&str]) -> (i32, Value) {
    let out = Command::new(env!("CARGO_BIN_EXE_heli"))
        .arg("run")
        .args(
            scenarios
                .iter()
                .map(|s| format!("{ROOT}/scripts/scenarios/{s}.toml")),
        )
        .arg("--log-dir")
        .arg(logs)
        .arg("--json")
        .args(extra)
        .output()
        .unwrap();
    let json = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&out.stderr)));
    (out.status.code().unwrap_or(-1), json)
}

/// Products and sums of a few O(10) numbers: rounding only.
const IDENTITY_TOL: f64 = 1e-9;

/// The largest |a − b| over two series, frame by frame.
fn worst_gap(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn the_paper_defc_run_logs_its_controller_view_and_an_exact_prediction() {
    let dir = tempfile::tempdir().unwrap();
    let (code, json) = heli_run(&["paper-defc-linear"], dir.path(), &[]);
    assert_eq!(code, 0, "{json}");
    let run = &json["runs"][0];
    assert_eq!(run["stop"], "completed");
    assert_eq!(run["frames"], 15001);
    let states = run["metrics"]["states"].as_array().unwrap();
    let u = states.iter().find(|s| s["state"] == "u").unwrap();
    assert_eq!(u["unit"], "m/s");
    assert!(u["settling_time_s"].as_f64().unwrap() < 1.0, "{u}");
    assert!(run["metrics"]["peak_q"].as_f64().unwrap() > 0.0);

    let data = read_run(run["log"].as_str().unwrap()).unwrap();
    let names = heli::design::paper::PAPER_STATES;
    let x_err = |s: &str| data.controller.column(&format!("x_err.{s}")).unwrap();
    // Table IV's offsets at frame 0 (5 mph = 2.2352 m/s), about a zero trim.
    assert!((x_err("u")[0] - 2.2352).abs() < IDENTITY_TOL);
    assert!((x_err("w")[0] - 2.2352).abs() < IDENTITY_TOL);
    // The plant is the prediction's own model with the same delay: the
    // open-loop prediction is the plant frame by frame, and so is the
    // closed-loop one (the same law on the same model, log schema 1.3).
    for s in names {
        let worst = worst_gap(data.prediction.column(s).unwrap(), x_err(s));
        assert!(worst < IDENTITY_TOL, "{s}: {worst}");
        let worst = worst_gap(data.closed_loop.column(s).unwrap(), x_err(s));
        assert!(worst < IDENTITY_TOL, "closed loop {s}: {worst}");
    }
    // u_cmd = −K x_err with the logged gains (Table III DEFC).
    assert_eq!(
        data.controller.column("gains.k_delta_coll_u").unwrap()[0],
        heli::design::paper::DEFC_K[0][0]
    );
    for k in [0usize, 10, 1000] {
        for input in ["delta_coll", "delta_lon"] {
            let want: f64 = -names
                .iter()
                .map(|s| {
                    data.controller
                        .column(&format!("gains.k_{input}_{s}"))
                        .unwrap()[k]
                        * x_err(s)[k]
                })
                .sum::<f64>();
            let got = data.controller.column(&format!("u_cmd.{input}")).unwrap()[k];
            assert!(
                (got - want).abs() < IDENTITY_TOL,
                "{input}@{k}: {got} vs {want}"
            );
        }
    }
    let stop = data.stop_event().unwrap();
    assert_eq!(stop.data["reason"], "completed");
}

#[test]
fn a_batch_runs_in_parallel_and_reports_in_argument_order() {
    let dir = tempfile::tempdir().unwrap();
    let order = [
        "paper-lqr2-linear",
        "paper-lqr1-linear",
        "paper-defc-gust-linear",
    ];
    let (code, json) = heli_run(&order, dir.path(), &["--jobs", "2"]);
    assert_eq!(code, 0, "{json}");
    let runs = json["runs"].as_array().unwrap();
    let names: Vec<&str> = runs
        .iter()
        .map(|r| r["scenario"].as_str().unwrap())
        .collect();
    assert_eq!(names, order);
    for r in runs {
        assert!(
            std::path::Path::new(r["log"].as_str().unwrap()).is_file(),
            "{r}"
        );
    }
    let gust = read_run(runs[2]["log"].as_str().unwrap()).unwrap();
    assert!(gust.events.iter().any(|e| e.kind == "gust"));
}

#[test]
fn a_prediction_model_with_more_states_logs_the_controllers_states_by_name() {
    // The plant (and so, by default, the prediction) is the full 10-state
    // JSBSim linearization; the controller flies the 5 longitudinal states.
    // The logged prediction picks those 5 by name out of the 10 and, the
    // plant being the prediction's own model, equals x_err frame by frame.
    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("full.toml");
    std::fs::write(
        &scenario,
        lqr1_10mph(
            "full",
            &linear_plant("jsbsim-10mph-full.json", 0),
            TABLE_IV_OFFSETS,
            0.5,
            "",
        ),
    )
    .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_heli"))
        .arg("run")
        .arg(&scenario)
        .arg("--log-dir")
        .arg(dir.path())
        .arg("--json")
        .output()
        .unwrap();
    let json: Value = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("{e}: {}", String::from_utf8_lossy(&out.stderr)));
    assert_eq!(out.status.code(), Some(0), "{json}");
    let run = &json["runs"][0];
    assert_eq!(run["prediction_error"].as_array().unwrap().len(), 10);
    let data = read_run(run["log"].as_str().unwrap()).unwrap();
    for s in ["u", "w", "q", "theta", "a1"] {
        let p = data.prediction.column(s).unwrap();
        let e = data.controller.column(&format!("x_err.{s}")).unwrap();
        assert!(p.iter().all(|x| x.is_finite()), "{s} logged as null");
        let worst = worst_gap(p, e);
        assert!(worst < IDENTITY_TOL, "{s}: {worst}");
    }
}

/// `--log-encoding cdr` flies the same run and logs the same frames, in
/// log schema 2; a name it does not know is bad input (exit 2).
#[test]
fn a_cdr_log_holds_the_same_run_as_a_json_one() {
    let dir = tempfile::tempdir().unwrap();
    let [(json_code, json), (cdr_code, cdr)] = [&[][..], &["--log-encoding", "cdr"][..]]
        .map(|extra| heli_run(&["paper-defc-linear"], dir.path(), extra));
    assert_eq!((json_code, cdr_code), (0, 0), "{json}\n{cdr}");
    let (j, c) = (&json["runs"][0], &cdr["runs"][0]);
    assert_eq!(j["metrics"], c["metrics"]);
    let [j, c] = [j, c].map(|r| read_run(r["log"].as_str().unwrap()).unwrap());
    assert_eq!((j.versions.log_schema, c.versions.log_schema), (1, 2));
    let bits = |s: &heli::log::Series| -> Vec<u64> {
        s.columns.iter().flatten().map(|x| x.to_bits()).collect()
    };
    for (a, b) in FrameChannel::ALL.map(|ch| (j.series(ch), c.series(ch))) {
        assert_eq!((&a.names, &a.k), (&b.names, &b.k));
        assert_eq!(bits(a), bits(b), "{:?}", a.names);
    }
    assert_eq!(j.saturated, c.saturated);

    let out = Command::new(env!("CARGO_BIN_EXE_heli"))
        .args(["run", "--log-encoding", "protobuf"])
        .arg(format!("{ROOT}/scripts/scenarios/paper-defc-linear.toml"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("protobuf"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A model whose state name ROS 2 does not allow (`A1`) flies with a JSON
/// log, and a CDR log of it is refused as bad input naming the field.
#[test]
fn a_cdr_log_of_a_name_ros2_refuses_is_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let model_path = format!("{ROOT}/aircraft/xcell60/linear/paper-10mph.json");
    let mut model: Value =
        serde_json::from_str(&std::fs::read_to_string(model_path).unwrap()).unwrap();
    model["states"][4]["name"] = "A1".into();
    std::fs::write(dir.path().join("model.json"), model.to_string()).unwrap();
    let scenario = dir.path().join("upper.toml");
    std::fs::write(
        &scenario,
        "name = \"upper\"\n[plant]\nkind = \"linear\"\nmodel = \"model.json\"\n\
         [trim]\nspeed = \"10 mph\"\n\
         [controller]\nkind = \"design\"\nmethod = \"LQR1\"\nmodel = \"model.json\"\n\
         [initial]\nu = \"5 mph\"\n[run]\nrate_hz = 1000\nduration_s = 0.1\n",
    )
    .unwrap();
    let run = |encoding: &str| {
        Command::new(env!("CARGO_BIN_EXE_heli"))
            .arg("run")
            .arg(&scenario)
            .arg("--log-dir")
            .arg(dir.path().join("logs"))
            .args(["--log-encoding", encoding])
            .output()
            .unwrap()
    };
    let json = run("json");
    assert_eq!(
        json.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&json.stderr)
    );
    let cdr = run("cdr");
    let stderr = String::from_utf8_lossy(&cdr.stderr);
    assert_eq!(cdr.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("\"A1_rad\"") && stderr.contains("CDR"),
        "{stderr}"
    );
}
