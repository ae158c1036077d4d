//! Adversarial inputs by class, through the `heli` binary (issue 14): every
//! command answers within [`ANSWER_LIMIT`] with the exit code the README's
//! table gives the class (`src/cli/exit.rs`). Each test prints how many
//! inputs it tried.
//!
//! Classes: input files that are not regular files or are over the size
//! cap; models with bad or repeated signal names or over the size caps;
//! gains files with permuted or mismatched names; run logs with frames
//! missing or repeated; a full disk, a disk already full and a log
//! directory removed mid-run; an interrupted run.

mod replay_support;
mod tmpfs_support;

use heli::log::{LogFrame, RunLogWriter, StopKind};
use replay_support::{paper_model_path, small_header, write_linear_run};
use serde_json::{json, Value};
use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};
use tmpfs_support::Tmpfs;

/// Every command answers within this on every input here (issue 14's
/// figure).
const ANSWER_LIMIT: Duration = Duration::from_secs(10);

/// The text input size cap (`heli::input::TEXT_CAP_BYTES`).
const CAP: u64 = heli::input::TEXT_CAP_BYTES;

struct Answer {
    code: i32,
    stdout: String,
    stderr: String,
}

/// Waits for `child` up to [`ANSWER_LIMIT`]; kills it (by pid) and fails
/// the test when it does not answer.
fn answer(mut child: Child, what: &str) -> Answer {
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let out = child.wait_with_output().unwrap();
            return Answer {
                code: status.code().unwrap_or(-1),
                stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
                stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
            };
        }
        if start.elapsed() > ANSWER_LIMIT {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{what}: no answer within {ANSWER_LIMIT:?}");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn spawn<S: AsRef<OsStr>>(args: &[S]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_heli"))
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("heli starts")
}

fn heli<S: AsRef<OsStr> + std::fmt::Debug>(args: &[S]) -> Answer {
    answer(spawn(args), &format!("heli {args:?}"))
}

fn expect_code(args: &[String], code: i32) -> Answer {
    let a = heli(args);
    assert_eq!(
        a.code, code,
        "heli {args:?}: expected exit {code}\nstdout: {}\nstderr: {}",
        a.stdout, a.stderr
    );
    a
}

fn s(p: &Path) -> String {
    p.to_str().unwrap().to_string()
}

const DEFC_K: &str = "-0.16 -0.02 -0.36 -0.5 -0.11; 0.2 0.01 0.52 1.34 0.67";

fn paper_model() -> Value {
    serde_json::from_str(&std::fs::read_to_string(paper_model_path()).unwrap()).unwrap()
}

/// A linear-plant scenario on `model` with `controller` (a TOML table
/// body), flown for `duration_s`.
fn linear_scenario(model: &Path, controller: &str, duration_s: f64) -> String {
    format!(
        "name = \"fuzz\"\n[plant]\nkind = \"linear\"\nmodel = \"{}\"\n[trim]\nspeed = \"10 mph\"\n\
         [controller]\n{controller}\n[initial]\nu = \"5 mph\"\nw = \"5 mph\"\n[run]\nrate_hz = 1000\n\
         duration_s = {duration_s}\n",
        model.display()
    )
}

fn mkfifo(path: &Path) {
    let c = std::ffi::CString::new(path.to_str().unwrap()).unwrap();
    // SAFETY: a valid NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0, "mkfifo");
}

#[test]
fn every_input_path_refuses_devices_fifos_directories_and_oversized_files() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("fifo");
    mkfifo(&fifo);
    let big = dir.path().join("big.json");
    std::fs::write(&big, vec![b' '; CAP as usize + 1]).unwrap();
    let link = dir.path().join("zero-link");
    std::os::unix::fs::symlink("/dev/zero", &link).unwrap();
    let log = dir.path().join("run.mcap");
    write_linear_run(&log, 200);
    let paper = s(&paper_model_path());
    let bad: Vec<PathBuf> = vec![
        "/dev/zero".into(),
        "/dev/urandom".into(),
        fifo,
        dir.path().to_path_buf(),
        big.clone(),
        link,
    ];
    let out = s(&dir.path().join("plot.png"));
    let mut inputs = 0;
    for b in &bad {
        let b = s(b);
        let mut text_inputs: Vec<Vec<String>> = vec![
            vec!["run".into(), b.clone(), "--log-dir".into(), out.clone()],
            vec![
                "analyze".into(),
                "--model".into(),
                b.clone(),
                "--k".into(),
                DEFC_K.into(),
            ],
            vec![
                "analyze".into(),
                "--model".into(),
                paper.clone(),
                "--gains".into(),
                b.clone(),
            ],
            vec![
                "design".into(),
                "--model".into(),
                b.clone(),
                "--gens".into(),
                "1".into(),
            ],
            vec!["replay".into(), s(&log), "--model".into(), b.clone()],
        ];
        let log_inputs: Vec<Vec<String>> = vec![
            vec!["replay".into(), b.clone()],
            vec!["plot".into(), b.clone(), "--out".into(), out.clone()],
        ];
        // And as a path inside a scenario: said as what it is, not as a
        // missing file.
        let inner = dir.path().join("inner.toml");
        std::fs::write(
            &inner,
            linear_scenario(Path::new(&b), "kind = \"paper\"\nname = \"DEFC\"", 0.1),
        )
        .unwrap();
        text_inputs.push(vec![
            "run".into(),
            s(&inner),
            "--log-dir".into(),
            out.clone(),
        ]);
        for args in &text_inputs {
            inputs += 1;
            let a = expect_code(args, 2);
            assert!(
                a.stderr.contains("not a regular file") || a.stderr.contains("byte limit"),
                "{args:?}: {}",
                a.stderr
            );
        }
        // A log is not capped in size, only checked to be a regular file
        // (an oversized non-MCAP file is "not an MCAP file").
        for args in &log_inputs {
            inputs += 1;
            expect_code(args, 2);
        }
    }
    println!(
        "{inputs} invocations on {} bad input paths answered with exit 2",
        bad.len()
    );
}

/// Mutations of the paper model that are bad input, each with a word of
/// the error it must give.
fn bad_models() -> Vec<(String, Value, &'static str)> {
    let base = paper_model();
    let mut out = Vec::new();
    for list in ["states", "inputs"] {
        let n = base[list].as_array().unwrap().len();
        for i in 0..n {
            for j in 0..n {
                if i != j {
                    let mut m = base.clone();
                    m[list][j]["name"] = base[list][i]["name"].clone();
                    out.push((format!("{list}[{j}] repeats [{i}]"), m, "repeats"));
                }
            }
            for bad in [
                "",
                " ",
                "w w",
                "1w",
                "é",
                "a-b",
                "k",
                "t_s",
                "a\u{1b}[2J",
                "x.y",
            ] {
                let mut m = base.clone();
                m[list][i]["name"] = json!(bad);
                out.push((format!("{list}[{i}] = {bad:?}"), m, "name"));
            }
            let mut m = base.clone();
            m[list][i]["name"] = json!("w".repeat(300));
            out.push((format!("{list}[{i}] 300 bytes"), m, "64 bytes"));
        }
    }
    for len in [129, 300, 10_000] {
        let mut m = base.clone();
        m["name"] = json!("n".repeat(len));
        out.push((format!("model name of {len} bytes"), m, "128 bytes"));
    }
    for n in [65, 300] {
        let mut m = base.clone();
        m["states"] = json!((0..n)
            .map(|i| json!({"name": format!("x{i}"), "unit": "m/s"}))
            .collect::<Vec<_>>());
        m["a"] = json!((0..n)
            .map(|i| (0..n)
                .map(|j| if i == j { -1.0 } else { 0.0 })
                .collect::<Vec<f64>>())
            .collect::<Vec<_>>());
        m["b"] = json!((0..n).map(|_| vec![1.0, 0.0]).collect::<Vec<_>>());
        m.as_object_mut().unwrap().remove("trim");
        out.push((format!("{n} states"), m, "more than the 64"));
    }
    out
}

#[test]
fn bad_model_names_and_sizes_are_bad_input_for_every_command() {
    let dir = tempfile::tempdir().unwrap();
    let logs = s(&dir.path().join("logs"));
    let mut inputs = 0;
    let models = bad_models();
    for (i, (what, model, word)) in models.iter().enumerate() {
        let path = dir.path().join(format!("m{i}.json"));
        std::fs::write(&path, model.to_string()).unwrap();
        let scenario = dir.path().join(format!("s{i}.toml"));
        std::fs::write(
            &scenario,
            linear_scenario(&path, "kind = \"paper\"\nname = \"DEFC\"", 0.1),
        )
        .unwrap();
        let n = model["states"].as_array().unwrap().len();
        let k = vec![vec!["0.1"; n].join(" "); 2].join("; ");
        for args in [
            vec![
                "analyze".into(),
                "--model".into(),
                s(&path),
                "--k".into(),
                k,
            ],
            vec![
                "design".into(),
                "--model".into(),
                s(&path),
                "--gens".into(),
                "1".into(),
                "--np".into(),
                "4".into(),
            ],
            vec!["run".into(), s(&scenario), "--log-dir".into(), logs.clone()],
        ] {
            inputs += 1;
            let a = expect_code(&args, 2);
            assert!(a.stderr.contains(word), "{what}: {args:?}: {}", a.stderr);
            // Long names are cut in messages (src/shown.rs).
            assert!(
                a.stderr.len() < 2000,
                "{what}: {} bytes of error",
                a.stderr.len()
            );
        }
    }
    println!(
        "{inputs} invocations on {} bad models answered with exit 2",
        models.len()
    );
}

/// A small deterministic generator (a 64-bit LCG, Knuth's MMIX constants),
/// so the permutations tried are the same every run.
struct Lcg(u64);

impl Lcg {
    fn below(&mut self, n: usize) -> usize {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 33) % n as u64) as usize
    }

    fn permutation(&mut self, n: usize) -> Vec<usize> {
        let mut p: Vec<usize> = (0..n).collect();
        for i in (1..n).rev() {
            p.swap(i, self.below(i + 1));
        }
        p
    }
}

const STATES: [&str; 5] = ["u", "w", "q", "theta", "a1"];
const INPUTS: [&str; 2] = ["delta_coll", "delta_lon"];
/// The paper's DEFC gains file (Table III) with its states permuted by
/// `ps` and inputs by `pi` (k permuted alike).
fn permuted_gains(ps: &[usize], pi: &[usize]) -> Value {
    let defc = heli::sim::scenario::PaperGains::Defc.k();
    json!({
        "format": "heli-gains/1",
        "name": "DEFC",
        "states": ps.iter().map(|&j| STATES[j]).collect::<Vec<_>>(),
        "inputs": pi.iter().map(|&i| INPUTS[i]).collect::<Vec<_>>(),
        "k": pi.iter().map(|&i| ps.iter().map(|&j| defc[(i, j)]).collect::<Vec<_>>()).collect::<Vec<_>>(),
    })
}

#[test]
fn gains_bind_by_name_in_analyze_and_run_alike() {
    let dir = tempfile::tempdir().unwrap();
    let paper = paper_model_path();
    let logs = s(&dir.path().join("logs"));
    let analyze = |gains: &Path| {
        let a = expect_code(
            &[
                "analyze".into(),
                "--model".into(),
                s(&paper),
                "--gains".into(),
                s(gains),
                "--json".into(),
            ],
            0,
        );
        let v: Value = serde_json::from_str(&a.stdout).unwrap();
        let c = v["controllers"][0].clone();
        (c["rc"].clone(), c["in_region"].clone(), c["poles"].clone())
    };
    let fly = |gains: &Path, tag: &str| {
        let scenario = dir.path().join(format!("{tag}.toml"));
        let controller = format!("kind = \"gains\"\nfile = \"{}\"", gains.display());
        std::fs::write(&scenario, linear_scenario(&paper, &controller, 0.5)).unwrap();
        let a = expect_code(
            &[
                "run".into(),
                s(&scenario),
                "--log-dir".into(),
                logs.clone(),
                "--json".into(),
            ],
            0,
        );
        let v: Value = serde_json::from_str(&a.stdout).unwrap();
        // Metrics are listed in the controller's state order: by name.
        let mut peaks: Vec<(String, f64)> = v["runs"][0]["metrics"]["states"]
            .as_array()
            .unwrap()
            .iter()
            .map(|st| {
                (
                    st["state"].as_str().unwrap().to_string(),
                    st["peak_abs"].as_f64().unwrap(),
                )
            })
            .collect();
        peaks.sort_by(|a, b| a.0.cmp(&b.0));
        peaks
    };
    // The law sums K x in the file's state order: a permutation changes the
    // rounding only.
    let same_flight = |a: &[(String, f64)], b: &[(String, f64)]| {
        a.len() == b.len()
            && a.iter()
                .zip(b)
                .all(|((n, x), (m, y))| n == m && (x - y).abs() <= 1e-9 * x.abs().max(1e-12))
    };
    let write = |v: &Value, tag: &str| {
        let p = dir.path().join(format!("{tag}.json"));
        std::fs::write(&p, v.to_string()).unwrap();
        p
    };
    let identity = write(&permuted_gains(&[0, 1, 2, 3, 4], &[0, 1]), "identity");
    let reference = analyze(&identity);
    let flown = fly(&identity, "identity");
    let mut rng = Lcg(14);
    let mut inputs = 0;
    for t in 0..40 {
        let (ps, pi) = (rng.permutation(5), rng.permutation(2));
        let g = write(&permuted_gains(&ps, &pi), &format!("p{t}"));
        inputs += 1;
        assert_eq!(analyze(&g), reference, "permutation {ps:?} {pi:?}");
        if t < 4 {
            inputs += 1;
            let f = fly(&g, &format!("p{t}"));
            assert!(
                same_flight(&f, &flown),
                "flown with {ps:?} {pi:?}: {f:?} vs {flown:?}"
            );
        }
    }
    // A state the file leaves out gets no feedback, as in a run: the same
    // as a zero column.
    for j in 0..5 {
        let mut dropped = permuted_gains(&[0, 1, 2, 3, 4], &[0, 1]);
        let mut zeroed = dropped.clone();
        dropped["states"].as_array_mut().unwrap().remove(j);
        for (row, zrow) in dropped["k"]
            .as_array_mut()
            .unwrap()
            .iter_mut()
            .zip(zeroed["k"].as_array_mut().unwrap())
        {
            row.as_array_mut().unwrap().remove(j);
            zrow[j] = json!(0.0);
        }
        inputs += 2;
        assert_eq!(
            analyze(&write(&dropped, "dropped")),
            analyze(&write(&zeroed, "zeroed")),
            "state {j} left out"
        );
    }
    // Names the model does not have, or repeated, are refused by both.
    let mut mismatched = Vec::new();
    for j in 0..5 {
        let mut g = permuted_gains(&[0, 1, 2, 3, 4], &[0, 1]);
        g["states"][j] = json!("v");
        mismatched.push(g.clone());
        g["states"][j] = g["states"][(j + 1) % 5].clone();
        mismatched.push(g);
    }
    for i in 0..2 {
        let mut g = permuted_gains(&[0, 1, 2, 3, 4], &[0, 1]);
        g["inputs"][i] = json!("delta_ped");
        mismatched.push(g);
    }
    for (t, g) in mismatched.iter().enumerate() {
        let p = write(g, &format!("bad{t}"));
        inputs += 1;
        expect_code(
            &[
                "analyze".into(),
                "--model".into(),
                s(&paper),
                "--gains".into(),
                s(&p),
            ],
            2,
        );
        let scenario = dir.path().join(format!("bad{t}.toml"));
        let controller = format!("kind = \"gains\"\nfile = \"{}\"", p.display());
        std::fs::write(&scenario, linear_scenario(&paper, &controller, 0.1)).unwrap();
        inputs += 1;
        expect_code(
            &["run".into(), s(&scenario), "--log-dir".into(), logs.clone()],
            2,
        );
    }
    println!("{inputs} gains files tried: permutations bind alike, mismatches exit 2");
}

/// Writes a log whose frames are `ks` in that order.
fn log_with_frames(path: &Path, ks: &[u64]) {
    let header = small_header(&["u_mps"], 0.001, ks.len() as f64 * 0.001);
    let mut w = RunLogWriter::create(path, &header).unwrap();
    for &k in ks {
        let x = [0.01 * k as f64];
        w.frame(&LogFrame {
            k,
            t_s: k as f64 * 0.001,
            plant_state: &x,
            commands: &[0.0],
            saturated: &[false],
            airspeed_mps: 4.4704,
            x_err: &x,
            u_cmd: &[0.0],
            u_trim: &[0.0],
            gains: &[0.0],
            prediction: &x,
            closed_loop: &x,
            measured: &x,
            pose: None,
        })
        .unwrap();
    }
    w.finish(StopKind::Completed, "hand-made").unwrap();
}

#[test]
fn replay_and_plot_report_missing_and_repeated_frames_with_the_first_bad_one() {
    let dir = tempfile::tempdir().unwrap();
    let n = 500u64;
    let all: Vec<u64> = (0..n).collect();
    let mut cases: Vec<(String, Vec<u64>, u64)> = vec![
        ("every other frame".into(), (0..n).step_by(2).collect(), 1),
        ("first frame missing".into(), (1..n).collect(), 0),
        (
            "all frames twice".into(),
            all.iter().flat_map(|&k| [k, k]).collect(),
            1,
        ),
    ];
    let mut rng = Lcg(9);
    for t in 0..20 {
        let at = 1 + rng.below(n as usize - 2) as u64;
        let mut gap = all.clone();
        gap.remove(at as usize);
        cases.push((format!("frame {at} missing ({t})"), gap, at));
        let mut rep = all.clone();
        rep.insert(at as usize, at - 1);
        cases.push((format!("frame {} repeated ({t})", at - 1), rep, at));
        let mut swapped = all.clone();
        swapped.swap(at as usize - 1, at as usize);
        cases.push((
            format!("frames {} and {at} swapped ({t})", at - 1),
            swapped,
            at - 1,
        ));
    }
    let plots = s(&dir.path().join("plot.png"));
    let mut inputs = 0;
    for (i, (what, ks, first_bad)) in cases.iter().enumerate() {
        let log = dir.path().join(format!("l{i}.mcap"));
        log_with_frames(&log, ks);
        for args in [
            vec!["replay".to_string(), s(&log)],
            vec!["plot".to_string(), s(&log), "--out".into(), plots.clone()],
        ] {
            inputs += 1;
            let a = expect_code(&args, 2);
            assert!(
                a.stderr.contains(&format!("frame k = {first_bad} was due")),
                "{what}: {args:?}: {}",
                a.stderr
            );
        }
    }
    let good = dir.path().join("good.mcap");
    log_with_frames(&good, &all);
    expect_code(&["replay".to_string(), s(&good)], 0);
    println!(
        "{inputs} replays and plots of {} damaged logs answered exit 2",
        cases.len()
    );
}

/// The `.mcap` files in `dir` and its run directories (`dir/<stamp>-<what>/`).
fn mcap_files(dir: &Path) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut found = Vec::new();
    for path in entries.filter_map(|e| e.ok().map(|e| e.path())) {
        if path.is_symlink() {
            continue; // `latest` points at a run directory already walked
        } else if path.is_dir() {
            found.extend(mcap_files(&path));
        } else if path.extension() == Some(OsStr::new("mcap")) {
            found.push(path);
        }
    }
    found
}

#[test]
fn a_full_disk_stops_the_run_with_no_space_left_and_a_readable_log() {
    let disk = Tmpfs::mount("2m");
    let logs = disk.path().join("logs");
    let scenario = disk.path().join("long.toml");
    // 60 s at 1 kHz: about 35 MB of zstd log, far past the 2 MiB disk.
    std::fs::write(
        &scenario,
        linear_scenario(
            &paper_model_path(),
            "kind = \"paper\"\nname = \"DEFC\"",
            60.0,
        ),
    )
    .unwrap();
    let a = expect_code(
        &[
            "run".into(),
            s(&scenario),
            "--log-dir".into(),
            s(&logs),
            "--json".into(),
        ],
        3,
    );
    assert!(
        a.stdout
            .contains(&format!("no space left on {}", logs.display())),
        "{}\n{}",
        a.stdout,
        a.stderr
    );
    let report: Value = serde_json::from_str(&a.stdout).expect("--json prints JSON");
    let flown = first_key(&report, "frames")
        .and_then(Value::as_u64)
        .expect("the report counts the frames flown");
    let written = mcap_files(&logs);
    assert_eq!(written.len(), 1, "{written:?}");
    let run = heli::log::read_run(&written[0]).expect("the log reads");
    assert!(!run.truncated, "the log is finished: {:?}", run.truncation);
    let stop = run.stop_event().expect("the log ends with its stop event");
    assert_eq!(stop.data["reason"], "error");
    assert!(
        stop.message.contains("no space left on"),
        "{}",
        stop.message
    );
    let lost = flown - run.plant.len() as u64;
    let bound = one_chunk_of_frames(&written[0], run.plant.len());
    assert!(
        lost <= bound,
        "{flown} frames flown, {} in the log: {lost} lost, more than one chunk ({bound})",
        run.plant.len()
    );
    let r = expect_code(&["replay".to_string(), s(&written[0])], 0);
    assert!(r.stdout.contains("no space left on"), "{}", r.stdout);
    println!(
        "full disk: {flown} frames flown, {} in the finished log, {lost} lost (one chunk: {bound})",
        run.plant.len()
    );
    // The disk already full: no empty `.mcap` is left behind.
    std::fs::remove_file(&written[0]).unwrap();
    let filler = disk.path().join("filler");
    let mut f = std::fs::File::create(&filler).unwrap();
    let block = vec![0u8; 64 * 1024];
    while std::io::Write::write_all(&mut f, &block).is_ok() {}
    drop(f);
    let a = expect_code(
        &["run".into(), s(&scenario), "--log-dir".into(), s(&logs)],
        3,
    );
    assert!(a.stderr.contains("no space left on"), "{}", a.stderr);
    assert_eq!(mcap_files(&logs), Vec::<PathBuf>::new());
    println!("2 runs on a full 2 MiB tmpfs exited 3 naming the full disk");
}

/// The first value of `key` anywhere in `v`.
fn first_key<'a>(v: &'a Value, key: &str) -> Option<&'a Value> {
    match v {
        Value::Object(m) => m
            .get(key)
            .or_else(|| m.values().find_map(|x| first_key(x, key))),
        Value::Array(a) => a.iter().find_map(|x| first_key(x, key)),
        _ => None,
    }
}

/// How many frames one chunk of the log at `path` holds, at most: the
/// writer's chunk size over the uncompressed JSON of a frame's messages
/// (measured on the log's `frames` frames), plus the frame that closes it.
fn one_chunk_of_frames(path: &Path, frames: usize) -> u64 {
    let bytes = std::fs::read(path).unwrap();
    // A killed run's log ends mid-record: its messages up to there.
    let frame_bytes: usize = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map_while(Result::ok)
        .filter(|m| m.channel.topic != "/events")
        .map(|m| m.data.len())
        .sum();
    let per_frame = frame_bytes as f64 / frames.max(1) as f64;
    (heli::log::writer::CHUNK_SIZE as f64 / per_frame).ceil() as u64 + 1
}

/// Starts `heli run` on a 3000 s linear run logging to `dir/logs` and
/// waits until its log exists (the loop is then running).
fn start_long_run(dir: &Path) -> (Child, PathBuf) {
    let logs = dir.join("logs");
    let scenario = dir.join("long.toml");
    let text = linear_scenario(
        &paper_model_path(),
        "kind = \"paper\"\nname = \"DEFC\"",
        3000.0,
    );
    std::fs::write(&scenario, text).unwrap();
    let child = spawn(&[
        "run".to_string(),
        s(&scenario),
        "--log-dir".into(),
        s(&logs),
    ]);
    let start = Instant::now();
    while mcap_files(&logs).is_empty() {
        assert!(start.elapsed() < ANSWER_LIMIT, "no log appeared");
        std::thread::sleep(Duration::from_millis(5));
    }
    (child, logs)
}

#[test]
fn a_log_directory_removed_mid_run_fails_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let (child, logs) = start_long_run(dir.path());
    std::fs::remove_dir_all(&logs).unwrap();
    let a = answer(child, "heli run with its log directory removed");
    assert_eq!(a.code, 3, "{}\n{}", a.stdout, a.stderr);
    assert!(a.stdout.contains("is gone"), "{}\n{}", a.stdout, a.stderr);
}

#[test]
fn a_killed_linear_run_keeps_all_but_its_open_chunk() {
    let dir = tempfile::tempdir().unwrap();
    let (mut child, logs) = start_long_run(dir.path());
    let log = mcap_files(&logs).remove(0);
    let start = Instant::now();
    while std::fs::metadata(&log).map_or(0, |m| m.len()) < 2_000_000 {
        assert!(start.elapsed() < ANSWER_LIMIT, "the log did not grow");
        std::thread::sleep(Duration::from_millis(5));
    }
    // Stopped first, so the file can be read at the moment of the kill.
    // SAFETY: signalling the child this test started, by its pid.
    unsafe { libc::kill(child.id() as i32, libc::SIGSTOP) };
    std::thread::sleep(Duration::from_millis(50));
    let at_stop = std::fs::read(&log).unwrap();
    // SAFETY: as above.
    unsafe { libc::kill(child.id() as i32, libc::SIGKILL) };
    child.wait().unwrap();
    // Nothing of the run was waiting in a buffer or on another thread: the
    // file is what it was when the process stopped.
    assert_eq!(std::fs::read(&log).unwrap(), at_stop);
    let run = heli::log::read_run(&log).unwrap();
    assert!(run.truncated);
    let r = expect_code(&["replay".to_string(), s(&log)], 0);
    assert!(
        r.stdout
            .contains(&format!("{} frames read", run.plant.len())),
        "{}",
        r.stdout
    );
    println!(
        "killed linear run: {} frames in its log, all but the open chunk (at most {} frames)",
        run.plant.len(),
        one_chunk_of_frames(&log, run.plant.len())
    );
}

#[test]
fn an_interrupted_run_exits_130_with_a_readable_log() {
    let dir = tempfile::tempdir().unwrap();
    let (child, logs) = start_long_run(dir.path());
    std::thread::sleep(Duration::from_millis(200));
    // SAFETY: signalling the child this test started, by its pid.
    unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    let a = answer(child, "heli run interrupted");
    assert_eq!(a.code, 130, "{}\n{}", a.stdout, a.stderr);
    let run = heli::log::read_run(&mcap_files(&logs)[0]).unwrap();
    assert!(!run.truncated);
}

/// Parses a scenario text as if it were `dir/s.toml`.
fn parse_scenario(text: &str) -> Result<heli::sim::scenario::Scenario, String> {
    heli::sim::scenario::Scenario::parse(text, Path::new("s.toml"), Path::new("."))
        .map_err(|e| e.to_string())
}

#[test]
fn scenario_limits_lengths_and_late_disturbances_are_checked() {
    let paper = paper_model_path();
    let defc = "kind = \"paper\"\nname = \"DEFC\"";
    let base = linear_scenario(&paper, defc, 6.0);
    let mut inputs = 0;
    // Actuator limits are exactly [lower, upper].
    for limit in ["[\"-8 deg\"]", "[\"-8 deg\", \"8 deg\", \"9 deg\"]", "[]"] {
        inputs += 1;
        let text = format!("{base}[limits]\nactuators = {{ delta_lon = {limit} }}\n");
        let e = parse_scenario(&text).unwrap_err();
        assert!(e.contains("a limit is [lower, upper]"), "{limit}: {e}");
    }
    inputs += 1;
    parse_scenario(&format!(
        "{base}[limits]\nactuators = {{ delta_lon = [\"-8 deg\", \"8 deg\"] }}\n"
    ))
    .unwrap();
    // Long or fast runs need `run.long_run = true`, and then warn.
    for (rate, duration) in [
        ("3.6e7", "1"),
        ("1000", "36000"),
        ("20000", "0.1"),
        ("1000", "3600.5"),
    ] {
        inputs += 2;
        let text = linear_scenario(&paper, defc, 1.0).replace(
            "rate_hz = 1000\nduration_s = 1",
            &format!("rate_hz = {rate}\nduration_s = {duration}"),
        );
        let e = parse_scenario(&text).unwrap_err();
        assert!(
            e.contains("run.long_run = true"),
            "{rate} Hz {duration} s: {e}"
        );
        let s = parse_scenario(&format!("{text}long_run = true\n")).unwrap();
        assert!(
            s.warnings.iter().any(|w| w.contains("long run")),
            "{:?}",
            s.warnings
        );
    }
    inputs += 1;
    let at_limit = linear_scenario(&paper, defc, 3600.0);
    assert!(parse_scenario(&at_limit).unwrap().warnings.is_empty());
    // A disturbance after the end of the run never acts: a warning.
    for (table, late) in [
        ("kind = \"gust\"\nat_s = 20.0\nu = \"-2 m/s\"", true),
        ("kind = \"gust\"\nat_s = 6.0\nu = \"-2 m/s\"", true),
        ("kind = \"gust\"\nat_s = 5.9\nu = \"-2 m/s\"", false),
        ("kind = \"doublet\"\ninput = \"delta_lon\"\namplitude = \"1 deg\"\nstart_s = 7\nhalf_period_s = 0.2", true),
    ] {
        inputs += 1;
        let s = parse_scenario(&format!("{base}[[disturbance]]\n{table}\n")).unwrap();
        let warned = s.warnings.iter().any(|w| w.contains("never acts"));
        assert_eq!(warned, late, "{table}: {:?}", s.warnings);
    }
    println!("{inputs} scenarios tried: limits, run lengths and late disturbances");
}

#[test]
fn a_jsbsim_rate_below_its_floor_is_bad_input() {
    let mut inputs = 0;
    for rate in ["10", "1", "49.9", "0.5"] {
        inputs += 1;
        let text = format!(
            "name = \"slow\"\n[plant]\nkind = \"jsbsim\"\naircraft = \"xcell60\"\n[trim]\nspeed = \"10 mph\"\n\
             [controller]\nkind = \"design\"\nmethod = \"LQR1\"\nmodel = \"{}\"\n[run]\nrate_hz = {rate}\nduration_s = 6\n",
            paper_model_path().with_file_name("jsbsim-10mph.json").display()
        );
        let e = parse_scenario(&text).unwrap_err();
        assert!(
            e.contains("run.rate_hz") && e.contains("50 Hz"),
            "{rate}: {e}"
        );
    }
    println!("{inputs} slow JSBSim scenarios refused");
}
