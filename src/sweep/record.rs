//! A sweep's results directory: `plan.json` and one JSON line per case.
//!
//! # `DIR/plan.json` (`heli-sweep-results/1`)
//!
//! `{"format": "heli-sweep-results/1", "sweep_id", "name", "sweep_file",
//! "cases" (how many the sweep has), "axes": [{"path", "kind": "grid" |
//! "random", "unit" (the unit its values are plotted in, null for bare
//! numbers and non-numeric values)}], "criteria": {"stops", "settling_s",
//! "max_peak"}}`. Every shard writes the same one (atomically, by rename).
//!
//! # `DIR/shard-I-of-N.jsonl`: one line per finished case
//!
//! `{"sweep_id", "case", "shard": "I/N", "values": {PATH: VALUE} (as set in
//! the scenario), "stop" (the run's stop reason, or "not_run" when it could
//! not start), "message", "pass", "failures": [why it fails the criteria],
//! "metrics" (as `heli run --json` has them, null when the loop did not
//! finish), "trim" (the flown trim as `heli run --json` has it: speed,
//! residual, controls and plant perturbation; null when not run), "log"
//! (the kept MCAP log or null), "wall_s"}`.
//!
//! Lines are written whole and flushed one by one; a line without its
//! newline is a case cut off by a kill: it is not a result, and the shard
//! that resumes cuts it off before appending.

use super::file::{SweepError, MAX_CASES};
use serde::{Deserialize, Serialize};
use std::io::{BufRead, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

pub const RESULTS_FORMAT: &str = "heli-sweep-results/1";
pub const PLAN_FILE: &str = "plan.json";
/// The `stop` of a case that could not start: its plant or controller
/// failed before the first frame (the line's `message` says how).
pub const NOT_RUN: &str = "not_run";

/// One axis as the results describe it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AxisRecord {
    pub path: String,
    pub kind: String,
    pub unit: Option<String>,
}

/// `plan.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanRecord {
    pub format: String,
    pub sweep_id: String,
    pub name: String,
    pub sweep_file: PathBuf,
    pub cases: u64,
    pub axes: Vec<AxisRecord>,
    pub criteria: serde_json::Value,
}

/// One case's line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CaseRecord {
    pub sweep_id: String,
    pub case: u64,
    pub shard: String,
    pub values: serde_json::Map<String, serde_json::Value>,
    pub stop: String,
    pub message: String,
    pub pass: bool,
    pub failures: Vec<String>,
    pub metrics: serde_json::Value,
    #[serde(default)]
    pub trim: serde_json::Value,
    pub log: Option<PathBuf>,
    pub wall_s: f64,
}

fn io(dir: &Path) -> impl Fn(std::io::Error) -> SweepError + '_ {
    move |source| SweepError::ResultsIo {
        dir: dir.to_path_buf(),
        source,
    }
}

/// Writes `plan.json`, or checks that the one there is this sweep's.
pub fn write_plan(dir: &Path, plan: &PlanRecord) -> Result<(), SweepError> {
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    if let Some(existing) = read_plan_if_any(dir)? {
        if existing.sweep_id != plan.sweep_id {
            return Err(SweepError::Results {
                dir: dir.to_path_buf(),
                problem: format!(
                    "holds the results of sweep {:?} ({}), not of {:?} ({}); give another --out",
                    existing.name, existing.sweep_id, plan.name, plan.sweep_id
                ),
            });
        }
        return Ok(());
    }
    let text = serde_json::to_string_pretty(plan).expect("a plan serializes");
    // Shards may start together: each writes its own file and renames it
    // into place, and all of them write the same text.
    let tmp = dir.join(format!(".{PLAN_FILE}.{}", std::process::id()));
    std::fs::write(&tmp, text + "\n").map_err(io(dir))?;
    std::fs::rename(&tmp, dir.join(PLAN_FILE)).map_err(io(dir))
}

/// Reads `plan.json`.
pub fn read_plan(dir: &Path) -> Result<PlanRecord, SweepError> {
    read_plan_if_any(dir)?.ok_or_else(|| SweepError::Results {
        dir: dir.to_path_buf(),
        problem: format!("no {PLAN_FILE}: not a sweep's results (heli sweep run --out)"),
    })
}

fn read_plan_if_any(dir: &Path) -> Result<Option<PlanRecord>, SweepError> {
    let path = dir.join(PLAN_FILE);
    let text = match crate::input::read_input_file(&path, crate::input::TEXT_CAP_BYTES) {
        Ok(t) => t,
        Err(e) if e.is_not_found() => return Ok(None),
        Err(e) => return Err(results_input(dir)(e)),
    };
    let plan: PlanRecord = serde_json::from_str(&text).map_err(|e| SweepError::Results {
        dir: dir.to_path_buf(),
        problem: format!("{PLAN_FILE}: {e}"),
    })?;
    if plan.format != RESULTS_FORMAT {
        return Err(SweepError::Results {
            dir: dir.to_path_buf(),
            problem: format!(
                "{PLAN_FILE}: format {:?} is not {RESULTS_FORMAT:?}",
                crate::shown::shown(&plan.format)
            ),
        });
    }
    // A report lists the cases missing out of these: no sweep has more.
    if plan.cases > MAX_CASES {
        return Err(SweepError::Results {
            dir: dir.to_path_buf(),
            problem: format!(
                "{PLAN_FILE}: `cases` = {} is more than a sweep can have ({MAX_CASES})",
                plan.cases
            ),
        });
    }
    Ok(Some(plan))
}

/// Longest line a shard file may hold: a case's record is a few kilobytes
/// (its values, metrics and trim); a longer line is not one of ours.
pub const MAX_RECORD_BYTES: u64 = 1024 * 1024;

/// Every finished case in `dir`'s shard files, of the sweep `sweep_id`
/// ([`for_each_record`]).
pub fn read_records(dir: &Path, sweep_id: &str) -> Result<Vec<CaseRecord>, SweepError> {
    let mut out = Vec::new();
    for_each_record(dir, sweep_id, |r, _, _| out.push(r))?;
    Ok(out)
}

/// Hands every finished case in `dir`'s shard files, of the sweep
/// `sweep_id`, to `each`, one at a time, with the shard file and the byte
/// offset of its line ([`ShardFile::record_at`] reads it again): a resumed
/// shard keeps only their indices, and a report their summaries, not a
/// million records' metrics. The files are read in name order, line by
/// line (each within [`MAX_RECORD_BYTES`]), and only regular files are
/// opened.
pub fn for_each_record(
    dir: &Path,
    sweep_id: &str,
    mut each: impl FnMut(CaseRecord, &Path, u64),
) -> Result<(), SweepError> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(io(dir))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("shard-") && n.ends_with(".jsonl"))
        })
        .collect();
    files.sort();
    for file in files {
        let mut reader = std::io::BufReader::new(open_regular(dir, &file, false)?);
        let mut offset = 0;
        read_lines(dir, &file, &mut reader, sweep_id, |line, record| {
            if let Some(r) = record {
                each(r, &file, offset);
            }
            offset += line.len() as u64;
            Ok(())
        })?;
    }
    Ok(())
}

/// Reads the shard file `file` through `reader`, line by line (each within
/// [`MAX_RECORD_BYTES`]), and hands `each` every whole line with its
/// record (None for a blank line); a last line without its newline is no
/// result and is not handed on (module doc).
fn read_lines(
    dir: &Path,
    file: &Path,
    reader: &mut impl BufRead,
    sweep_id: &str,
    mut each: impl FnMut(&[u8], Option<CaseRecord>) -> Result<(), SweepError>,
) -> Result<(), SweepError> {
    let mut line = Vec::new();
    for n in 1.. {
        match next_line(reader, &mut line).map_err(io(dir))? {
            Line::Whole(_) => {}
            Line::End => break,
            Line::TooLong => {
                return Err(line_problem(
                    dir,
                    file,
                    format!("line {n} is longer than {MAX_RECORD_BYTES} bytes"),
                ))
            }
        }
        let record = if line.trim_ascii().is_empty() {
            None
        } else {
            let r = parse_line(&line, sweep_id)
                .map_err(|e| line_problem(dir, file, format!("line {n}: {e}")))?;
            Some(r)
        };
        each(&line, record)?;
    }
    Ok(())
}

/// One line of a shard file, as [`next_line`] found it.
enum Line {
    /// A whole line of this many bytes, its newline included.
    Whole(u64),
    /// The end, or a last line without its newline: a case cut off by a
    /// kill, not a result (module doc).
    End,
    TooLong,
}

/// Reads the next line into `line` (cleared first).
fn next_line(reader: &mut impl BufRead, line: &mut Vec<u8>) -> std::io::Result<Line> {
    line.clear();
    let got = reader.take(MAX_RECORD_BYTES + 1).read_until(b'\n', line)? as u64;
    Ok(if line.last() == Some(&b'\n') {
        Line::Whole(got)
    } else if got > MAX_RECORD_BYTES {
        Line::TooLong
    } else {
        Line::End
    })
}

/// A case's line, which must be of the sweep `sweep_id`.
fn parse_line(line: &[u8], sweep_id: &str) -> Result<CaseRecord, String> {
    let r: CaseRecord = serde_json::from_slice(line).map_err(|e| e.to_string())?;
    if r.sweep_id != sweep_id {
        return Err(format!(
            "a case of sweep {}, not {sweep_id}",
            crate::shown::shown(&r.sweep_id)
        ));
    }
    Ok(r)
}

fn line_problem(dir: &Path, file: &Path, problem: String) -> SweepError {
    SweepError::Results {
        dir: dir.to_path_buf(),
        problem: format!(
            "{}: {problem}",
            crate::shown::shown(&file.display().to_string())
        ),
    }
}

/// A shard file of the results directory `dir`, read again at the offsets
/// [`for_each_record`] gave, opened at the first read.
#[derive(Debug)]
pub struct ShardFile {
    dir: PathBuf,
    path: PathBuf,
    reader: Option<std::io::BufReader<std::fs::File>>,
    /// The offset just past the line last read, while the file is open.
    next: Option<u64>,
    line: Vec<u8>,
}

impl ShardFile {
    pub fn new(dir: &Path, path: &Path) -> Self {
        ShardFile {
            dir: dir.to_path_buf(),
            path: path.to_path_buf(),
            reader: None,
            next: None,
            line: Vec::new(),
        }
    }

    pub fn is_open(&self) -> bool {
        self.reader.is_some()
    }

    /// Closes the file; the next read opens it again.
    pub fn close(&mut self) {
        self.reader = None;
        self.next = None;
    }

    /// The line at byte `offset`, which must still be case `case` of the
    /// sweep `sweep_id`: shard files only grow while a shard runs, so
    /// anything else is a file rewritten since it was first read.
    pub fn record_at(
        &mut self,
        offset: u64,
        case: u64,
        sweep_id: &str,
    ) -> Result<CaseRecord, SweepError> {
        let dir = &self.dir;
        let reader = match &mut self.reader {
            Some(r) => r,
            None => self.reader.insert(std::io::BufReader::new(open_regular(
                dir, &self.path, false,
            )?)),
        };
        // Forward from the last line: within the buffer, no system call (a
        // shard file is read back close to its own order).
        match self.next {
            Some(next) if offset >= next => reader.seek_relative((offset - next) as i64),
            _ => reader.seek(SeekFrom::Start(offset)).map(drop),
        }
        .map_err(io(dir))?;
        let got = next_line(reader, &mut self.line).map_err(io(dir))?;
        let whole = matches!(got, Line::Whole(_));
        self.next = match got {
            Line::Whole(n) => Some(offset + n),
            _ => None,
        };
        match parse_line(&self.line, sweep_id) {
            Ok(r) if whole && r.case == case => Ok(r),
            _ => Err(line_problem(
                dir,
                &self.path,
                format!(
                    "the line at byte {offset} is no longer case {case}: \
                     the file was rewritten while it was read"
                ),
            )),
        }
    }
}

/// An input problem of a file in the results directory `dir`: the
/// machine's failure (exit 3) when reading failed, else the directory's
/// content (exit 2).
fn results_input(dir: &Path) -> impl Fn(crate::input::InputError) -> SweepError + '_ {
    move |e| match e {
        crate::input::InputError::Io { source, .. } => io(dir)(source),
        e => SweepError::Results {
            dir: dir.to_path_buf(),
            problem: e.to_string(),
        },
    }
}

/// Opens `path` in the results directory `dir`, a regular file (created
/// when `append`), without blocking on a FIFO put in its place.
fn open_regular(dir: &Path, path: &Path, append: bool) -> Result<std::fs::File, SweepError> {
    let mut options = std::fs::OpenOptions::new();
    options.read(true).append(append).create(append);
    crate::input::open_regular_file(path, &mut options).map_err(results_input(dir))
}

/// How far back from the end a cut-off last line is looked for at a time.
const TAIL_BLOCK_BYTES: u64 = 64 * 1024;

/// Opens `path` for appending lines, first cutting off a last line that
/// lacks its newline (a case cut off by a kill). Only the file's tail is
/// read. The file stays locked (`flock`, exclusive) while the returned
/// handle lives: a second run of the same shard into the same directory
/// would fly the cases again and could cut the first one's line being
/// written, so it is refused. A file system without locks runs unlocked.
pub fn open_for_append(dir: &Path, path: &Path) -> Result<std::fs::File, SweepError> {
    let mut f = open_regular(dir, path, true)?;
    match f.try_lock() {
        Ok(()) => {}
        Err(std::fs::TryLockError::WouldBlock) => {
            return Err(SweepError::Results {
                dir: dir.to_path_buf(),
                problem: format!(
                "{} is locked by another run of this shard; let it finish, or give another --out",
                crate::shown::shown(&path.display().to_string())
            ),
            })
        }
        // No lock to be had here (some network file systems): unlocked, as
        // before there was one.
        Err(std::fs::TryLockError::Error(_)) => {}
    }
    let len = f.metadata().map_err(io(dir))?.len();
    // The length to keep: just past the last newline.
    let mut keep = 0;
    let mut end = len;
    let mut block = Vec::new();
    while end > 0 {
        let start = end.saturating_sub(TAIL_BLOCK_BYTES);
        block.resize((end - start) as usize, 0);
        f.seek(SeekFrom::Start(start)).map_err(io(dir))?;
        f.read_exact(&mut block).map_err(io(dir))?;
        if let Some(i) = block.iter().rposition(|&b| b == b'\n') {
            keep = start + i as u64 + 1;
            break;
        }
        end = start;
    }
    if keep != len {
        f.set_len(keep).map_err(io(dir))?;
    }
    f.seek(SeekFrom::End(0)).map_err(io(dir))?;
    Ok(f)
}

/// Drops the lines of the shard file `path` (open and locked as
/// [`open_for_append`] left it) whose record `drop` picks, so that those
/// cases are missing again; returns the handle to append to and the
/// records dropped. The other lines are kept byte for byte. The file is
/// replaced whole, by rename: a kill part-way leaves the old file or the
/// new one, never half of each. The new file is locked before it takes
/// the old one's place, so the shard stays locked throughout.
pub fn drop_records(
    dir: &Path,
    path: &Path,
    sweep_id: &str,
    mut file: std::fs::File,
    mut drop: impl FnMut(&CaseRecord) -> bool,
) -> Result<(std::fs::File, Vec<CaseRecord>), SweepError> {
    use std::io::Write;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned());
    // A leading dot: never taken for a shard file (`for_each_record`).
    let tmp = dir.join(format!(".{}.rewrite", name.unwrap_or_default()));
    let write = |source| SweepError::ResultsWrite {
        action: "writing",
        path: tmp.clone(),
        source,
    };
    // One left by a run killed here is stale: this run holds the shard's lock.
    match std::fs::remove_file(&tmp) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(write(e)),
        _ => {}
    }
    // The new file is begun at the first line dropped, with the bytes
    // before it, and the kept lines after it stream on: a shard file may
    // hold hundreds of megabytes of records, and `--refly` picking nothing
    // (the usual case on a shard whose hosts held) copies none of them.
    let begin = |prefix_bytes: u64| -> Result<std::io::BufWriter<std::fs::File>, SweepError> {
        let mut new = std::fs::OpenOptions::new()
            .read(true)
            .append(true)
            .create_new(true)
            .open(&tmp)
            .map_err(write)?;
        // As `open_for_append`: a file system without locks runs unlocked.
        let _ = new.try_lock();
        let mut old = std::fs::File::open(path).map_err(io(dir))?;
        let copied = std::io::copy(&mut (&mut old).take(prefix_bytes), &mut new).map_err(write)?;
        if copied != prefix_bytes {
            return Err(write(std::io::ErrorKind::UnexpectedEof.into()));
        }
        Ok(std::io::BufWriter::new(new))
    };
    let mut kept = None;
    let mut dropped = Vec::new();
    let mut offset = 0;
    let read = file
        .seek(SeekFrom::Start(0))
        .map_err(io(dir))
        .and_then(|_| {
            read_lines(
                dir,
                path,
                &mut std::io::BufReader::new(&mut file),
                sweep_id,
                |line, record| {
                    match (record, &mut kept) {
                        (Some(r), k) if drop(&r) => {
                            if k.is_none() {
                                *k = Some(begin(offset)?);
                            }
                            dropped.push(r);
                        }
                        (_, Some(k)) => k.write_all(line).map_err(write)?,
                        (_, None) => {}
                    }
                    offset += line.len() as u64;
                    Ok(())
                },
            )
        });
    let written = read.and_then(|()| {
        kept.map(|k| k.into_inner().map_err(|e| write(e.into_error())))
            .transpose()
    });
    let mut new = match written {
        Ok(Some(new)) => new,
        // Nothing to drop, or no new file to be had: the old one stands.
        other => {
            let _ = std::fs::remove_file(&tmp);
            other?;
            file.seek(SeekFrom::End(0)).map_err(io(dir))?;
            return Ok((file, dropped));
        }
    };
    new.sync_all().map_err(write)?;
    std::fs::rename(&tmp, path).map_err(|source| SweepError::ResultsWrite {
        action: "writing",
        path: path.to_path_buf(),
        source,
    })?;
    new.seek(SeekFrom::End(0)).map_err(io(dir))?;
    Ok((new, dropped))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    fn record(case: u64) -> CaseRecord {
        CaseRecord {
            sweep_id: "abc".into(),
            case,
            shard: "0/1".into(),
            values: serde_json::Map::new(),
            stop: "completed".into(),
            message: "completed".into(),
            pass: true,
            failures: vec![],
            metrics: serde_json::Value::Null,
            trim: serde_json::Value::Null,
            log: None,
            wall_s: 0.5,
        }
    }

    /// A shard file of one whole line (returned) and the cut-off start of
    /// another, as a kill leaves it.
    fn cut_shard_file() -> (tempfile::TempDir, PathBuf, String) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("shard-0-of-1.jsonl");
        let line = serde_json::to_string(&record(0)).unwrap();
        std::fs::write(&path, format!("{line}\n{}", &line[..20])).unwrap();
        (dir, path, line)
    }

    #[test]
    fn a_cut_off_line_is_no_result_and_is_cut_before_appending() {
        let (dir, path, _) = cut_shard_file();
        let got = read_records(dir.path(), "abc").unwrap();
        assert_eq!(got, vec![record(0)]);
        let mut f = open_for_append(dir.path(), &path).unwrap();
        writeln!(f, "{}", serde_json::to_string(&record(1)).unwrap()).unwrap();
        let got = read_records(dir.path(), "abc").unwrap();
        assert_eq!(got, vec![record(0), record(1)]);
        assert!(read_records(dir.path(), "other").is_err());
    }

    #[test]
    fn shard_files_are_read_within_bounds() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("shard-0-of-1.jsonl");
        std::os::unix::fs::symlink("/dev/zero", &path).unwrap();
        let e = read_records(dir.path(), "abc").unwrap_err().to_string();
        assert!(e.contains("not a regular file"), "{e}");
        let e = open_for_append(dir.path(), &path).unwrap_err().to_string();
        assert!(e.contains("not a regular file"), "{e}");
        std::fs::remove_file(&path).unwrap();
        let line = serde_json::to_string(&record(0)).unwrap();
        let long = "x".repeat(MAX_RECORD_BYTES as usize + 1);
        std::fs::write(&path, format!("{line}\n{long}\n")).unwrap();
        let e = read_records(dir.path(), "abc").unwrap_err().to_string();
        assert!(e.contains("line 2 is longer than"), "{e}");
        // A cut-off tail longer than one block back is found and cut.
        let tail = "y".repeat(3 * TAIL_BLOCK_BYTES as usize);
        std::fs::write(&path, format!("{line}\n{tail}")).unwrap();
        assert_eq!(read_records(dir.path(), "abc").unwrap(), vec![record(0)]);
        drop(open_for_append(dir.path(), &path).unwrap());
        assert_eq!(std::fs::read_to_string(&path).unwrap(), format!("{line}\n"));
    }

    #[test]
    fn a_shard_file_open_for_appending_is_refused_to_a_second_writer() {
        let (dir, path, line) = cut_shard_file();
        let first = open_for_append(dir.path(), &path).unwrap();
        // The second must neither open it nor cut what the first writes.
        let mut writer = &first;
        write!(writer, "{}", &line[..10]).unwrap();
        let e = open_for_append(dir.path(), &path).unwrap_err().to_string();
        assert!(e.contains("locked by another run of this shard"), "{e}");
        assert_eq!(
            std::fs::read_to_string(&path).unwrap(),
            format!("{line}\n{}", &line[..10])
        );
        drop(first);
        drop(open_for_append(dir.path(), &path).unwrap());
        assert_eq!(std::fs::read_to_string(&path).unwrap(), format!("{line}\n"));
    }

    #[test]
    fn dropped_lines_go_and_the_rest_stay_byte_for_byte_under_the_lock() {
        let (dir, path, line0) = cut_shard_file();
        let failed = |case| CaseRecord {
            stop: "host_exited".into(),
            pass: false,
            ..record(case)
        };
        let f = open_for_append(dir.path(), &path).unwrap();
        let mut writer = &f;
        for r in [failed(1), record(2), failed(3)] {
            writeln!(writer, "{}", serde_json::to_string(&r).unwrap()).unwrap();
        }
        let before = std::fs::read_to_string(&path).unwrap();
        // Picking nothing leaves the file as it is.
        let (f, none) = drop_records(dir.path(), &path, "abc", f, |_| false).unwrap();
        assert!(none.is_empty());
        assert_eq!(std::fs::read_to_string(&path).unwrap(), before);
        let (f, dropped) =
            drop_records(dir.path(), &path, "abc", f, |r| r.stop == "host_exited").unwrap();
        assert_eq!(dropped, vec![failed(1), failed(3)]);
        let line2 = serde_json::to_string(&record(2)).unwrap();
        assert_eq!(
            std::fs::read_to_string(&path).unwrap(),
            format!("{line0}\n{line2}\n")
        );
        assert_eq!(
            read_records(dir.path(), "abc").unwrap(),
            vec![record(0), record(2)]
        );
        // The handle appends to the new file, which is still locked.
        let e = open_for_append(dir.path(), &path).unwrap_err().to_string();
        assert!(e.contains("locked by another run of this shard"), "{e}");
        let mut writer = &f;
        writeln!(writer, "{}", serde_json::to_string(&record(1)).unwrap()).unwrap();
        let got = read_records(dir.path(), "abc").unwrap();
        assert_eq!(got, vec![record(0), record(2), record(1)]);
        // Only the shard file is left: no rewrite file beside it.
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, vec![path.file_name().unwrap().to_owned()]);
        // A line of another sweep is refused, naming the file and line.
        drop(f);
        std::fs::write(&path, format!("{line0}\n")).unwrap();
        let f = open_for_append(dir.path(), &path).unwrap();
        let e = drop_records(dir.path(), &path, "other", f, |_| true)
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 1: a case of sweep"), "{e}");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn a_drop_at_the_first_line_or_none_copies_nothing_before_it() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("shard-0-of-1.jsonl");
        let failed = CaseRecord {
            stop: "timeout".into(),
            ..record(0)
        };
        let line = |r: &CaseRecord| serde_json::to_string(r).unwrap();
        std::fs::write(&path, format!("{}\n{}\n", line(&failed), line(&record(1)))).unwrap();
        let f = open_for_append(dir.path(), &path).unwrap();
        let (f, dropped) =
            drop_records(dir.path(), &path, "abc", f, |r| r.stop == "timeout").unwrap();
        assert_eq!(dropped, vec![failed]);
        assert_eq!(
            std::fs::read_to_string(&path).unwrap(),
            format!("{}\n", line(&record(1)))
        );
        let (_, none) = drop_records(dir.path(), &path, "abc", f, |r| r.stop == "timeout").unwrap();
        assert!(none.is_empty());
        assert_eq!(
            std::fs::read_to_string(&path).unwrap(),
            format!("{}\n", line(&record(1)))
        );
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn a_directory_of_another_sweep_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let plan = PlanRecord {
            format: RESULTS_FORMAT.into(),
            sweep_id: "1".into(),
            name: "a".into(),
            sweep_file: "a.toml".into(),
            cases: 3,
            axes: vec![],
            criteria: serde_json::Value::Null,
        };
        write_plan(dir.path(), &plan).unwrap();
        write_plan(dir.path(), &plan).unwrap();
        assert_eq!(read_plan(dir.path()).unwrap(), plan);
        let other = PlanRecord {
            sweep_id: "2".into(),
            ..plan
        };
        let e = write_plan(dir.path(), &other).unwrap_err().to_string();
        assert!(e.contains("not of"), "{e}");
    }

    #[test]
    fn a_plan_of_more_cases_than_a_sweep_can_have_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let plan = |cases| {
            serde_json::json!({"format": RESULTS_FORMAT, "sweep_id": "1", "name": "a",
                "sweep_file": "a.toml", "cases": cases, "axes": [], "criteria": null})
            .to_string()
        };
        let path = dir.path().join(PLAN_FILE);
        std::fs::write(&path, plan(MAX_CASES)).unwrap();
        assert_eq!(read_plan(dir.path()).unwrap().cases, MAX_CASES);
        for cases in [MAX_CASES + 1, u64::MAX] {
            std::fs::write(&path, plan(cases)).unwrap();
            let e = read_plan(dir.path()).unwrap_err().to_string();
            assert!(e.contains("more than a sweep can have"), "{e}");
        }
        std::fs::remove_file(&path).unwrap();
        std::fs::create_dir(&path).unwrap();
        let e = read_plan(dir.path()).unwrap_err().to_string();
        assert!(e.contains("not a regular file"), "{e}");
    }
}
