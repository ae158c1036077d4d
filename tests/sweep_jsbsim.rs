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
