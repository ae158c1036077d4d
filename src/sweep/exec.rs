//! One shard of a sweep flown: its cases not yet in the results directory,
//! on `jobs` worker threads, one plant each.
//!
//! Cases that share the plant, trim, frame rate, controller, actuator
//! limits and plant perturbation (see [`crate::run::prepare::differing_field`])
//! are queued together and a worker keeps its prepared plant from one to
//! the next ([`Prepared::retarget`]): a JSBSim host is trimmed once per trim
//! speed, perturbation and worker, not per case. A case that needs another
//! trim or perturbation on the same plant and frame rate trims the worker's
//! running host anew ([`prepare_perturbed`]); a worker starts a host only
//! for another plant or frame rate, or after its host failed (exited, timed
//! out: the next case starts a new one) or its plant's state went
//! non-finite ([`FlightReport::plant_reusable`]).
//!
//! Each finished case is one line appended to `DIR/shard-I-of-N.jsonl` and
//! flushed at once ([`super::record`]); a case cut off by Ctrl-C is not
//! written, so re-running the shard flies exactly the cases missing. A
//! shard killed outright (SIGKILL, a Slurm time limit) leaves the log of
//! each case it was flying cut short in `DIR/logs`; the run that resumes
//! it deletes those first ([`Pending::cut_logs`]): a log named for a case
//! with no result line is one whose flight did not finish. The shard's
//! results file is locked for the whole run, before the results are read
//! ([`super::record::open_for_append`]), so no other run of the shard is
//! flying those cases.
//!
//! # Re-flying
//!
//! A case whose flight failed for a reason outside it (its host killed,
//! a timeout on a loaded node, a host that would not start) has its line,
//! and a resumed shard skips it like any other. [`ExecOptions::refly`]
//! names the `stop`s to fly again: the run first drops those cases'
//! lines from the shard's own file ([`super::record::drop_records`]), so
//! they are missing, and their kept logs, now named for a missing case, go
//! with the cut logs. Lines of the shard's cases in other files (the
//! directory sharded otherwise before) are not touched.

use super::criteria::recorded_stops;
use super::file::{overlaps, SweepError};
use super::plan::{case_suffix, Case, CaseScenario, Plan, Shard};
use super::record::{
    drop_records, for_each_record, open_for_append, write_plan, CaseRecord, NOT_RUN,
};
use crate::link::spin_suits;
use crate::log::schema::StopKind;
use crate::run::flight::{FlightError, FlightOptions, FlightReport, PreflightPolicy};
use crate::run::interrupt;
use crate::run::log_name::{numbered_stem, safe_file_stem};
use crate::run::prepare::{prepare_perturbed, Prepared, PREPARED_FIELDS};
use crate::run::report::to_json;
use crate::shown::shown;
use indicatif::{ProgressBar, ProgressStyle};
use std::borrow::Cow;
use std::collections::hash_map::DefaultHasher;
use std::collections::{HashMap, HashSet};
use std::fmt::Write as _;
use std::hash::Hasher;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// Which runs' MCAP logs stay in `DIR/logs/`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum KeepLogs {
    None,
    Failed,
    All,
}

/// How to fly a shard.
#[derive(Debug, Clone)]
pub struct ExecOptions {
    pub out: PathBuf,
    pub shard: Shard,
    pub jobs: usize,
    pub keep_logs: KeepLogs,
    /// Timeouts and test-only faults; its `log_dir` is replaced by `DIR/logs`.
    pub flight: FlightOptions,
    /// Progress on stderr (a bar on a terminal, a line per 5 % otherwise).
    pub progress: bool,
    /// Cases of the shard whose line in its own file has one of these
    /// `stop`s are flown again (module doc, "Re-flying").
    pub refly: Vec<String>,
}

/// What a shard did.
#[derive(Debug, Clone, PartialEq)]
pub struct ShardOutcome {
    /// Cases of the shard.
    pub shard_cases: usize,
    /// Already in the directory, not flown again.
    pub skipped: usize,
    /// Flown and written now.
    pub flown: usize,
    /// Of those, failing the criteria.
    pub failed: usize,
    pub interrupted: bool,
    /// Logs of cases with no line deleted before flying ([`Pending::cut_logs`]):
    /// unfinished flights', and the old logs of the cases flown again.
    pub removed_logs: usize,
    /// Cases whose lines [`ExecOptions::refly`] dropped, to fly again.
    pub refly_cases: usize,
    pub wall_s: f64,
}

/// The shard's cases still to fly, in the order the workers take them.
#[derive(Debug, Clone, PartialEq)]
pub struct Pending {
    /// Case indices, grouped by the plant and law they need (groups in
    /// order of their first case, each in case order): a worker then mostly
    /// takes the next case on its own plant.
    pub order: Vec<u64>,
    /// Cases of the shard.
    pub shard_cases: usize,
    /// Already in the directory.
    pub skipped: usize,
    /// Ctrl-C came while the cases were read: nothing is flown.
    pub interrupted: bool,
    /// Logs in `DIR/logs` named for a missing case: each is what a flight
    /// killed before its result line was written left behind.
    pub cut_logs: Vec<PathBuf>,
}

/// Cases read between two looks at Ctrl-C.
const INTERRUPT_EVERY: usize = 256;

/// Shards of more cases than this say so before they read them (a second
/// or more, at tens of microseconds a case).
const READ_NOTICE_CASES: u64 = 20_000;

/// The shard's cases missing from `opts.out`. Each one's scenario is made
/// and read, so that a bad draw stops the shard before anything flies, and
/// then dropped: a worker makes it again when it flies the case, so memory
/// holds an index per case, not a scenario.
pub fn missing_cases(plan: &Plan, opts: &ExecOptions) -> Result<Pending, SweepError> {
    let mut done: HashSet<u64> = HashSet::new();
    for_each_record(&opts.out, &plan.sweep_id, |r, _, _| {
        done.insert(r.case);
    })?;
    let in_shard = plan
        .total()
        .saturating_sub(opts.shard.index)
        .div_ceil(opts.shard.count);
    if opts.progress && in_shard > READ_NOTICE_CASES {
        eprintln!(
            "heli sweep {} shard {}: reading {in_shard} cases",
            shown(&plan.file.name),
            opts.shard
        );
    }
    let mut logs = logs_by_case_stem(&opts.out.join("logs"));
    let mut cut_logs = Vec::new();
    let prepared = prepared_axes(plan);
    let mut groups: HashMap<u64, usize> = HashMap::new();
    let mut todo: Vec<(usize, u64)> = Vec::new();
    let mut shard_cases = 0;
    for i in (opts.shard.index..plan.total()).step_by(opts.shard.count as usize) {
        if shard_cases % INTERRUPT_EVERY == 0 && interrupt::requested() {
            // The shard's figures as a finished read would give them: the
            // cases done are known from the results alone.
            let total = plan.total();
            return Ok(Pending {
                order: Vec::new(),
                shard_cases: usize::try_from(in_shard).unwrap_or(usize::MAX),
                skipped: done
                    .iter()
                    .filter(|&&c| c < total && opts.shard.holds(c))
                    .count(),
                interrupted: true,
                cut_logs: Vec::new(),
            });
        }
        shard_cases += 1;
        if !done.contains(&i) {
            let values = plan.case(i)?;
            let case = plan.materialize(&values)?;
            if !logs.is_empty() {
                let stem = safe_file_stem(&case.scenario.name);
                // A stem cut short of its case number names no one case.
                if stem.ends_with(&case_suffix(i)) {
                    cut_logs.extend(logs.remove(&stem).unwrap_or_default());
                }
            }
            let next = groups.len();
            todo.push((
                *groups.entry(group_key(&prepared, &values)).or_insert(next),
                i,
            ));
        }
    }
    todo.sort_unstable();
    Ok(Pending {
        skipped: shard_cases - todo.len(),
        order: todo.into_iter().map(|(_, i)| i).collect(),
        shard_cases,
        interrupted: false,
        cut_logs,
    })
}

/// The `.mcap` files in `dir` by the stem they were numbered from
/// ([`numbered_stem`]); empty when there is no such directory.
fn logs_by_case_stem(dir: &Path) -> HashMap<String, Vec<PathBuf>> {
    let mut logs: HashMap<String, Vec<PathBuf>> = HashMap::new();
    let Ok(entries) = std::fs::read_dir(dir) else {
        return logs;
    };
    // Files only: whatever else carries such a name was not made by a run.
    let files = entries
        .flatten()
        .filter(|e| e.file_type().is_ok_and(|t| t.is_file()));
    for entry in files {
        let name = entry.file_name();
        // A case's stem ends in its number, never in `-N`.
        if let Some(stem) = name.to_str().and_then(numbered_stem) {
            logs.entry(stem.to_string()).or_default().push(entry.path());
        }
    }
    logs
}

/// The indices of the axes that set one of [`PREPARED_FIELDS`] (plant
/// perturbations included): what [`group_key`] hashes of each case.
fn prepared_axes(plan: &Plan) -> Vec<usize> {
    plan.file
        .axes
        .iter()
        .enumerate()
        .filter(|(_, a)| PREPARED_FIELDS.iter().any(|f| overlaps(&a.path, f)))
        .map(|(i, _)| i)
        .collect()
}

/// A hash of what a case needs of its plant and law: its values on the
/// axes `prepared` ([`prepared_axes`]), the rest of its scenario being
/// the base's. Cases of one key
/// can share a prepared plant; the key only orders the queue (whether a
/// plant can be kept is [`Prepared::retarget`]'s to say), so two spellings
/// of one value, or a collision, cost a trim at most. It hashes a few
/// values, never the models: printing a 64-state model took 0.6 ms a case.
fn group_key(prepared: &[usize], case: &Case) -> u64 {
    struct Hashing(DefaultHasher);
    impl std::fmt::Write for Hashing {
        fn write_str(&mut self, s: &str) -> std::fmt::Result {
            self.0.write(s.as_bytes());
            Ok(())
        }
    }
    let mut h = Hashing(DefaultHasher::new());
    for &i in prepared {
        let _ = write!(h, "{i}={:?};", case.values[i]);
    }
    h.0.finish()
}

/// Flies the shard's missing cases (module doc).
pub fn run_shard(plan: &Plan, opts: &ExecOptions) -> Result<ShardOutcome, SweepError> {
    let started = Instant::now();
    let known = recorded_stops();
    if let Some(bad) = opts.refly.iter().find(|s| !known.contains(&s.as_str())) {
        return Err(SweepError::Refly {
            name: bad.clone(),
            known: known.join(", "),
        });
    }
    write_plan(&opts.out, &plan.record())?;
    // Locked before the results are read: what is missing stays missing
    // until this run flies it.
    let shard_path = opts.out.join(opts.shard.file_name());
    let mut writer = open_for_append(&opts.out, &shard_path)?;
    let mut refly_cases = 0;
    if !opts.refly.is_empty() {
        let (file, dropped) = drop_records(&opts.out, &shard_path, &plan.sweep_id, writer, |r| {
            opts.shard.holds(r.case) && r.case < plan.total() && opts.refly.contains(&r.stop)
        })?;
        (writer, refly_cases) = (file, dropped.len());
        if opts.progress && refly_cases > 0 {
            eprintln!(
                "heli sweep {} shard {}: flying {refly_cases} case(s) again ({})",
                shown(&plan.file.name),
                opts.shard,
                opts.refly.join(", ")
            );
        }
    }
    let writer = Mutex::new(writer);
    let Pending {
        order,
        shard_cases,
        skipped,
        interrupted,
        cut_logs,
    } = missing_cases(plan, opts)?;
    if interrupted {
        return Ok(ShardOutcome {
            shard_cases,
            skipped,
            flown: 0,
            failed: 0,
            interrupted,
            removed_logs: 0,
            refly_cases,
            wall_s: started.elapsed().as_secs_f64(),
        });
    }
    for log in &cut_logs {
        std::fs::remove_file(log).map_err(|source| SweepError::ResultsWrite {
            action: "deleting",
            path: log.clone(),
            source,
        })?;
    }
    if opts.progress && !cut_logs.is_empty() {
        eprintln!(
            "heli sweep {} shard {}: deleted {} cut log(s) of unfinished flights",
            shown(&plan.file.name),
            opts.shard,
            cut_logs.len()
        );
    }
    let log_dir = opts.out.join("logs");
    if opts.keep_logs != KeepLogs::None {
        std::fs::create_dir_all(&log_dir).map_err(|source| SweepError::ResultsIo {
            dir: opts.out.clone(),
            source,
        })?;
    }
    let workers = opts.jobs.clamp(1, order.len().max(1));
    // Concurrent lockstep runs spin only while they fit the cores. A case's
    // record and log carry no preflight check: it is not made (on a JSBSim
    // plant without a lateral stabilizer it costs the host a linearization
    // per trim).
    let flight = FlightOptions {
        spin: opts.flight.spin && spin_suits(workers),
        log_dir: None,
        preflight: PreflightPolicy::Skip,
        ..opts.flight.clone()
    };
    let progress = Progress::new(plan, opts, order.len());
    let next = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let interrupted = AtomicBool::new(false);
    let failed = AtomicUsize::new(0);
    let flown = AtomicUsize::new(0);
    let failure: Mutex<Option<SweepError>> = Mutex::new(None);
    let fly_log_dir = (opts.keep_logs != KeepLogs::None).then_some(log_dir.as_path());
    std::thread::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|| {
                let mut host: Option<Prepared<'static>> = None;
                while !stop.load(Ordering::Relaxed) {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    let Some(&index) = order.get(k) else { break };
                    // Read once already (missing_cases), so it reads again.
                    let case = match plan.case(index).and_then(|c| plan.materialize(&c)) {
                        Ok(case) => case,
                        Err(e) => {
                            // The first failure is the one reported.
                            failure
                                .lock()
                                .unwrap_or_else(|p| p.into_inner())
                                .get_or_insert(e);
                            stop.store(true, Ordering::Relaxed);
                            break;
                        }
                    };
                    let case = &case;
                    let flown_case = fly_case(&mut host, case, &flight, fly_log_dir);
                    let Some((record, keep_host)) = flown_case.map(|f| {
                        // After a host failure the plant is gone; after a
                        // NaN it is started anew, so that no case inherits it.
                        let keep = f.as_ref().is_ok_and(|r| r.plant_reusable);
                        (to_record(plan, opts, case, f), keep)
                    }) else {
                        interrupted.store(true, Ordering::Relaxed);
                        stop.store(true, Ordering::Relaxed);
                        break;
                    };
                    if !keep_host {
                        host = None;
                    }
                    let record = drop_unwanted_log(record, opts.keep_logs);
                    let mut line = serde_json::to_string(&record).expect("a record serializes");
                    line.push('\n');
                    let written = writer
                        .lock()
                        .unwrap_or_else(|p| p.into_inner())
                        .write_all(line.as_bytes());
                    if let Err(source) = written {
                        failure
                            .lock()
                            .unwrap_or_else(|p| p.into_inner())
                            .get_or_insert(SweepError::ResultsIo {
                                dir: opts.out.clone(),
                                source,
                            });
                        stop.store(true, Ordering::Relaxed);
                        break;
                    }
                    flown.fetch_add(1, Ordering::Relaxed);
                    if !record.pass {
                        failed.fetch_add(1, Ordering::Relaxed);
                    }
                    progress.tick(failed.load(Ordering::Relaxed));
                }
                if let Some(h) = host {
                    // A host that will not say goodbye is killed by the drop.
                    let _ = h.close();
                }
            });
        }
    });
    progress.finish();
    if let Some(e) = failure.into_inner().unwrap_or_else(|p| p.into_inner()) {
        return Err(e);
    }
    Ok(ShardOutcome {
        shard_cases,
        skipped,
        flown: flown.into_inner(),
        failed: failed.into_inner(),
        interrupted: interrupted.into_inner(),
        removed_logs: cut_logs.len(),
        refly_cases,
        wall_s: started.elapsed().as_secs_f64(),
    })
}

/// Flies `case` on `host` (prepared anew when missing or unfit, on the same
/// host process when it can be). None when interrupted (the case is not a
/// result).
fn fly_case(
    host: &mut Option<Prepared<'static>>,
    case: &CaseScenario,
    flight: &FlightOptions,
    log_dir: Option<&Path>,
) -> Option<Result<FlightReport, FlightError>> {
    // The host keeps its own copy: the case is made anew for each flight.
    let scenario = || Cow::Owned(case.scenario.clone());
    let reuse = host.as_mut().is_some_and(|h| {
        h.retarget(scenario(), &case.text, &case.perturbation)
            .is_ok()
    });
    if !reuse {
        let old = host.take();
        match prepare_perturbed(scenario(), &case.text, flight, &case.perturbation, old) {
            Ok(p) => *host = Some(p),
            Err(FlightError::Interrupted(_)) => return None,
            Err(e) => return Some(Err(e)),
        }
    }
    let h = host.as_mut()?;
    match h.fly(log_dir, flight.log_format) {
        Err(FlightError::Interrupted(_)) => None,
        Ok(r) if r.stop == StopKind::Interrupted => {
            if let Some(log) = &r.log {
                let _ = std::fs::remove_file(log);
            }
            None
        }
        other => Some(other),
    }
}

fn to_record(
    plan: &Plan,
    opts: &ExecOptions,
    case: &CaseScenario,
    flown: Result<FlightReport, FlightError>,
) -> CaseRecord {
    let base = CaseRecord {
        sweep_id: plan.sweep_id.clone(),
        case: case.index,
        shard: opts.shard.to_string(),
        values: case.values.clone(),
        stop: String::new(),
        message: String::new(),
        pass: false,
        failures: vec![],
        metrics: serde_json::Value::Null,
        trim: serde_json::Value::Null,
        log: None,
        wall_s: 0.0,
    };
    match &flown {
        Ok(r) => {
            let failures = plan.file.criteria.failures(r);
            let json = to_json(&case.scenario, &flown);
            CaseRecord {
                stop: r.stop.as_str().to_string(),
                message: r.message.clone(),
                pass: failures.is_empty(),
                failures,
                metrics: json["metrics"].clone(),
                trim: json["trim"].clone(),
                log: r.log.clone(),
                wall_s: r.log_open_s + r.loop_s + r.log_close_s,
                ..base
            }
        }
        Err(e) => CaseRecord {
            stop: NOT_RUN.into(),
            message: e.to_string(),
            failures: vec![format!("not run: {e}")],
            ..base
        },
    }
}

/// Deletes a passing case's log unless every log is kept.
fn drop_unwanted_log(mut r: CaseRecord, keep: KeepLogs) -> CaseRecord {
    let wanted = match keep {
        KeepLogs::All => true,
        KeepLogs::Failed => !r.pass,
        KeepLogs::None => false,
    };
    if !wanted {
        if let Some(log) = r.log.take() {
            let _ = std::fs::remove_file(log);
        }
    }
    r
}

/// Progress on stderr: an indicatif bar on a terminal, else a line each
/// time another 5 % of the cases is done.
struct Progress {
    bar: Option<ProgressBar>,
    lines: bool,
    label: String,
    total: usize,
    done: AtomicUsize,
    started: Instant,
}

impl Progress {
    fn new(plan: &Plan, opts: &ExecOptions, total: usize) -> Self {
        let terminal = opts.progress && std::io::stderr().is_terminal();
        let label = format!("sweep {} shard {}", plan.file.name, opts.shard);
        let bar = terminal.then(|| {
            let bar = ProgressBar::new(total as u64);
            bar.set_style(
                ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} {elapsed} {msg}")
                    .expect("static template")
                    .progress_chars("=> "),
            );
            bar.set_prefix(label.clone());
            bar.enable_steady_tick(std::time::Duration::from_millis(200));
            bar
        });
        Progress {
            bar,
            lines: opts.progress && !terminal,
            label,
            total,
            done: AtomicUsize::new(0),
            started: Instant::now(),
        }
    }

    fn tick(&self, failing: usize) {
        let done = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        if let Some(bar) = &self.bar {
            bar.inc(1);
            bar.set_message(format!("{failing} failing"));
        } else if self.lines && (done * 20 / self.total) > ((done - 1) * 20 / self.total) {
            eprintln!(
                "heli {}: {done}/{} cases ({} %), {failing} failing, {:.1} s",
                self.label,
                self.total,
                done * 100 / self.total,
                self.started.elapsed().as_secs_f64()
            );
        }
    }

    fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sweep::file::SweepFile;

    /// Cases queue by the plant and law they need: here the frame rate
    /// (the second grid axis), never the initial offset (the first).
    #[test]
    fn cases_queue_by_the_plant_and_law_they_need() {
        let dir = tempfile::tempdir().unwrap();
        let scenario =
            Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/scenarios/paper-defc-linear.toml");
        let text = format!(
            "format = \"heli-sweep/1\"\nname = \"q\"\nscenario = {:?}\n\
             [[axis]]\npath = \"initial.u\"\ngrid = [\"1 mph\", \"2 mph\", \"3 mph\"]\n\
             [[axis]]\npath = \"run.rate_hz\"\ngrid = [100, 200]\n",
            scenario.display().to_string()
        );
        let plan = Plan::new(SweepFile::parse(&text, &dir.path().join("q.toml")).unwrap()).unwrap();
        let opts = ExecOptions {
            out: dir.path().join("out"),
            shard: Shard::parse("0/1").unwrap(),
            jobs: 1,
            keep_logs: KeepLogs::None,
            flight: FlightOptions::default(),
            progress: false,
            refly: vec![],
        };
        std::fs::create_dir(&opts.out).unwrap();
        let pending = missing_cases(&plan, &opts).unwrap();
        // Cases 0, 2, 4 fly at 100 Hz, 1, 3, 5 at 200 Hz.
        assert_eq!(pending.order, [0, 2, 4, 1, 3, 5]);
        assert_eq!((pending.shard_cases, pending.skipped), (6, 0));
    }
}
