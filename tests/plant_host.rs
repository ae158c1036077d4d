//! Host conformance: runs `scripts/plant/host_check.py` in the project venv,
//! which starts `scripts/jsbsim_host.py` over Unix sockets and TCP (with and
//! without `--fault`) and checks the heli-link v1 rules one by one (error
//! codes, hello rule, frame counter, 1 MiB lines, idle timeout, exit codes,
//! fault modes, stdout discipline). This test fails on any failed check and
//! names it.

mod plant_support;

use serde_json::Value;

#[test]
fn jsbsim_host_follows_the_protocol() {
    let report = plant_support::run_json_script("plant/host_check.py");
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
