//! One unit grammar at every entry point: each spelling of a speed is
//! accepted or rejected alike by the CLI speed lists (`trim`, `schedule`,
//! `validate`, and `--unit`), the scenario's quantity fields and a sweep's
//! axes, and every rejection lists the accepted speed units.
//!
//! The CLI cases stop before any JSBSim host starts: each command is given
//! one other bad flag that it checks after its speeds, so an accepted speed
//! list shows as that flag's error and a rejected one as a unit error.

use heli::sim::scenario::Scenario;
use heli::sweep::plan::Plan;
use heli::sweep::SweepFile;
use std::path::PathBuf;
use std::process::Command;

/// Spellings every entry point accepts.
const ACCEPTED: &[&str] = &["10mph", "10 mph", "10 MPH", "10 kts", "10 km/h", "4.5 m/s"];
/// Spellings every entry point rejects: ambiguous, unknown, of another
/// dimension, without a number.
const REJECTED: &[&str] = &["10 mps", "10 furlongs", "10 deg", "mph"];
/// What every rejection lists.
const SPEED_UNITS: &str = "m/s, mph, kt, km/h, ft/s";

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `heli ARGS` → (exit code, stderr).
fn heli(args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_heli"))
        .args(args)
        .env("HELI_ROOT", root())
        .current_dir(std::env::temp_dir())
        .output()
        .expect("run heli");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The CLI entry points: the command for a `--speeds` value, and the error
/// it gives once its speeds are read.
fn cli_entry_points(scenario: &str) -> Vec<(&'static str, Vec<String>, &'static str)> {
    let s = |v: &[&str]| v.iter().map(|a| a.to_string()).collect::<Vec<_>>();
    vec![
        ("trim", s(&["trim", "--dt=-1", "--speeds"]), "--dt"),
        (
            "schedule",
            s(&[
                "schedule",
                "--models-dir",
                "/nonexistent-models",
                "--speeds",
            ]),
            "no JSBSim linearization",
        ),
        (
            "validate",
            s(&[
                "validate",
                "--scenario",
                scenario,
                "--max-nrmse=-1",
                "--speeds",
            ]),
            "--max-nrmse",
        ),
    ]
}

#[test]
fn cli_speed_lists_accept_and_reject_alike() {
    let scenario = root().join("scripts/scenarios/jsbsim-lqr1-10mph.toml");
    let scenario = scenario.to_str().unwrap();
    for (name, args, after) in cli_entry_points(scenario) {
        for &speed in ACCEPTED {
            let mut a: Vec<&str> = args.iter().map(String::as_str).collect();
            a.push(speed);
            let (code, err) = heli(&a);
            assert!(
                code == 2 && err.contains(after) && !err.contains(SPEED_UNITS),
                "{name} --speeds {speed:?}: exit {code}, {err}"
            );
        }
        for &speed in REJECTED {
            let mut a: Vec<&str> = args.iter().map(String::as_str).collect();
            a.push(speed);
            let (code, err) = heli(&a);
            assert!(
                code == 2 && err.contains(SPEED_UNITS) && !err.contains(after),
                "{name} --speeds {speed:?}: exit {code}, {err}"
            );
        }
    }
    // `--unit` reads the same spellings (trim and schedule take it).
    for unit in ["MPH", "kts", "km/h", "Knots"] {
        let (code, err) = heli(&["trim", "--dt=-1", "--speeds", "10", "--unit", unit]);
        assert!(code == 2 && err.contains("--dt"), "--unit {unit}: {err}");
    }
    for unit in ["mps", "furlongs", "deg"] {
        let (code, err) = heli(&["trim", "--dt=-1", "--speeds", "10", "--unit", unit]);
        assert!(
            code == 2 && err.contains(SPEED_UNITS),
            "--unit {unit}: {err}"
        );
    }
}

/// The shipped JSBSim scenario with `field = value` in place of its line
/// `field = "…"` (the field must be on a line of its own).
fn scenario_with(line_start: &str, value: &str) -> String {
    let text = std::fs::read_to_string(root().join("scripts/scenarios/jsbsim-lqr1-10mph.toml"))
        .expect("the shipped scenario");
    let mut found = false;
    let out: Vec<String> = text
        .lines()
        .map(|l| {
            if l.starts_with(line_start) {
                found = true;
                format!("{line_start}{value}")
            } else {
                l.to_string()
            }
        })
        .collect();
    assert!(found, "no line {line_start:?}");
    out.join("\n")
}

fn parse_scenario(text: &str) -> Result<Scenario, String> {
    let dir = root().join("scripts/scenarios");
    Scenario::parse(text, &dir.join("t.toml"), &dir).map_err(|e| e.to_string())
}

#[test]
fn scenario_fields_accept_and_reject_alike() {
    // `trim.speed` and an initial offset on a velocity state.
    for field in ["speed = ", "u = "] {
        for &speed in ACCEPTED {
            let text = scenario_with(field, &format!("{speed:?}"));
            assert!(
                parse_scenario(&text).is_ok(),
                "{field}{speed:?}: {:?}",
                parse_scenario(&text).err()
            );
        }
        for &speed in REJECTED {
            let e = parse_scenario(&scenario_with(field, &format!("{speed:?}"))).unwrap_err();
            assert!(e.contains(SPEED_UNITS), "{field}{speed:?}: {e}");
        }
    }
    // A bare number says its unit is missing and gives an example.
    let e = parse_scenario(&scenario_with("speed = ", "13")).unwrap_err();
    assert!(
        e.contains("trim.speed") && e.contains("no unit") && e.contains("e.g. \"13 mph\""),
        "{e}"
    );
}

fn sweep(axis: &str) -> Result<Plan, String> {
    let dir = tempfile::tempdir().unwrap();
    let base = root().join("scripts/scenarios/jsbsim-lqr1-10mph.toml");
    let text = format!(
        "format = \"heli-sweep/1\"\nname = \"t\"\nscenario = {:?}\n{axis}",
        base.to_str().unwrap()
    );
    let path = dir.path().join("s.toml");
    let file = SweepFile::parse(&text, &path).map_err(|e| chain(&e))?;
    Plan::new(file).map_err(|e| chain(&e))
}

/// The error and its sources, as the CLI prints them.
fn chain(e: &(dyn std::error::Error + 'static)) -> String {
    let mut s = e.to_string();
    let mut cur = e.source();
    while let Some(c) = cur {
        s += &format!(": {c}");
        cur = c.source();
    }
    s
}

#[test]
fn sweep_axes_accept_and_reject_alike() {
    for &speed in ACCEPTED {
        let grid = format!("[[axis]]\npath = \"trim.speed\"\ngrid = [{speed:?}]\n");
        assert!(
            sweep(&grid).is_ok(),
            "grid {speed:?}: {:?}",
            sweep(&grid).err()
        );
        let random = format!("seed = 1\ncases = 2\n[[axis]]\npath = \"initial.u\"\nrandom = \"uniform\"\nlow = {speed:?}\nhigh = \"20 mph\"\n");
        assert!(
            sweep(&random).is_ok(),
            "low {speed:?}: {:?}",
            sweep(&random).err()
        );
    }
    for &speed in REJECTED {
        let grid = format!("[[axis]]\npath = \"trim.speed\"\ngrid = [{speed:?}]\n");
        let random = format!("seed = 1\ncases = 2\n[[axis]]\npath = \"initial.u\"\nrandom = \"uniform\"\nlow = {speed:?}\nhigh = {speed:?}\n");
        for axis in [grid, random] {
            match sweep(&axis) {
                Ok(_) => panic!("{axis}: accepted"),
                Err(e) => assert!(e.contains(SPEED_UNITS), "{axis}: {e}"),
            }
        }
    }
}
