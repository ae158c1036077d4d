//! `heli study paper --sweep` end to end: the README's main job, and the
//! study's envelope sweep (issue 13, item 5), as a user runs them.
//!
//! The study's own figures (Table III, the radii, the DE search) are
//! checked in `design_paper`; this test checks what the command promises
//! a reader of its output: every run it counts has its log, every figure
//! the report shows exists, the claims table says what the summary line
//! says, and the sweep section of the report is the sweep's own report,
//! with every case of the shipped sweep's plan flown once. A second study,
//! without the sweep, logs in CDR: every run's log is then in log schema 2.

use serde_json::Value;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;

const HELI: &str = env!("CARGO_BIN_EXE_heli");
const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// The numbers in `line` after each of `labels`, in order: the summary line
/// is one sentence of counts, each after its words.
fn counts_after(line: &str, labels: &[&str]) -> Vec<usize> {
    let mut rest = line;
    labels
        .iter()
        .map(|label| {
            let at = rest
                .find(label)
                .unwrap_or_else(|| panic!("{label:?} not in {line:?}"));
            rest = &rest[at + label.len()..];
            let digits: String = rest
                .trim_start()
                .chars()
                .take_while(char::is_ascii_digit)
                .collect();
            digits
                .parse()
                .unwrap_or_else(|_| panic!("no count after {label:?} in {line:?}"))
        })
        .collect()
}

/// Every `.mcap` file under `dir`, at any depth.
fn mcap_files(dir: &Path) -> Vec<PathBuf> {
    let mut found = vec![];
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            found.extend(mcap_files(&path));
        } else if path.extension().is_some_and(|e| e == "mcap") {
            found.push(path);
        }
    }
    found
}

/// The targets of the markdown images `![..](target)` in `text`.
fn image_targets(text: &str) -> Vec<String> {
    text.split("![")
        .skip(1)
        .filter_map(|s| {
            let start = s.find("](")? + 2;
            let len = s[start..].find(')')?;
            Some(s[start..start + len].to_string())
        })
        .collect()
}

/// The log schema version of the run log at `path` (1: JSON frames, 2: CDR).
fn log_schema(path: &Path) -> u32 {
    heli::log::read_run(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .versions
        .log_schema
}

/// Runs `heli study paper` with `options` into `out`; its stdout, once it
/// succeeded, and the summary line in it.
fn study(options: &[&str], out: &Path) -> (String, String) {
    let o = Command::new(HELI)
        .args(["study", "paper"])
        .args(options)
        .arg("--out")
        .arg(out)
        .output()
        .expect("heli runs");
    let stdout = String::from_utf8_lossy(&o.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stdout}\n{stderr}");
    let summary = stdout
        .lines()
        .find(|l| l.starts_with("study done in"))
        .unwrap_or_else(|| panic!("no summary line in {stdout}"))
        .to_string();
    (stdout, summary)
}

#[test]
fn the_study_with_its_sweep_writes_what_its_summary_says() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("study");
    let (stdout, summary) = study(&["--sweep"], &out);

    let report_path = out.join("report.md");
    assert!(
        stdout.contains(&format!("report: {}", report_path.display())),
        "{stdout}"
    );
    let report = std::fs::read_to_string(&report_path).unwrap();
    assert!(report.starts_with("# The paper's study on the JSBSim plant"));

    // Every run counted has a log, and no log is left over.
    let c = counts_after(
        &summary,
        &[
            "):",
            "(",
            "paper's model,",
            "(",
            "front;",
            "claims:",
            "hold,",
            "not hold,",
        ],
    );
    let (ideal_runs, ideal_failed, realistic_runs, realistic_failed) = (c[0], c[1], c[2], c[4]);
    let (holds, does_not_hold, not_tested) = (c[5], c[6], c[7]);
    assert_eq!((ideal_failed, realistic_failed), (0, 0), "{summary}");
    let sweep_dir = out.join("sweep");
    let study_logs: Vec<_> = mcap_files(&out)
        .into_iter()
        .filter(|p| !p.starts_with(&sweep_dir))
        .collect();
    assert_eq!(
        study_logs.len(),
        ideal_runs + realistic_runs,
        "{summary}: {study_logs:?}"
    );
    // The default encoding is JSON (log schema 1), the control of the CDR
    // study below.
    for log in &study_logs {
        assert_eq!(log_schema(log), 1, "{}", log.display());
    }

    // The claims table says what the summary line says.
    let verdicts = |verdict: &str| {
        report
            .lines()
            .filter(|l| l.starts_with("| ") && l.contains(&format!("| {verdict} |")))
            .count()
    };
    assert_eq!(
        (
            verdicts("holds"),
            verdicts("**does not hold**"),
            verdicts("**not tested**")
        ),
        (holds, does_not_hold, not_tested),
        "{summary}"
    );

    // Every figure the report shows is a PNG beside it.
    let figures = image_targets(&report);
    assert!(figures.len() >= 4, "{figures:?}");
    for f in &figures {
        let bytes = std::fs::read(out.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert!(bytes.starts_with(b"\x89PNG\r\n\x1a\n"), "{f} is not a PNG");
    }

    // The sweep: the plan's every case flown once, its report's counts in
    // the study's report, a log kept for each failing case and no other.
    let plan = Command::new(HELI)
        .args(["sweep", "plan", "--json"])
        .arg(Path::new(ROOT).join("scripts/sweeps/envelope.toml"))
        .output()
        .unwrap();
    assert!(plan.status.success());
    let plan: Value = serde_json::from_slice(&plan.stdout).unwrap();
    let sweep: Value =
        serde_json::from_str(&std::fs::read_to_string(sweep_dir.join("sweep.json")).unwrap())
            .unwrap();
    assert_eq!(sweep["sweep_id"], plan["sweep_id"]);
    let planned = plan["list"].as_array().unwrap();
    let results = sweep["results"].as_array().unwrap();
    assert_eq!(results.len(), planned.len());
    for (r, p) in results.iter().zip(planned) {
        assert_eq!(r["case"], p["case"]);
        assert_eq!(r["values"], p["values"], "case {}", p["case"]);
    }
    let failed: BTreeSet<u64> = sweep["failed"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_u64().unwrap())
        .collect();
    let ran = results.len();
    let passed = results.iter().filter(|r| r["pass"] == true).count();
    assert_eq!(passed + failed.len(), ran);
    assert_eq!(sweep["missing"].as_array().unwrap().len(), 0);
    let line = format!(
        "{ran} cases ({} axes): {ran} ran, {passed} passed, {} failed, 0 missing.",
        plan["axes"].as_array().unwrap().len(),
        failed.len()
    );
    let section = report
        .split("\n## Sweep `envelope`\n")
        .nth(1)
        .unwrap_or_else(|| panic!("no sweep section in {report_path:?}"));
    assert!(section.contains(&line), "{line:?} not in {section}");
    assert!(section.contains("(sweep/sweep.md)"));
    assert!(stdout.contains(&format!(
        "envelope sweep: {ran} cases, {} failing the criteria",
        failed.len()
    )));
    for r in results {
        let case = r["case"].as_u64().unwrap();
        match r["log"].as_str() {
            Some(log) => {
                assert!(failed.contains(&case), "passing case {case} kept {log}");
                assert!(Path::new(log).is_file(), "case {case}: no {log}");
            }
            None => assert!(!failed.contains(&case), "failing case {case} kept no log"),
        }
    }
    assert_eq!(mcap_files(&sweep_dir).len(), failed.len());
}

#[test]
fn the_study_logs_every_run_in_the_encoding_asked_for() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("study");
    let (_, summary) = study(&["--log-encoding", "cdr"], &out);
    let c = counts_after(&summary, &["):", "(", "paper's model,"]);
    let logs = mcap_files(&out);
    assert_eq!(logs.len(), c[0] + c[2], "{summary}: {logs:?}");
    for log in &logs {
        assert_eq!(log_schema(log), 2, "{}", log.display());
    }
}
