//! Shared by the sweep tests: `heli` itself, sweep files on shipped
//! scenarios, and each case's result in the form that must not depend on
//! the sharding.

#![allow(dead_code)] // each test binary uses its own part of the support

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub const HELI: &str = env!("CARGO_BIN_EXE_heli");
pub const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// Runs `heli ARGS FILES` to its end.
pub fn heli(args: &[&str], files: &[&Path]) -> Output {
    Command::new(HELI)
        .args(args)
        .args(files)
        .output()
        .expect("heli runs")
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Asserts that `o` exited with `code` and said `needle` on stderr.
pub fn assert_fails_with(o: &Output, code: i32, needle: &str) {
    assert_eq!(o.status.code(), Some(code), "{}", stderr(o));
    assert!(
        stderr(o).contains(needle),
        "{needle:?} not in {}",
        stderr(o)
    );
}

/// Runs the sweep `file` into `out` as `shards` shards, one after the
/// other with one job each, as a job array's tasks would; panics naming
/// the shard that fails.
pub fn run_in_shards(file: &Path, out: &Path, shards: usize) {
    for i in 0..shards {
        let shard = format!("{i}/{shards}");
        let o = heli(
            &[
                "sweep",
                "run",
                "--keep-logs",
                "none",
                "--jobs",
                "1",
                "--shard",
                &shard,
                "--out",
            ],
            &[out, file],
        );
        assert!(o.status.success(), "shard {shard}: {}", stderr(&o));
    }
}

/// The id `heli sweep plan --json` gives the sweep `file`.
pub fn sweep_id(file: &Path) -> String {
    id_of(&heli(&["sweep", "plan", "--json"], &[file]))
}

/// [`sweep_id`] with the project root (`HELI_ROOT`) `root`.
pub fn sweep_id_under(root: &Path, file: &Path) -> String {
    let o = Command::new(HELI)
        .args(["sweep", "plan", "--json"])
        .arg(file)
        .env("HELI_ROOT", root)
        .output()
        .expect("heli runs");
    id_of(&o)
}

/// The `sweep_id` of `heli sweep plan --json`'s output `o`.
fn id_of(o: &Output) -> String {
    assert!(o.status.success(), "{}", stderr(o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    v["sweep_id"].as_str().unwrap().to_string()
}

/// A sweep file `DIR/NAME.toml` on the shipped scenario `scenario`
/// (`scripts/scenarios/`) with `body` after the header.
pub fn sweep_on(dir: &Path, name: &str, scenario: &str, body: &str) -> PathBuf {
    let scenario = Path::new(ROOT).join("scripts/scenarios").join(scenario);
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(
        &path,
        format!(
            "format = \"heli-sweep/1\"\nname = \"{name}\"\nscenario = \"{}\"\n{body}",
            scenario.display()
        ),
    )
    .unwrap();
    path
}

/// Each case's result in a merged `sweep.json` without what may differ
/// between runs (wall time, shard, log path).
pub fn comparable(sweep_json: &Path) -> Vec<serde_json::Value> {
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(sweep_json).unwrap()).unwrap();
    v["results"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| {
            serde_json::json!({"case": r["case"], "values": r["values"], "stop": r["stop"],
                "pass": r["pass"], "failures": r["failures"], "metrics": r["metrics"],
                "trim": r["trim"]})
        })
        .collect()
}

/// `heli sweep report DIR`, which must find no case missing, then
/// [`comparable`] of its `sweep.json`.
pub fn report(dir: &Path) -> Vec<serde_json::Value> {
    let o = heli(&["sweep", "report"], &[dir]);
    assert!(
        matches!(o.status.code(), Some(0 | 1)),
        "report: {}",
        stderr(&o)
    );
    let merged = dir.join("sweep.json");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&merged).unwrap()).unwrap();
    assert_eq!(
        v["missing"].as_array().map(Vec::len),
        Some(0),
        "{}",
        v["missing"]
    );
    comparable(&merged)
}
