//! Host conformance: runs `scripts/plant/host_check.py` in the project venv,
//! which starts `scripts/jsbsim_host.py` over Unix sockets and TCP (with and
//! without `--fault`) and checks the heli-link v1 rules one by one (error
//! codes, hello rule, frame counter, 1 MiB lines, idle timeout, exit codes,
//! fault modes, stdout discipline). This test fails on any failed check and
//! names it.

use serde_json::Value;
use std::process::Command;

#[test]
fn jsbsim_host_follows_the_protocol() {
    let env = heli::pyenv::ensure().expect("project venv");
    let out = Command::new(env.python())
        .arg(env.script("plant/host_check.py"))
        .current_dir(env.root())
        .output()
        .expect("run host_check.py");
    assert!(
        out.status.success(),
        "host_check.py failed ({}):\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    let report: Value =
        serde_json::from_slice(&out.stdout).expect("host_check.py prints one JSON object");
    let checks = report["checks"].as_array().expect("checks");
    assert!(checks.len() > 40, "too few checks ran: {}", checks.len());
    let failed: Vec<String> = checks
        .iter()
        .filter(|c| c["ok"] != Value::Bool(true))
        .map(|c| format!("{}: {}", c["name"], c["detail"]))
        .collect();
    assert!(
        failed.is_empty(),
        "failed host checks:\n{}",
        failed.join("\n")
    );
}
