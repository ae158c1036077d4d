//! `heli sweep` on the JSBSim host (started by `heli`, one per worker):
//! plant perturbations reach the host's trim and resets, and a case's
//! result does not depend on the cases flown before it on the same host,
//! so three local shards give the unsharded results bit for bit.

mod sweep_support;

use std::path::{Path, PathBuf};
use sweep_support::{heli, report as results, run_in_shards, stderr, sweep_on};

/// A sweep file on the shipped 10 mph DE scenario (ideal profile, 1 kHz)
/// with `body` after the header, and 1 s runs.
fn sweep(dir: &Path, name: &str, body: &str) -> PathBuf {
    sweep_on(
        dir,
        name,
        "jsbsim-de-10mph.toml",
        &format!("{body}[[axis]]\npath = \"run.duration_s\"\ngrid = [1]\n"),
    )
}

/// Runs `heli sweep run FILE --out DIR ARGS` and reports DIR: each case's
/// result without what may differ between runs (wall time, shard, log).
fn run_and_report(file: &Path, out: &Path, args: &[&str]) -> Vec<serde_json::Value> {
    let o = heli(
        &[&["sweep", "run", "--keep-logs", "none"], args, &["--out"]].concat(),
        &[out, file],
    );
    assert!(o.status.success(), "sweep run {args:?}: {}", stderr(&o));
    results(out)
}

fn collective(r: &serde_json::Value) -> f64 {
    r["trim"]["controls"]["delta_coll_rad"]
        .as_f64()
        .unwrap_or_else(|| panic!("no trim collective in {r}"))
}

#[test]
fn perturbed_cases_trim_and_fly_the_perturbed_plant() {
    let dir = tempfile::tempdir().unwrap();
    // Cases: (mass 1, rpm 1), (1, 0.9), (1.3, 1), (1.3, 0.9).
    let file = sweep(
        dir.path(),
        "perturbed",
        "[[axis]]\npath = \"plant.mass_scale\"\ngrid = [1.0, 1.3]\n\
         [[axis]]\npath = \"plant.rotor_rpm_scale\"\ngrid = [1.0, 0.9]\n",
    );
    let r = run_and_report(&file, &dir.path().join("out"), &["--jobs", "2"]);
    assert_eq!(r.len(), 4);
    for c in &r {
        // Heavier with a slower rotor, the design may lose the aircraft:
        // that is a result too, but every case must have flown.
        assert!(
            matches!(c["stop"].as_str(), Some("completed" | "diverged")),
            "{c}"
        );
        let p = &c["trim"]["perturbation"];
        assert_eq!(p["mass_scale"], c["values"]["plant.mass_scale"], "{c}");
        assert_eq!(
            p["rotor_rpm_scale"], c["values"]["plant.rotor_rpm_scale"],
            "{c}"
        );
    }
    // Level flight holds the weight up: 30 % more mass needs more thrust,
    // so more collective; a rotor 10 % slower needs more blade pitch for
    // the same thrust (thrust grows with the square of the tip speed).
    let nominal = collective(&r[0]);
    assert!(
        collective(&r[2]) > nominal,
        "heavier: {} vs {nominal}",
        collective(&r[2])
    );
    assert!(
        collective(&r[1]) > nominal,
        "slower rotor: {} vs {nominal}",
        collective(&r[1])
    );
    assert!(collective(&r[3]) > collective(&r[2]), "heavier and slower");
    // The runs fly the perturbed plant: the responses differ, not only the trims.
    assert_ne!(r[0]["metrics"], r[2]["metrics"]);
    assert_ne!(r[0]["metrics"], r[1]["metrics"]);
}

#[test]
fn three_local_shards_equal_the_unsharded_jsbsim_run_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    // Two trim speeds × 3 draws of the offset and the mass: each host
    // trims anew between cases, and a case meets other predecessors in
    // every sharding.
    let file = sweep(
        dir.path(),
        "sharded",
        "seed = 3\ncases = 3\n\
         [[axis]]\npath = \"trim.speed\"\ngrid = [\"4 mph\", \"10 mph\"]\n\
         [[axis]]\npath = \"initial.u\"\nrandom = \"uniform\"\nlow = \"-5 mph\"\nhigh = \"5 mph\"\n\
         [[axis]]\npath = \"plant.mass_scale\"\nrandom = \"uniform\"\nlow = 0.9\nhigh = 1.1\n",
    );
    let whole = run_and_report(&file, &dir.path().join("whole"), &["--jobs", "2"]);
    let sharded_dir = dir.path().join("sharded");
    run_in_shards(&file, &sharded_dir, 3);
    let sharded = results(&sharded_dir);
    assert_eq!(whole.len(), 6);
    for (w, s) in whole.iter().zip(&sharded) {
        assert_eq!(w["stop"], "completed", "{w}");
        assert_eq!(w, s, "case {} differs between the shardings", w["case"]);
    }
}

/// Runs `heli sweep run --jobs 1 --json --out OUT FILE ARGS`, its hosts
/// with the fault `fault` (`HELI_HOST_FAULT`; None: none), to its end:
/// the shard's summary.
fn run_with_fault(
    file: &Path,
    out: &Path,
    fault: Option<&str>,
    args: &[&str],
) -> serde_json::Value {
    let mut cmd = std::process::Command::new(sweep_support::HELI);
    cmd.args(["sweep", "run", "--jobs", "1", "--json", "--out"])
        .arg(out)
        .arg(file)
        .args(args);
    match fault {
        Some(f) => cmd.env("HELI_HOST_FAULT", f),
        None => cmd.env_remove("HELI_HOST_FAULT"),
    };
    let o = cmd.output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    serde_json::from_slice(&o.stdout).unwrap()
}

/// The shard's lines, by case.
fn lines_by_case(shard_file: &Path) -> std::collections::BTreeMap<u64, String> {
    std::fs::read_to_string(shard_file)
        .unwrap()
        .lines()
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).unwrap();
            (v["case"].as_u64().unwrap(), l.to_string())
        })
        .collect()
}

#[test]
fn refly_flies_again_the_cases_a_failed_host_cut_and_only_those() {
    let dir = tempfile::tempdir().unwrap();
    // Cases alternate 0.3 s and 1 s; a host that exits at frame 500 (of
    // 1 kHz) cuts every 1 s case and none of the 0.3 s ones.
    let file = sweep_on(
        dir.path(),
        "refly",
        "jsbsim-de-10mph.toml",
        "[[axis]]\npath = \"initial.u\"\ngrid = [\"0 mph\", \"1 mph\"]\n\
         [[axis]]\npath = \"run.duration_s\"\ngrid = [0.3, 1]\n",
    );
    let out = dir.path().join("out");
    let run = |fault, refly: &[&str]| run_with_fault(&file, &out, fault, refly);
    let first = run(Some("exit@500"), &[]);
    assert_eq!(first["flown"], 4, "{first}");
    let shard_file = out.join("shard-0-of-1.jsonl");
    let before = lines_by_case(&shard_file);
    let stops: Vec<String> = before
        .values()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap()["stop"].to_string())
        .collect();
    let cut = "\"host_exited\"";
    assert_eq!(stops.iter().filter(|s| *s == cut).count(), 2, "{stops:?}");
    let logs = || std::fs::read_dir(out.join("logs")).unwrap().count();
    assert_eq!(logs(), 2, "a kept log per failing case");

    // Plain resume flies nothing; a stop no line can carry is refused.
    assert_eq!(run(None, &[])["flown"], 0);
    let o = heli(
        &["sweep", "run", "--refly", "host_exited,bogus", "--out"],
        &[&out, &file],
    );
    sweep_support::assert_fails_with(&o, 2, "--refly \"bogus\": not a stop");
    assert_eq!(lines_by_case(&shard_file), before);

    let again = run(None, &["--refly", "host_exited,timeout"]);
    assert_eq!(
        (&again["refly_cases"], &again["flown"], &again["skipped"]),
        (&2.into(), &2.into(), &2.into()),
        "{again}"
    );
    assert_eq!(again["removed_logs"], 2, "the re-flown cases' old logs");
    assert_eq!(logs(), 0);
    let after = lines_by_case(&shard_file);
    for (case, line) in &before {
        if line.contains(cut) {
            assert!(
                after[case].contains("\"stop\":\"completed\""),
                "{}",
                after[case]
            );
        } else {
            assert_eq!(&after[case], line, "case {case} was not to fly again");
        }
    }
    // As if the host had never failed.
    let fresh = dir.path().join("fresh");
    assert_eq!(
        results(&out),
        run_and_report(&file, &fresh, &["--jobs", "1"])
    );
}

#[test]
fn the_case_after_a_nan_flies_on_a_fresh_host() {
    let dir = tempfile::tempdir().unwrap();
    // Case 0's host goes NaN at its frame 100 and, as a JSBSim may, holds
    // the NaN through resets; case 1 is over before a fresh host's frame 100.
    let file = sweep_on(
        dir.path(),
        "nan",
        "jsbsim-de-10mph.toml",
        "[[axis]]\npath = \"run.duration_s\"\ngrid = [0.5, 0.05]\n",
    );
    let out = dir.path().join("out");
    run_with_fault(&file, &out, Some("nan@100"), &["--keep-logs", "none"]);
    let r: Vec<serde_json::Value> = lines_by_case(&out.join("shard-0-of-1.jsonl"))
        .values()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(r[0]["stop"], "diverged", "{}", r[0]);
    assert!(
        r[0]["message"].as_str().unwrap().contains("is not finite"),
        "{}",
        r[0]
    );
    assert_eq!(r[1]["stop"], "completed", "{}", r[1]);
}
