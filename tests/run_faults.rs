//! `heli run` when things go wrong, against the real JSBSim host (the
//! project venv) and the linear plant: a host that exits, hangs or sends
//! garbage (`HELI_HOST_FAULT`, test-only), a NaN state, Ctrl-C, and bad
//! scenario files. Every flown run must leave a finished, readable log whose
//! last event (`stop`) says why it ended; bad input must exit 2 naming the
//! field. JSBSim runs are kept to 0.5 s simulated.

use heli::log::read_run;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

mod run_support;

use run_support::{lqr1_10mph, JSBSIM_PLANT, ROOT, TABLE_IV_OFFSETS};

/// A JSBSim scenario: LQR1 designed on the 10 mph linearization, Table IV's
/// offsets, 0.5 s at 1 kHz.
fn jsbsim_scenario(extra: &str) -> String {
    lqr1_10mph("fault", JSBSIM_PLANT, TABLE_IV_OFFSETS, 0.5, extra)
}

struct Run {
    out: Output,
    logs: PathBuf,
    _dir: tempfile::TempDir,
}

impl Run {
    fn code(&self) -> i32 {
        self.out.status.code().unwrap_or(-1)
    }
    fn stderr(&self) -> String {
        String::from_utf8_lossy(&self.out.stderr).into_owned()
    }
    fn json(&self) -> Value {
        serde_json::from_slice(&self.out.stdout).unwrap_or_else(|e| {
            panic!(
                "stdout is not JSON ({e}): {}",
                String::from_utf8_lossy(&self.out.stdout)
            )
        })
    }
    /// The single log the run wrote (in its run directory, `latest`).
    fn log(&self) -> PathBuf {
        let logs: Vec<_> = std::fs::read_dir(self.logs.join("latest"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
            .collect();
        assert_eq!(logs.len(), 1, "{logs:?}");
        logs[0].clone()
    }
}

fn heli_run(text: &str, fault: Option<&str>) -> Run {
    heli_run_with(text, fault, &[])
}

/// [`heli_run`] with more arguments.
fn heli_run_with(text: &str, fault: Option<&str>, args: &[&str]) -> Run {
    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("s.toml");
    std::fs::write(&scenario, text).unwrap();
    let logs = dir.path().join("logs");
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_heli"));
    cmd.arg("run")
        .arg(&scenario)
        .arg("--log-dir")
        .arg(&logs)
        .arg("--json")
        .args(args);
    cmd.env_remove("HELI_HOST_FAULT");
    if let Some(f) = fault {
        cmd.env("HELI_HOST_FAULT", f);
    }
    Run {
        out: cmd.output().unwrap(),
        logs,
        _dir: dir,
    }
}

/// The log's stop event: (reason, message).
fn stop_of(log: &Path) -> (String, String, u64) {
    let data = read_run(log).unwrap();
    assert!(!data.truncated, "{:?}", data.truncation);
    let stop = data.stop_event().expect("a stop event");
    assert!(
        std::ptr::eq(stop, data.events.last().unwrap()),
        "stop is the last event"
    );
    (
        stop.data["reason"].as_str().unwrap().to_string(),
        stop.message.clone(),
        data.plant.len() as u64,
    )
}

fn check_fault(fault: &str, code: i32, reason: &str, says: &str) {
    let r = heli_run(&jsbsim_scenario(""), Some(fault));
    assert_eq!(r.code(), code, "{fault}: {}", r.stderr());
    let run = &r.json()["runs"][0];
    assert_eq!(run["stop"], reason, "{run}");
    assert!(run["message"].as_str().unwrap().contains(says), "{run}");
    let (log_reason, message, frames) = stop_of(&r.log());
    assert_eq!(log_reason, reason);
    assert!(message.contains(says), "{message}");
    // Every frame up to the fault is in the log.
    assert!(frames >= 200, "{frames} frames");
}

#[test]
fn a_host_that_exits_mid_run_stops_the_run_with_host_exited() {
    check_fault("exit@200", 3, "host_exited", "exited");
}

#[test]
fn a_host_that_hangs_times_out() {
    check_fault("hang@200", 3, "timeout", "no reply");
}

#[test]
fn a_garbage_packet_stops_the_run_with_an_error() {
    check_fault("garbage@200", 3, "error", "not valid");
}

/// Issue 14: a host value out of range is a protocol error (exit 3), not a
/// divergence: a binary frame can carry an infinity, which the host never sends.
#[test]
fn an_infinite_state_value_is_a_protocol_error() {
    check_fault("inf@200", 3, "error", "never an infinity");
}

#[test]
fn a_nan_state_is_a_divergence() {
    check_fault("nan@200", 1, "diverged", "not finite");
}

#[test]
fn a_jsbsim_run_completes_and_its_log_passes_the_python_mcap_check() {
    let r = heli_run(&jsbsim_scenario(""), None);
    assert_eq!(r.code(), 0, "{}", r.stderr());
    let run = &r.json()["runs"][0];
    assert_eq!(run["stop"], "completed", "{run}");
    assert_eq!(run["frames"], 501, "{run}");
    let log = r.log();
    let data = read_run(&log).unwrap();
    let kinds: Vec<&str> = data.events.iter().map(|e| e.kind.as_str()).collect();
    for kind in ["trim", "stabilizer", "controller", "stop"] {
        assert!(kinds.contains(&kind), "{kinds:?}");
    }
    assert!(data.versions.jsbsim.is_some() && data.versions.link_protocol.is_some());
    assert!(data
        .scenario
        .as_ref()
        .unwrap()
        .text
        .contains("method = \"LQR1\""));
    assert!(data.controller_json.as_deref().unwrap().contains("LQR1"));
    assert_eq!(data.models.len(), 2, "{:?}", data.models.keys());

    let env = heli::pyenv::ensure().expect("the project venv");
    let out = Command::new(env.python())
        .arg(env.script("check_mcap.py"))
        .arg(&log)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(summary["failure_count"], 0, "{stdout}");
    assert_eq!(summary["messages"]["/plant/state"], 501, "{stdout}");
    assert_eq!(summary["stop"]["data"]["reason"], "completed", "{stdout}");
}

/// The compression of every chunk in a log, read with the `mcap` crate.
fn chunk_compressions(log: &Path) -> Vec<String> {
    let bytes = std::fs::read(log).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary");
    summary
        .chunk_indexes
        .iter()
        .map(|c| c.compression.clone())
        .collect()
}

#[test]
fn jsbsim_logs_are_uncompressed_unless_asked() {
    let plain = heli_run(&jsbsim_scenario(""), None);
    assert_eq!(plain.code(), 0, "{}", plain.stderr());
    let zstd = heli_run_with(&jsbsim_scenario(""), None, &["--log-compression", "zstd"]);
    assert_eq!(zstd.code(), 0, "{}", zstd.stderr());
    let [a, b] = [&plain, &zstd].map(|r| chunk_compressions(&r.log()));
    assert!(!a.is_empty() && a.iter().all(|c| c.is_empty()), "{a:?}");
    assert!(!b.is_empty() && b.iter().all(|c| c == "zstd"), "{b:?}");
    let [x, y] = [&plain, &zstd].map(|r| read_run(r.log()).unwrap());
    assert_eq!(x.plant.len(), 501);
    assert_eq!(y.plant.len(), x.plant.len());
    let bad = heli_run_with(&jsbsim_scenario(""), None, &["--log-compression", "rar"]);
    assert_eq!(bad.code(), 2, "{}", bad.stderr());
}

#[test]
fn ctrl_c_finishes_the_log_and_exits_130() {
    // A long linear run (no Python), interrupted after it has started.
    let dir = tempfile::tempdir().unwrap();
    let scenario = dir.path().join("long.toml");
    std::fs::write(
        &scenario,
        format!(
            r#"name = "long"
[plant]
kind = "linear"
model = "{ROOT}/aircraft/xcell60/linear/paper-10mph.json"
[trim]
speed = "10 mph"
[controller]
kind = "paper"
name = "DEFC"
[initial]
u = "5 mph"
[run]
rate_hz = 1000
duration_s = 3000
"#
        ),
    )
    .unwrap();
    let logs = dir.path().join("logs");
    let child = Command::new(env!("CARGO_BIN_EXE_heli"))
        .arg("run")
        .arg(&scenario)
        .arg("--log-dir")
        .arg(&logs)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the log exists (the run is flying), at most 30 s.
    for _ in 0..300 {
        if std::fs::read_dir(logs.join("latest"))
            .map(|mut d| d.next().is_some())
            .unwrap_or(false)
        {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    std::thread::sleep(std::time::Duration::from_millis(300));
    // SAFETY: sending a signal to our own child by its pid.
    unsafe {
        libc::kill(child.id() as i32, libc::SIGINT);
    }
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("interrupted"), "{stderr}");
    let log = std::fs::read_dir(logs.join("latest"))
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    let (reason, message, frames) = stop_of(&log);
    assert_eq!(reason, "interrupted");
    assert!(message.contains("Ctrl-C"), "{message}");
    assert!(frames > 0 && frames < 3_000_001, "{frames}");
}

/// A bad scenario: exit 2, the message names `says`, nothing flies.
fn check_bad(text: &str, says: &str) {
    let r = heli_run(text, None);
    assert_eq!(r.code(), 2, "{}", r.stderr());
    assert!(
        r.stderr().contains(says),
        "expected {says:?} in: {}",
        r.stderr()
    );
    assert!(!r.logs.exists() || std::fs::read_dir(&r.logs).unwrap().next().is_none());
}

#[test]
fn bad_scenario_files_exit_2_naming_the_problem() {
    let good = jsbsim_scenario("");
    check_bad(
        &good.replace("duration_s = 0.5", "duration_s = 0.5\nspeed = 3"),
        "speed",
    );
    check_bad(
        &good.replace("speed = \"10 mph\"", "speed = \"10 deg\""),
        "trim.speed",
    );
    check_bad(
        &good.replace("duration_s = 0.5", "duration_s = -1"),
        "run.duration_s",
    );
    let missing = good
        .replace("kind = \"design\"\nmethod = \"LQR1\"", "kind = \"gains\"")
        .replace(
            &format!("model = \"{ROOT}/aircraft/xcell60/linear/jsbsim-10mph.json\""),
            "file = \"no-such-gains.json\"",
        );
    check_bad(&missing, "no-such-gains.json");
    check_bad(
        &good.replace("method = \"LQR1\"", "method = \"LQR1\"\nbound = 2.0"),
        "controller.bound",
    );
}

#[test]
fn a_head_wind_gust_on_jsbsim_raises_the_airspeed_by_its_speed() {
    let r = heli_run(
        &jsbsim_scenario("[[disturbance]]\nkind = \"gust\"\nat_s = 0.2\nu = \"-1 m/s\"\n"),
        None,
    );
    assert_eq!(r.code(), 0, "{}", r.stderr());
    let data = read_run(r.log()).unwrap();
    assert!(
        data.events.iter().any(|e| e.kind == "gust" && e.k == 200),
        "{:?}",
        data.events
    );
    let vt = data.plant.column("vt_mps").unwrap();
    // The wind acts from the step after frame 200. With |w| ≪ |u| the
    // airspeed grows by the head wind's 1 m/s to within cos of the angle of
    // attack and one frame of acceleration: 2 cm/s.
    const GUST_TOL_MPS: f64 = 0.02;
    let jump = vt[201] - vt[200];
    assert!(
        (jump - 1.0).abs() < GUST_TOL_MPS,
        "airspeed jump {jump} m/s"
    );
}
