//! A sweep on a real single-node Slurm cluster started by this test:
//! `scripts/slurm/submit` runs a 4-shard job array and the merge job, and
//! the merged result equals a local unsharded run, case by case.
//!
//! Debian's `slurm-wlm` and `munge` are installed with apt-get when missing
//! (as root: CI runs on a clean machine as root); where they cannot be,
//! the test fails with the reason. munged, slurmctld and slurmd run under a
//! private key, socket and config in a temporary directory, on free ports,
//! and are stopped by their pids when the test ends, whether it passes or
//! not (the `Cluster` guard's drop). The sweep is a few short cases on the
//! JSBSim plant (each array task starts its own hosts), where a case's
//! result could depend on what its host flew before: it must not.

mod sweep_support;

use std::net::TcpListener;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use sweep_support::{comparable as results, sweep_on, HELI, ROOT};
/// Daemon binaries the test needs, with the Debian package that has each.
const NEEDED: [(&str, &str); 6] = [
    ("munged", "munge"),
    ("slurmctld", "slurmctld"),
    ("slurmd", "slurmd"),
    ("sbatch", "slurm-client"),
    ("squeue", "slurm-client"),
    ("sinfo", "slurm-client"),
];
/// slurmctld and slurmd came up in about 3 s in a trial on this kind of
/// machine; a loaded CI machine gets ten times that.
const NODE_UP_TIMEOUT: Duration = Duration::from_secs(30);
/// Four array tasks of two 1 s JSBSim runs each (a host start, two trims,
/// a DE design), then the merge: tens of seconds on two cores, plus
/// Slurm's scheduling passes.
const JOBS_TIMEOUT: Duration = Duration::from_secs(300);
/// How long a daemon gets to exit after SIGTERM before SIGKILL.
const STOP_TIMEOUT: Duration = Duration::from_secs(10);

fn find(program: &str) -> Option<PathBuf> {
    let path = std::env::var("PATH").unwrap_or_default();
    let found = path
        .split(':')
        .chain(["/usr/sbin", "/usr/bin", "/sbin"])
        .map(|d| Path::new(d).join(program))
        .find(|p| p.is_file());
    found
}

fn run(cmd: &mut Command) -> Output {
    cmd.output()
        .unwrap_or_else(|e| panic!("cannot run {cmd:?}: {e}"))
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Installs slurm-wlm and munge when a binary is missing; panics with the
/// reason when that cannot be done.
fn ensure_packages() -> Vec<PathBuf> {
    let missing: Vec<&str> = NEEDED
        .iter()
        .filter(|(p, _)| find(p).is_none())
        .map(|(p, _)| *p)
        .collect();
    if !missing.is_empty() {
        // SAFETY: geteuid has no preconditions.
        let euid = unsafe { libc::geteuid() };
        assert_eq!(
            euid, 0,
            "Slurm test: {missing:?} missing and not root, so Debian's slurm-wlm and munge cannot be installed"
        );
        for args in [
            &["update", "-q"][..],
            &[
                "install",
                "-y",
                "-q",
                "--no-install-recommends",
                "slurm-wlm",
                "munge",
            ][..],
        ] {
            let o = run(Command::new("apt-get")
                .args(args)
                .env("DEBIAN_FRONTEND", "noninteractive"));
            assert!(
                o.status.success(),
                "Slurm test: apt-get {args:?} failed ({}), so slurm-wlm and munge cannot be installed:\n{}",
                o.status,
                text(&o)
            );
        }
    }
    NEEDED
        .iter()
        .map(|(p, package)| {
            find(p).unwrap_or_else(|| {
                panic!("Slurm test: {p} still missing after installing (package {package})")
            })
        })
        .collect()
}

fn free_port() -> u16 {
    TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .expect("a free local port")
}

/// The daemons started; dropped, it stops each by its pid.
struct Cluster {
    dir: PathBuf,
    conf: PathBuf,
    pid_files: Vec<PathBuf>,
}

impl Cluster {
    fn start(dir: &Path) -> Cluster {
        let host = String::from_utf8(run(Command::new("hostname").arg("-s")).stdout)
            .expect("hostname is UTF-8")
            .trim()
            .to_string();
        let munge = dir.join("munge");
        for d in ["munge", "state", "spool", "log"] {
            std::fs::create_dir_all(dir.join(d)).unwrap();
        }
        let mut cluster = Cluster {
            dir: dir.to_path_buf(),
            conf: dir.join("slurm.conf"),
            pid_files: vec![],
        };
        // munged wants a private key: 1024 random bytes, mode 0400.
        let key = munge.join("munge.key");
        let mut bytes = vec![0u8; 1024];
        std::io::Read::read_exact(
            &mut std::fs::File::open("/dev/urandom").unwrap(),
            &mut bytes,
        )
        .unwrap();
        std::fs::write(&key, &bytes).unwrap();
        std::fs::set_permissions(&key, std::os::unix::fs::PermissionsExt::from_mode(0o400))
            .unwrap();
        let socket = munge.join("munge.sock");
        let munged_pid = munge.join("munged.pid");
        cluster.pid_files.push(munged_pid.clone());
        let o = run(Command::new(find("munged").unwrap())
            .arg("--force")
            .arg(format!("--socket={}", socket.display()))
            .arg(format!("--key-file={}", key.display()))
            .arg(format!("--log-file={}", munge.join("munged.log").display()))
            .arg(format!("--pid-file={}", munged_pid.display()))
            .arg(format!(
                "--seed-file={}",
                munge.join("munged.seed").display()
            )));
        assert!(o.status.success(), "munged failed to start: {}", text(&o));
        let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
        let d = dir.display();
        let conf = format!(
            "ClusterName=heli-test\nSlurmctldHost={host}\nAuthType=auth/munge\n\
             AuthInfo=socket={socket}\nCredType=cred/munge\nProctrackType=proctrack/linuxproc\n\
             TaskPlugin=task/none\nSelectType=select/cons_tres\nSelectTypeParameters=CR_Core\n\
             SlurmUser=root\nSlurmdUser=root\nReturnToService=2\nMpiDefault=none\n\
             SchedulerType=sched/backfill\nJobCompType=jobcomp/none\n\
             AccountingStorageType=accounting_storage/none\n\
             StateSaveLocation={d}/state\nSlurmdSpoolDir={d}/spool\n\
             SlurmctldPidFile={d}/slurmctld.pid\nSlurmdPidFile={d}/slurmd.pid\n\
             SlurmctldLogFile={d}/log/slurmctld.log\nSlurmdLogFile={d}/log/slurmd.log\n\
             SlurmctldPort={}\nSlurmdPort={}\n\
             NodeName={host} CPUs={cpus} RealMemory=1000 State=UNKNOWN\n\
             PartitionName=heli Nodes={host} Default=YES MaxTime=INFINITE State=UP\n",
            free_port(),
            free_port(),
            socket = socket.display(),
        );
        std::fs::write(&cluster.conf, conf).unwrap();
        for daemon in ["slurmctld", "slurmd"] {
            cluster.pid_files.push(dir.join(format!("{daemon}.pid")));
            let o = run(Command::new(find(daemon).unwrap())
                .arg("-f")
                .arg(&cluster.conf)
                .env("SLURM_CONF", &cluster.conf));
            assert!(
                o.status.success(),
                "{daemon} failed to start: {}\n{}",
                text(&o),
                cluster.logs()
            );
        }
        let started = Instant::now();
        loop {
            let o = cluster.client("sinfo").args(["-h", "-o", "%t"]).output();
            let state = o.map(|o| text(&o)).unwrap_or_default();
            if state.trim() == "idle" {
                break;
            }
            assert!(
                started.elapsed() < NODE_UP_TIMEOUT,
                "the Slurm node is not idle after {NODE_UP_TIMEOUT:?} (sinfo: {state:?})\n{}",
                cluster.logs()
            );
            std::thread::sleep(Duration::from_millis(300));
        }
        cluster
    }

    fn client(&self, program: &str) -> Command {
        let mut c = Command::new(find(program).unwrap_or_else(|| program.into()));
        c.env("SLURM_CONF", &self.conf);
        c
    }

    fn logs(&self) -> String {
        ["log/slurmctld.log", "log/slurmd.log", "munge/munged.log"]
            .iter()
            .map(|f| {
                let t = std::fs::read_to_string(self.dir.join(f)).unwrap_or_default();
                let tail: Vec<&str> = t.lines().rev().take(15).collect();
                format!(
                    "--- {f} (last lines)\n{}",
                    tail.into_iter().rev().collect::<Vec<_>>().join("\n")
                )
            })
            .collect::<Vec<_>>()
            .join("\n")
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        // Daemons in reverse order of start: slurmd, slurmctld, munged.
        for pid_file in self.pid_files.iter().rev() {
            let Some(pid) = std::fs::read_to_string(pid_file)
                .ok()
                .and_then(|t| t.trim().parse::<libc::pid_t>().ok())
            else {
                continue;
            };
            // SAFETY: signalling a pid we started; a gone process is ESRCH.
            unsafe { libc::kill(pid, libc::SIGTERM) };
            let started = Instant::now();
            // SAFETY: signal 0 only checks that the pid exists.
            while unsafe { libc::kill(pid, 0) } == 0 && started.elapsed() < STOP_TIMEOUT {
                std::thread::sleep(Duration::from_millis(100));
            }
            if unsafe { libc::kill(pid, 0) } == 0 {
                // SAFETY: as above.
                unsafe { libc::kill(pid, libc::SIGKILL) };
            }
        }
    }
}

/// A sweep of 8 cases on the JSBSim plant (the shipped 10 mph DE
/// scenario): 2 trim speeds × 4 draws of the initial offset and the mass,
/// 1 s each.
fn write_sweep(dir: &Path) -> PathBuf {
    sweep_on(
        dir,
        "slurm-test",
        "jsbsim-de-10mph.toml",
        "seed = 11\ncases = 4\n\
         [[axis]]\npath = \"trim.speed\"\ngrid = [\"4 mph\", \"10 mph\"]\n\
         [[axis]]\npath = \"initial.u\"\nrandom = \"uniform\"\nlow = \"-5 mph\"\nhigh = \"5 mph\"\n\
         [[axis]]\npath = \"plant.mass_scale\"\nrandom = \"uniform\"\nlow = 0.9\nhigh = 1.1\n\
         [[axis]]\npath = \"run.duration_s\"\ngrid = [1]\n\
         [criteria]\nstops = [\"completed\", \"diverged\"]\n",
    )
}

#[test]
fn four_slurm_shards_merge_into_the_local_unsharded_result() {
    ensure_packages();
    let tmp = tempfile::tempdir().unwrap();
    let cluster = Cluster::start(&tmp.path().join("slurm"));
    let sweep = write_sweep(tmp.path());
    let out = tmp.path().join("slurm-out");
    let o = run(cluster
        .client("bash")
        .arg(Path::new(ROOT).join("scripts/slurm/submit"))
        .arg(&sweep)
        .arg(&out)
        .arg("4")
        // Options after `--` reach every task's `heli sweep run`.
        .args(["--", "--keep-logs", "all"])
        .env("HELI", HELI));
    assert!(o.status.success(), "submit failed: {}", text(&o));
    let ids: Vec<String> = String::from_utf8_lossy(&o.stdout)
        .lines()
        .filter_map(|l| l.split_whitespace().nth(1).map(str::to_string))
        .collect();
    assert_eq!(ids.len(), 2, "submit printed {:?}", text(&o));
    let started = Instant::now();
    loop {
        let q = run(cluster
            .client("squeue")
            .args(["-h", "-o", "%i %T %r", "-j", &ids.join(",")]));
        let queued = text(&q);
        if queued.trim().is_empty() {
            break;
        }
        assert!(
            started.elapsed() < JOBS_TIMEOUT,
            "jobs still queued after {JOBS_TIMEOUT:?}:\n{queued}\n{}",
            cluster.logs()
        );
        std::thread::sleep(Duration::from_millis(500));
    }
    for i in 0..4 {
        assert!(
            out.join(format!("shard-{i}-of-4.jsonl")).is_file(),
            "shard {i} wrote no results"
        );
    }
    let merged = out.join("sweep.json");
    assert!(
        merged.is_file(),
        "the merge job wrote no sweep.json; its output: {:?}",
        std::fs::read_dir(out.join("slurm"))
            .map(|d| d
                .filter_map(|e| e.ok())
                .map(|e| std::fs::read_to_string(e.path()).unwrap_or_default())
                .collect::<Vec<_>>())
            .unwrap_or_default()
    );
    drop(cluster);

    let local = tmp.path().join("local");
    let o = run(Command::new(HELI)
        .args(["sweep", "run"])
        .arg(&sweep)
        .arg("--out")
        .arg(&local)
        .args(["--keep-logs", "none"]));
    assert!(o.status.success(), "local run failed: {}", text(&o));
    let o = run(Command::new(HELI).args(["sweep", "report"]).arg(&local));
    assert_eq!(o.status.code(), Some(0), "local report: {}", text(&o));
    let (sharded, unsharded) = (results(&merged), results(&local.join("sweep.json")));
    assert_eq!(unsharded.len(), 8);
    for u in &unsharded {
        assert!(
            matches!(u["stop"].as_str(), Some("completed" | "diverged")),
            "case {} did not fly: {u}",
            u["case"]
        );
    }
    assert_eq!(sharded.len(), unsharded.len());
    for (s, u) in sharded.iter().zip(&unsharded) {
        assert_eq!(
            s, u,
            "case {} differs between Slurm shards and the local run",
            u["case"]
        );
    }
    // `-- --keep-logs all` reached the tasks: every case kept its log.
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&merged).unwrap()).unwrap();
    for r in report["results"].as_array().unwrap() {
        let log = r["log"]
            .as_str()
            .unwrap_or_else(|| panic!("no log kept: {r}"));
        assert!(Path::new(log).is_file(), "case {}: no {log}", r["case"]);
    }
}
