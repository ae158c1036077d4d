//! `heli sweep` on the paper's linear plant: bad sweep files exit 2 naming
//! the field, three local shards merge into the unsharded result bit for
//! bit, and a shard killed midway completes only its missing cases.

mod sweep_support;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};
use sweep_support::{
    assert_fails_with, heli, report as results, run_in_shards, stderr, sweep_id, sweep_on, HELI,
};

/// The killed shard's cases take a tenth of a second or more each; it is
/// killed after its third line, long before this.
const KILL_WAIT: Duration = Duration::from_secs(60);

/// A sweep file on the paper's gust scenario with `body` after the header.
fn sweep(dir: &Path, name: &str, body: &str) -> PathBuf {
    sweep_on(dir, name, "paper-defc-gust-linear.toml", body)
}

/// 3 gust sizes × 4 draws, 2 s runs.
const SMALL: &str = "seed = 5\ncases = 4\n\
    [[axis]]\npath = \"disturbance.0.u\"\ngrid = [\"-1 m/s\", \"-2 m/s\", \"-3 m/s\"]\n\
    [[axis]]\npath = \"initial.u\"\nrandom = \"normal\"\nmean = \"0 mph\"\nstd = \"2 mph\"\n\
    [[axis]]\npath = \"run.duration_s\"\ngrid = [2]\n";

#[test]
fn bad_sweep_files_exit_2_naming_the_field() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        ("unknown", "[[axis]]\npath = \"trim.sped\"\ngrid = [\"4 mph\"]\n", "trim.sped"),
        ("index", "[[axis]]\npath = \"disturbance.3.u\"\ngrid = [\"1 m/s\"]\n", "disturbance.3.u"),
        ("dimension", "[[axis]]\npath = \"initial.u\"\ngrid = [\"5 deg\"]\n", "initial.u"),
        (
            "bounds",
            "seed = 1\n[[axis]]\npath = \"initial.u\"\nrandom = \"uniform\"\nlow = \"0 mph\"\nhigh = \"1 rad\"\n",
            "initial.u",
        ),
        ("empty", "[[axis]]\npath = \"initial.u\"\ngrid = []\n", "`grid` is empty"),
        (
            "empty-choice",
            "seed = 1\n[[axis]]\npath = \"initial.u\"\nrandom = \"choice\"\nvalues = []\n",
            "`values` is empty",
        ),
        ("none", "", "`axis`"),
        (
            "perturbed-linear",
            "[[axis]]\npath = \"plant.mass_scale\"\ngrid = [1.1]\n",
            "plant.mass_scale",
        ),
        (
            "criteria",
            "[[axis]]\npath = \"initial.u\"\ngrid = [\"1 mph\"]\n[criteria]\nmax_peak = { q = \"1 m/s\" }\n",
            "criteria.max_peak.q",
        ),
    ];
    // Plant perturbations outside the JSBSim host's range, refused before
    // any host starts.
    let jsbsim = [
        (
            "mass-grid",
            "[[axis]]\npath = \"plant.mass_scale\"\ngrid = [1.0, 3.0]\n",
            "`plant.mass_scale` = 3 is outside the JSBSim host's range [0.5, 2]",
        ),
        (
            "rpm-uniform",
            "seed = 1\n[[axis]]\npath = \"plant.rotor_rpm_scale\"\nrandom = \"uniform\"\nlow = 0.9\nhigh = 1.5\n",
            "`plant.rotor_rpm_scale` = 1.5 is outside",
        ),
        (
            "cg-unbounded",
            "seed = 1\n[[axis]]\npath = \"plant.cg_x_m\"\nrandom = \"normal\"\nmean = 0.0\nstd = 0.01\n",
            "`plant.cg_x_m`: a normal draw without `low` and `high` is unbounded",
        ),
        (
            "servo-choice",
            "seed = 1\n[[axis]]\npath = \"plant.servo_lag_scale\"\nrandom = \"choice\"\nvalues = [1.0, 0.1]\n",
            "`plant.servo_lag_scale` = 0.1 is outside",
        ),
        (
            "unknown-plant",
            "[[axis]]\npath = \"plant.mass\"\ngrid = [1.0]\n",
            "(the perturbations: `plant.mass_scale`",
        ),
        // This base scenario has no `[[disturbance]]` to index.
        (
            "absent-array",
            "[[axis]]\npath = \"disturbance.0.u\"\ngrid = [\"1 m/s\"]\n",
            "the base scenario has 0 `disturbance` entries, so index 0 is not one",
        ),
        (
            "integer-field",
            "[[axis]]\npath = \"noise.seed\"\ngrid = [1.5]\n",
            "`noise.seed`: scenario",
        ),
    ];
    let files = cases
        .iter()
        .map(|(name, body, needle)| (sweep(dir.path(), name, body), *name, *needle))
        .chain(jsbsim.iter().map(|(name, body, needle)| {
            let file = sweep_on(dir.path(), name, "jsbsim-de-10mph.toml", body);
            (file, *name, *needle)
        }));
    for (file, name, needle) in files {
        for args in [
            &["sweep", "plan"][..],
            &["sweep", "run", "--out", "/nonexistent/x"][..],
        ] {
            let o = heli(args, &[&file]);
            assert_eq!(o.status.code(), Some(2), "{name} {args:?}: {}", stderr(&o));
            assert!(
                stderr(&o).contains(needle),
                "{name}: {needle:?} not in {}",
                stderr(&o)
            );
            // A case's scenario is the base re-written: a position in that
            // text (a TOML error's excerpt) points at no line of any file.
            assert!(
                !stderr(&o).contains("TOML parse error"),
                "{name}: {}",
                stderr(&o)
            );
        }
    }
    // A plant field the base scenario has fails as itself: no list of the
    // perturbations, as for a plant field it lacks ("unknown-plant").
    let file = sweep(
        dir.path(),
        "plant-model",
        "[[axis]]\npath = \"plant.model\"\ngrid = [\"nope.json\"]\n",
    );
    let o = heli(&["sweep", "plan"], &[&file]);
    assert_fails_with(&o, 2, "nope.json");
    assert!(!stderr(&o).contains("the perturbations"), "{}", stderr(&o));
    let file = sweep(dir.path(), "small", SMALL);
    let out = dir.path().join("out");
    for shard in ["3/3", "0/0", "1", "a/2"] {
        let o = heli(&["sweep", "run", "--shard", shard, "--out"], &[&out, &file]);
        assert_fails_with(&o, 2, &format!("--shard {shard}"));
    }
}

#[test]
fn three_local_shards_equal_the_unsharded_run_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let file = sweep(dir.path(), "small", SMALL);
    let whole = dir.path().join("whole");
    let o = heli(
        &["sweep", "run", "--keep-logs", "none", "--out"],
        &[&whole, &file],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let sharded = dir.path().join("sharded");
    run_in_shards(&file, &sharded, 3);
    let (a, b) = (results(&whole), results(&sharded));
    assert_eq!(a.len(), 12);
    assert_eq!(a, b);
    // Logs kept in CDR (log schema 2) hold the same runs.
    let cdr = dir.path().join("cdr");
    let o = heli(
        &[
            "sweep",
            "run",
            "--keep-logs",
            "all",
            "--log-encoding",
            "cdr",
            "--out",
        ],
        &[&cdr, &file],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(results(&cdr), a);
    for entry in std::fs::read_dir(cdr.join("logs")).unwrap() {
        let run = heli::log::read_run(entry.unwrap().path()).unwrap();
        assert_eq!(run.versions.log_schema, 2);
    }
    // A shard's results in a directory of another sweep are refused.
    let other = sweep(dir.path(), "other", &SMALL.replace("seed = 5", "seed = 6"));
    let o = heli(&["sweep", "run", "--out"], &[&whole, &other]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    // The identity covers the contents of the files the scenario names:
    // once its model is edited, the sweep is another.
    let model = dir.path().join("model.json");
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR"));
    std::fs::copy(
        shipped.join("aircraft/xcell60/linear/paper-10mph.json"),
        &model,
    )
    .unwrap();
    let scenario = dir.path().join("gust.toml");
    let text =
        std::fs::read_to_string(shipped.join("scripts/scenarios/paper-defc-gust-linear.toml"))
            .unwrap()
            .replace(
                "../../aircraft/xcell60/linear/paper-10mph.json",
                "model.json",
            );
    std::fs::write(&scenario, text).unwrap();
    let shipped_sweep = std::fs::read_to_string(&file).unwrap();
    let copied = dir.path().join("copied.toml");
    let scenario_line = shipped_sweep
        .lines()
        .find(|l| l.starts_with("scenario = "))
        .unwrap();
    std::fs::write(
        &copied,
        shipped_sweep.replace(
            scenario_line,
            &format!("scenario = {:?}", scenario.display().to_string()),
        ),
    )
    .unwrap();
    let before = sweep_id(&copied);
    let copied_out = dir.path().join("copied");
    let o = heli(
        &["sweep", "run", "--keep-logs", "none", "--out"],
        &[&copied_out, &copied],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::write(&model, std::fs::read_to_string(&model).unwrap() + "\n").unwrap();
    assert_ne!(
        sweep_id(&copied),
        before,
        "an edited model is another sweep"
    );
    let o = heli(
        &["sweep", "run", "--keep-logs", "none", "--out"],
        &[&copied_out, &copied],
    );
    assert_fails_with(&o, 2, "holds the results of sweep");
    // A report that cannot be written is the machine's failure (exit 3),
    // named by its file: here each of a figure and sweep.md in turn is a
    // directory.
    let figure = std::fs::read_dir(&whole)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .find(|n| n.ends_with(".svg"))
        .expect("the report drew a figure");
    for blocked in [figure.as_str(), "sweep.md"] {
        let out = dir.path().join(format!("blocked-{blocked}"));
        std::fs::create_dir_all(out.join(blocked)).unwrap();
        let o = heli(&["sweep", "report", "--out"], &[&out, &whole]);
        let want = format!("writing {}", out.join(blocked).display());
        assert_fails_with(&o, 3, &want);
    }
}

#[test]
fn a_killed_shard_resumes_with_only_its_missing_cases() {
    let dir = tempfile::tempdir().unwrap();
    // 30 cases of 10 s at 1 kHz: 10 000 frames each.
    let file = sweep(
        dir.path(),
        "resume",
        "seed = 9\ncases = 30\n[[axis]]\npath = \"initial.u\"\nrandom = \"uniform\"\nlow = \"-5 mph\"\nhigh = \"5 mph\"\n",
    );
    let out = dir.path().join("out");
    let results_file = out.join("shard-0-of-1.jsonl");
    let lines = || {
        std::fs::read_to_string(&results_file)
            .map(|t| t.matches('\n').count())
            .unwrap_or(0)
    };
    // Every log kept: the case in flight when the shard is killed leaves
    // its log cut short, which the resumed run must delete.
    let logs = || {
        std::fs::read_dir(out.join("logs"))
            .map(|d| d.flatten().map(|e| e.path()).collect::<Vec<_>>())
            .unwrap_or_default()
    };
    let mut child = Command::new(HELI)
        .args(["sweep", "run", "--jobs", "1", "--keep-logs", "all", "--out"])
        .arg(&out)
        .arg(&file)
        .spawn()
        .unwrap();
    let started = Instant::now();
    // A case's log is made before its line: more logs than lines is a case
    // in flight.
    while lines() < 3 || logs().len() <= lines() {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the shard ended before it could be killed"
        );
        assert!(
            started.elapsed() < KILL_WAIT,
            "no third line after {KILL_WAIT:?}"
        );
        std::thread::sleep(Duration::from_millis(2));
    }
    // A second run of the running shard is refused; the first flies on.
    let o = heli(
        &["sweep", "run", "--keep-logs", "all", "--out"],
        &[&out, &file],
    );
    assert_fails_with(&o, 2, "locked by another run of this shard");
    assert!(child.try_wait().unwrap().is_none(), "the first run stopped");
    child.kill().unwrap();
    child.wait().unwrap();
    let done = lines();
    assert!(
        done < 30,
        "the shard finished before the kill ({done} lines)"
    );
    let cut = logs().len() - done;
    assert!(cut >= 1, "no log of a case in flight");
    let o = heli(
        &[
            "sweep",
            "run",
            "--jobs",
            "1",
            "--keep-logs",
            "all",
            "--json",
            "--out",
        ],
        &[&out, &file],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(summary["skipped"], done);
    assert_eq!(summary["flown"], 30 - done);
    assert_eq!(summary["removed_logs"], cut);
    // One whole log per case, each the one its line names.
    let named: std::collections::BTreeSet<PathBuf> = std::fs::read_to_string(&results_file)
        .unwrap()
        .lines()
        .map(|l| {
            let r: serde_json::Value = serde_json::from_str(l).unwrap();
            PathBuf::from(r["log"].as_str().expect("a kept log"))
        })
        .collect();
    assert_eq!(
        named,
        logs().into_iter().collect(),
        "the logs are the lines' logs"
    );
    assert_eq!(named.len(), 30);
    let resumed = results(&out);
    let cases: Vec<u64> = resumed
        .iter()
        .map(|r| r["case"].as_u64().unwrap())
        .collect();
    assert_eq!(cases, (0..30).collect::<Vec<_>>(), "each case once");
    let fresh = dir.path().join("fresh");
    let o = heli(
        &["sweep", "run", "--keep-logs", "none", "--out"],
        &[&fresh, &file],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(resumed, results(&fresh));
}

/// The sweep's id covers what each cell flies, not only the base: here a
/// grid over gain schedule files, and a point model that only the second
/// schedule names is edited.
#[test]
fn the_sweep_id_covers_the_models_of_a_schedule_an_axis_names() {
    let dir = tempfile::tempdir().unwrap();
    let root = Path::new(sweep_support::ROOT).join("aircraft/xcell60");
    for sub in ["linear", "linear-b"] {
        std::fs::create_dir(dir.path().join(sub)).unwrap();
        for speed in [4, 10, 16] {
            let name = format!("jsbsim-{speed}mph.json");
            std::fs::copy(
                root.join("linear").join(&name),
                dir.path().join(sub).join(&name),
            )
            .unwrap();
        }
    }
    let schedule = std::fs::read_to_string(root.join("schedule.json")).unwrap();
    assert!(
        schedule.contains("\"linear/"),
        "the shipped schedule's models moved"
    );
    std::fs::write(dir.path().join("a.json"), &schedule).unwrap();
    std::fs::write(
        dir.path().join("b.json"),
        schedule.replace("\"linear/", "\"linear-b/"),
    )
    .unwrap();
    std::fs::write(
        dir.path().join("base.toml"),
        "name = \"base\"\n[plant]\nkind = \"linear\"\nmodel = \"linear/jsbsim-10mph.json\"\n\
         [trim]\nspeed = \"10 mph\"\n[controller]\nkind = \"schedule\"\nfile = \"a.json\"\n\
         [run]\nrate_hz = 100\nduration_s = 0.5\n",
    )
    .unwrap();
    let file = dir.path().join("s.toml");
    std::fs::write(
        &file,
        "format = \"heli-sweep/1\"\nname = \"s\"\nscenario = \"base.toml\"\n\
         [[axis]]\npath = \"controller.file\"\ngrid = [\"a.json\", \"b.json\"]\n",
    )
    .unwrap();
    let before = sweep_id(&file);
    assert_eq!(sweep_id(&file), before, "one sweep, one id");
    let model = dir.path().join("linear-b/jsbsim-16mph.json");
    std::fs::write(&model, std::fs::read_to_string(&model).unwrap() + "\n").unwrap();
    assert_ne!(
        sweep_id(&file),
        before,
        "a point model of the second schedule was edited"
    );
}

#[test]
fn the_sweep_id_of_a_jsbsim_sweep_covers_the_host_sources() {
    let dir = tempfile::tempdir().unwrap();
    // A project root of its own (HELI_ROOT): the host and the aircraft.
    let (repo, root) = (Path::new(sweep_support::ROOT), dir.path().join("root"));
    for sub in ["scripts/plant", "aircraft/xcell60/Engines"] {
        std::fs::create_dir_all(root.join(sub)).unwrap();
        for entry in std::fs::read_dir(repo.join(sub)).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|x| x == "py" || x == "xml") {
                std::fs::copy(&path, root.join(sub).join(path.file_name().unwrap())).unwrap();
            }
        }
    }
    for file in ["scripts/jsbsim_host.py", "aircraft/xcell60/xcell60.xml"] {
        std::fs::copy(repo.join(file), root.join(file)).unwrap();
    }
    let id = |scenario: &str| {
        let file = sweep_on(
            dir.path(),
            "s",
            scenario,
            "[[axis]]\npath = \"run.duration_s\"\ngrid = [0.5, 1]\n",
        );
        sweep_support::sweep_id_under(&root, &file)
    };
    let (jsbsim, linear) = (id("jsbsim-de-10mph.toml"), id("paper-defc-linear.toml"));
    assert_eq!(id("jsbsim-de-10mph.toml"), jsbsim, "one sweep, one id");
    let trim = root.join("scripts/plant/trim.py");
    std::fs::write(&trim, std::fs::read_to_string(&trim).unwrap() + "\n").unwrap();
    assert_ne!(
        id("jsbsim-de-10mph.toml"),
        jsbsim,
        "the host's trim was edited"
    );
    assert_eq!(
        id("paper-defc-linear.toml"),
        linear,
        "a linear plant runs no host"
    );
}

/// A shard file's line (its newline included) for case `case` of the
/// sweep `sweep_id`, flown to its end and passing, with no values or
/// metrics: results written without flying, for the tests that need many.
fn passing_line(sweep_id: &str, case: u64, shard: &str) -> String {
    let line = serde_json::json!({"sweep_id": sweep_id, "case": case, "shard": shard,
        "values": {}, "stop": "completed", "message": "", "pass": true, "failures": [],
        "metrics": null, "trim": null, "log": null, "wall_s": 0.1});
    format!("{line}\n")
}

/// Ctrl-C while a shard reads its cases flies nothing and says what the
/// shard holds: its cases, and how many are already done.
#[test]
fn ctrl_c_while_a_shard_reads_its_cases_reports_what_is_done() {
    let dir = tempfile::tempdir().unwrap();
    // Enough cases that reading them takes seconds, and says so first.
    let file = sweep(
        dir.path(),
        "interrupted",
        "seed = 1\ncases = 200000\n[[axis]]\npath = \"initial.u\"\nrandom = \"uniform\"\nlow = \"-1 mph\"\nhigh = \"1 mph\"\n",
    );
    let out = dir.path().join("out");
    let interrupted_run = || {
        let mut child = Command::new(HELI)
            .args(["sweep", "run", "--json", "--out"])
            .arg(&out)
            .arg(&file)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        let mut notice = String::new();
        let mut child_stderr = std::io::BufReader::new(child.stderr.take().unwrap());
        std::io::BufRead::read_line(&mut child_stderr, &mut notice).unwrap();
        assert!(notice.contains("reading 200000 cases"), "{notice}");
        // SAFETY: kill(2) on the child's pid, which it still holds: it has
        // not been waited for.
        unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
        let o = child.wait_with_output().unwrap();
        assert_eq!(o.status.code(), Some(130));
        let summary: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(summary["interrupted"], true);
        assert_eq!(summary["flown"], 0, "the interrupt came after the read");
        assert_eq!(summary["shard_cases"], 200_000);
        summary["skipped"].clone()
    };
    assert_eq!(interrupted_run(), 0);
    // Every even case done, as lines of this sweep (its id from the
    // plan.json the first run wrote).
    let plan: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("plan.json")).unwrap()).unwrap();
    let lines: String = (0..200_000u64)
        .step_by(2)
        .map(|case| passing_line(plan["sweep_id"].as_str().unwrap(), case, "0/1"))
        .collect();
    std::fs::write(out.join("shard-0-of-1.jsonl"), lines).unwrap();
    assert_eq!(interrupted_run(), 100_000);
}

/// A merge of more shards than the process may open files at once, as
/// a Slurm array of thousands of tasks makes: the report reads every
/// record back without holding each shard file open.
#[test]
fn a_report_merges_more_shard_files_than_it_may_hold_open() {
    use std::os::unix::process::CommandExt;
    const SHARDS: u64 = 150;
    /// File descriptors the report may hold: fewer than the shards.
    const NOFILE: libc::rlim_t = 100;
    let dir = tempfile::tempdir().unwrap();
    let results = dir.path().join("results");
    std::fs::create_dir(&results).unwrap();
    let plan = serde_json::json!({"format": "heli-sweep-results/1", "sweep_id": "s",
        "name": "many", "sweep_file": "many.toml", "cases": SHARDS, "axes": [],
        "criteria": null});
    std::fs::write(results.join("plan.json"), plan.to_string()).unwrap();
    for case in 0..SHARDS {
        std::fs::write(
            results.join(format!("shard-{case}-of-{SHARDS}.jsonl")),
            passing_line("s", case, &format!("{case}/{SHARDS}")),
        )
        .unwrap();
    }
    let out = dir.path().join("report");
    let mut report = Command::new(HELI);
    report
        .args(["sweep", "report", "--out"])
        .arg(&out)
        .arg(&results);
    // SAFETY: setrlimit(2) only, in the child between fork and exec.
    unsafe {
        report.pre_exec(|| {
            let limit = libc::rlimit {
                rlim_cur: NOFILE,
                rlim_max: NOFILE,
            };
            if libc::setrlimit(libc::RLIMIT_NOFILE, &limit) == 0 {
                Ok(())
            } else {
                Err(std::io::Error::last_os_error())
            }
        });
    }
    let o = report.output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let merged = sweep_support::comparable(&out.join("sweep.json"));
    let cases: Vec<u64> = merged.iter().map(|r| r["case"].as_u64().unwrap()).collect();
    assert_eq!(cases, (0..SHARDS).collect::<Vec<_>>());
}
