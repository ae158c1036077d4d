//! Shared by the plant integration tests: run one of the plant's Python
//! scripts in the project venv and read the JSON object it prints.

use serde_json::Value;
use std::process::Command;

/// Runs `scripts/<script>` with the venv's Python from the project root;
/// panics with the script's stderr if it fails or prints no JSON.
pub fn run_json_script(script: &str) -> Value {
    let env = heli::pyenv::ensure().expect("project venv");
    let out = Command::new(env.python())
        .arg(env.script(script))
        .current_dir(env.root())
        .output()
        .unwrap_or_else(|e| panic!("cannot run {script}: {e}"));
    assert!(
        out.status.success(),
        "{script} failed ({}):\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("{script} did not print one JSON object: {e}"))
}
