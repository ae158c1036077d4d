//! `heli run`'s preflight check (issue 12 item 7), on a linear plant so
//! that it is fast: LQR2 designed on the JSBSim 10 mph model, flown on that
//! model with one frame of input delay, is unstable at 1 kHz (the shipped
//! `jsbsim-lqr2-*.toml` scenarios' comment: |z| ≈ 1.18 for its collective
//! loop) and stable at 4 kHz. The unstable law is refused with exit 2 and
//! its pole and rate in the message; `--no-preflight` flies it (and it
//! diverges, as the preflight said); the stable one passes and flies.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const HELI: &str = env!("CARGO_BIN_EXE_heli");
const ROOT: &str = env!("CARGO_MANIFEST_DIR");

fn scenario(dir: &Path, rate_hz: u32) -> PathBuf {
    let text = format!(
        "name = \"lqr2-linear-{rate_hz}hz\"\n\
         [plant]\nkind = \"linear\"\nmodel = \"{ROOT}/aircraft/xcell60/linear/jsbsim-10mph.json\"\n\
         input_delay_frames = 1\n\
         [trim]\nspeed = \"10 mph\"\n\
         [controller]\nkind = \"design\"\nmethod = \"LQR2\"\n\
         model = \"{ROOT}/aircraft/xcell60/linear/jsbsim-10mph.json\"\n\
         [initial]\nu = \"5 mph\"\nw = \"5 mph\"\n\
         [run]\nrate_hz = {rate_hz}\nduration_s = 0.5\n"
    );
    let path = dir.join(format!("lqr2-{rate_hz}.toml"));
    std::fs::write(&path, text).unwrap();
    path
}

fn heli(dir: &Path, args: &[&str], file: &Path) -> Output {
    Command::new(HELI)
        .arg("run")
        .args(args)
        .arg("--log-dir")
        .arg(dir.join("logs"))
        .arg(file)
        .env("HELI_ROOT", ROOT)
        .output()
        .expect("heli runs")
}

#[test]
fn an_unstable_law_is_refused_with_exit_2_naming_its_pole_and_rate() {
    let dir = tempfile::tempdir().unwrap();
    let file = scenario(dir.path(), 1000);
    let out = heli(dir.path(), &[], &file);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    for part in [
        "preflight: the closed loop of LQR2",
        "at 10 mph",
        "at 1000 Hz with 1 frame of delay is unstable: pole z = ",
        "1/s); fly anyway with --no-preflight",
    ] {
        assert!(stderr.contains(part), "{part:?} not in {stderr}");
    }
    // The JSON says the same, with the pole.
    let out = heli(dir.path(), &["--json"], &file);
    assert_eq!(out.status.code(), Some(2));
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let run = &doc["runs"][0];
    assert_eq!(run["stop"], "not_run");
    assert_eq!(run["input_error"], true);
    let pf = &run["preflight"];
    assert_eq!(pf["stable"], false);
    assert_eq!(pf["rate_hz"], 1000.0);
    assert_eq!(pf["delay_frames"], 1);
    assert!(pf["spectral_radius"].as_f64().unwrap() > 1.0, "{pf}");
}

#[test]
fn no_preflight_flies_the_unstable_law_and_it_diverges() {
    let dir = tempfile::tempdir().unwrap();
    let file = scenario(dir.path(), 1000);
    let out = heli(dir.path(), &["--no-preflight", "--json"], &file);
    assert_eq!(
        out.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let run = &doc["runs"][0];
    assert_eq!(run["stop"], "diverged", "{run}");
    assert!(run["preflight"].is_null(), "skipped: {}", run["preflight"]);
}

#[test]
fn a_stable_law_passes_the_preflight_and_flies() {
    let dir = tempfile::tempdir().unwrap();
    let file = scenario(dir.path(), 4000);
    let out = heli(dir.path(), &["--json"], &file);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let run = &doc["runs"][0];
    assert_eq!(run["stop"], "completed");
    let pf = &run["preflight"];
    assert_eq!(pf["stable"], true);
    assert_eq!(pf["rate_hz"], 4000.0);
    assert_eq!(pf["plant"], "jsbsim-10mph");
    assert!(pf["spectral_radius"].as_f64().unwrap() < 1.0, "{pf}");
}
