//! Shards merged into one sweep report: `sweep.md`, `sweep.json` and SVG
//! figures (pass/fail over each pair of numeric axes, each run's metrics
//! against each numeric axis).
//!
//! # `sweep.json` (`heli-sweep-report/1`)
//!
//! `{"format", "sweep_id", "name", "sweep_file", "cases" (the sweep's),
//! "ran", "passed", "failed": [case...], "missing": [case...],
//! "duplicates" (cases found in more than one shard file; the first is
//! kept), "axes", "criteria" (as in `plan.json`), "figures": [file...],
//! "results": [one case line each, see [`super::record`], by case]}`.

use super::file::SweepError;
use super::record::{for_each_record, read_plan, AxisRecord, CaseRecord, PlanRecord, ShardFile};
use super::value::{plot_position, Scalar};
use crate::plot::{render, Figure, LineStyle, Panel, PlotError, Series, MAX_PANELS};
use serde_json::Value;
use std::cell::RefCell;
use std::collections::HashMap;
use std::fmt::Write;
use std::path::{Path, PathBuf};

pub const REPORT_FORMAT: &str = "heli-sweep-report/1";
/// Failing cases listed one by one in `sweep.md` (all are in `sweep.json`).
const MD_FAILURES: usize = 50;
/// Failing cases listed in another report's section ([`summary_markdown`]).
const SUMMARY_FAILURES: usize = 10;

/// The cases of one sweep gathered from its results directories.
///
/// Each case is kept as a [`Summary`] of what the tables and figures
/// need, a few hundred bytes; its whole record (a few kilobytes, some
/// 13 KB as a JSON tree) stays in its shard file, where `sweep.json` and
/// the failing-case tables read it again. A report of 200,000 cases peaks
/// at some 130 MB, where holding the records took 2.6 GB.
#[derive(Debug, Clone)]
pub struct Merged {
    pub plan: PlanRecord,
    /// One per case that ran, by case.
    cases: Vec<Summary>,
    /// The cases failing the criteria, by case.
    pub failed: Vec<u64>,
    pub missing: Vec<u64>,
    pub duplicates: usize,
    /// The shard files, as (results directory, file).
    files: Vec<(PathBuf, PathBuf)>,
    /// Per axis of the plan: the distinct values of a grid axis, by the
    /// order they were read in (none for a random axis).
    grid_values: Vec<Vec<Value>>,
    /// The (state, unit) pairs the runs' metrics name, as they read.
    states: Vec<(Option<String>, Option<String>)>,
}

/// What the report needs of one case.
#[derive(Debug, Clone)]
struct Summary {
    case: u64,
    pass: bool,
    /// Where its line is: an index in [`Merged::files`] and a byte offset.
    file: u32,
    offset: u64,
    /// Per axis of the plan: the value's plot position (None: not numeric)
    /// and, on a grid axis, its index in [`Merged::grid_values`].
    axes: Box<[(Option<f64>, u32)]>,
    /// The entries of the metrics' `states` list (None: there is none):
    /// an index in [`Merged::states`], the settling time and the peak
    /// (NaN when absent, e.g. not settled).
    metrics: Option<Box<[(u32, f64, f64)]>>,
}

impl Merged {
    /// How many cases ran.
    pub fn ran(&self) -> usize {
        self.cases.len()
    }

    /// How many of them pass the criteria.
    pub fn passed(&self) -> usize {
        self.cases.len() - self.failed.len()
    }

    /// The whole records of the first `limit` failing cases, by case.
    fn failing_records(&self, limit: usize) -> Result<Vec<CaseRecord>, SweepError> {
        let mut readers = self.readers();
        self.cases
            .iter()
            .filter(|s| !s.pass)
            .take(limit)
            .map(|s| readers.record(s))
            .collect()
    }

    fn readers(&self) -> Readers<'_> {
        Readers {
            files: self
                .files
                .iter()
                .map(|(dir, path)| ShardFile::new(dir, path))
                .collect(),
            open: Vec::new(),
            sweep_id: &self.plan.sweep_id,
        }
    }
}

/// Shard files held open at once while records are read back. Cases
/// interleave across shards (case i is in shard i mod N), so reading them
/// in case order visits every file in turn, and a merge of thousands of
/// Slurm shards would run out of file descriptors (1,024 is a common
/// limit) if each stayed open.
const MAX_OPEN_SHARD_FILES: usize = 64;

/// The shard files a report reads records back from, at most
/// [`MAX_OPEN_SHARD_FILES`] open: the one opened last closes first. Case
/// order visits the shards in turn, and closing the one opened longest
/// ago would close each file just before it is needed again; this way
/// all but one stay open.
struct Readers<'a> {
    files: Vec<ShardFile>,
    /// Indices in `files` of the open ones, in the order opened.
    open: Vec<usize>,
    sweep_id: &'a str,
}

impl Readers<'_> {
    fn record(&mut self, s: &Summary) -> Result<CaseRecord, SweepError> {
        let i = s.file as usize;
        if !self.files[i].is_open() {
            if self.open.len() >= MAX_OPEN_SHARD_FILES {
                if let Some(last) = self.open.pop() {
                    self.files[last].close();
                }
            }
            self.open.push(i);
        }
        self.files[i].record_at(s.offset, s.case, self.sweep_id)
    }
}

/// Builds [`Merged`] while the shard files are read.
struct Gather {
    /// The plot unit of each axis of the plan.
    units: Vec<Option<Scalar>>,
    grid_index: Vec<HashMap<String, u32>>,
    grid_values: Vec<Vec<Value>>,
    state_index: HashMap<(Option<String>, Option<String>), u32>,
    states: Vec<(Option<String>, Option<String>)>,
}

impl Gather {
    fn new(plan: &PlanRecord) -> Self {
        Gather {
            units: plan.axes.iter().map(unit_scalar).collect(),
            grid_index: vec![HashMap::new(); plan.axes.len()],
            grid_values: vec![Vec::new(); plan.axes.len()],
            state_index: HashMap::new(),
            states: Vec::new(),
        }
    }

    fn summary(&mut self, plan: &PlanRecord, r: &CaseRecord, file: u32, offset: u64) -> Summary {
        let axes = plan
            .axes
            .iter()
            .enumerate()
            .map(|(i, a)| {
                let v = r.values.get(&a.path).unwrap_or(&Value::Null);
                let grid = if a.kind == "grid" {
                    // Keyed by the value's JSON text: Value has no hash.
                    intern(
                        &mut self.grid_index[i],
                        &mut self.grid_values[i],
                        v.to_string(),
                        || v.clone(),
                    )
                } else {
                    0
                };
                (position(v, self.units[i].as_ref()), grid)
            })
            .collect();
        let metrics = r
            .metrics
            .get("states")
            .and_then(Value::as_array)
            .map(|list| {
                list.iter()
                    .map(|s| {
                        let text = |key| s.get(key).and_then(Value::as_str).map(str::to_string);
                        let key = (text("state"), text("unit"));
                        let id =
                            intern(&mut self.state_index, &mut self.states, key.clone(), || key);
                        let number = |key| s.get(key).and_then(Value::as_f64).unwrap_or(f64::NAN);
                        (id, number("settling_time_s"), number("peak_abs"))
                    })
                    .collect()
            });
        Summary {
            case: r.case,
            pass: r.pass,
            file,
            offset,
            axes,
            metrics,
        }
    }
}

/// The index of `key` in `values`, pushing `value()` the first time the
/// key is seen (`index` maps the keys seen to their indices).
fn intern<K: std::hash::Hash + Eq, V>(
    index: &mut HashMap<K, u32>,
    values: &mut Vec<V>,
    key: K,
    value: impl FnOnce() -> V,
) -> u32 {
    *index.entry(key).or_insert_with(|| {
        values.push(value());
        (values.len() - 1) as u32
    })
}

/// Reads every directory's results; all must belong to one sweep. A case
/// found more than once is kept as first read (directories in the order
/// given, shard files by name).
pub fn merge(dirs: &[PathBuf]) -> Result<Merged, SweepError> {
    let mut plan: Option<PlanRecord> = None;
    let mut gather: Option<Gather> = None;
    let mut cases: Vec<Summary> = Vec::new();
    let mut files: Vec<(PathBuf, PathBuf)> = Vec::new();
    for dir in dirs {
        let p = read_plan(dir)?;
        if let Some(first) = &plan {
            if first.sweep_id != p.sweep_id {
                return Err(SweepError::Results {
                    dir: dir.clone(),
                    problem: format!(
                        "holds sweep {:?} ({}), the first directory sweep {:?} ({})",
                        p.name, p.sweep_id, first.name, first.sweep_id
                    ),
                });
            }
        }
        let p = plan.get_or_insert(p);
        let g = gather.get_or_insert_with(|| Gather::new(p));
        let mut out_of_range = None;
        for_each_record(dir, &p.sweep_id, |r, file, offset| {
            if r.case >= p.cases {
                out_of_range.get_or_insert(r.case);
                return;
            }
            if files.last().is_none_or(|(_, f)| f != file) {
                files.push((dir.clone(), file.to_path_buf()));
            }
            let index = (files.len() - 1) as u32;
            cases.push(g.summary(p, &r, index, offset));
        })?;
        if let Some(case) = out_of_range {
            return Err(SweepError::Results {
                dir: dir.clone(),
                problem: format!("case {case} of a sweep of {} cases", p.cases),
            });
        }
    }
    let (Some(plan), Some(gather)) = (plan, gather) else {
        return Err(SweepError::Results {
            dir: PathBuf::from("."),
            problem: "no results directory given".into(),
        });
    };
    // Stable: of one case's lines, the first read stays first.
    cases.sort_by_key(|s| s.case);
    let read = cases.len();
    cases.dedup_by_key(|s| s.case);
    let mut missing = Vec::new();
    let mut next = 0;
    for s in &cases {
        missing.extend(next..s.case);
        next = s.case + 1;
    }
    missing.extend(next..plan.cases);
    Ok(Merged {
        failed: cases.iter().filter(|s| !s.pass).map(|s| s.case).collect(),
        duplicates: read - cases.len(),
        plan,
        cases,
        missing,
        files,
        grid_values: gather.grid_values,
        states: gather.states,
    })
}

/// The files a report wrote.
#[derive(Debug, Clone)]
pub struct ReportFiles {
    pub markdown: PathBuf,
    pub json: PathBuf,
    pub figures: Vec<PathBuf>,
}

/// Writes `sweep.md`, `sweep.json` and the figures into `out`.
pub fn write_report(m: &Merged, out: &Path) -> Result<ReportFiles, SweepError> {
    let io = |source| SweepError::ResultsIo {
        dir: out.to_path_buf(),
        source,
    };
    std::fs::create_dir_all(out).map_err(io)?;
    let mut figures = Vec::new();
    for (name, figure) in figures_of(m) {
        let path = out.join(&name);
        // Writing is the machine's failure (exit 3); a figure that cannot
        // be drawn is the results' (exit 2).
        render(&figure, &path).map_err(|e| match e {
            PlotError::Write { path, source } => SweepError::ResultsWrite {
                action: "writing",
                path,
                source,
            },
            e => SweepError::Results {
                dir: out.to_path_buf(),
                problem: format!("figure {name}: {e}"),
            },
        })?;
        figures.push(path);
    }
    let names: Vec<String> = figures
        .iter()
        .filter_map(|p| p.file_name().map(|n| n.to_string_lossy().into_owned()))
        .collect();
    let json_path = out.join("sweep.json");
    write_json(m, &names, &json_path)?;
    let md_path = out.join("sweep.md");
    let md = to_markdown(m, &names)?;
    std::fs::write(&md_path, md).map_err(|source| SweepError::ResultsWrite {
        action: "writing",
        path: md_path.clone(),
        source,
    })?;
    Ok(ReportFiles {
        markdown: md_path,
        json: json_path,
        figures,
    })
}

/// `sweep.json` (module doc).
fn write_json(m: &Merged, figures: &[String], path: &Path) -> Result<(), SweepError> {
    // The keys in order, as a JSON object prints them (serde_json sorts).
    #[derive(serde::Serialize)]
    struct Report<'a> {
        axes: Value,
        cases: u64,
        criteria: &'a Value,
        duplicates: usize,
        failed: &'a [u64],
        figures: &'a [String],
        format: &'static str,
        missing: &'a [u64],
        name: &'a str,
        passed: usize,
        ran: usize,
        results: Results<'a>,
        sweep_file: &'a Path,
        sweep_id: &'a str,
    }
    // Each record is read again from its shard file and goes through a
    // JSON object of its own, for its keys in that order too, one at a
    // time: the report never holds them all. A shard file that cannot be
    // read back is kept here, to be told from a failed write.
    struct Results<'a> {
        m: &'a Merged,
        read_error: RefCell<Option<SweepError>>,
    }
    impl serde::Serialize for Results<'_> {
        fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            use serde::ser::{Error, SerializeSeq};
            let mut readers = self.m.readers();
            let mut seq = s.serialize_seq(Some(self.m.cases.len()))?;
            for c in &self.m.cases {
                let r = match readers.record(c) {
                    Ok(r) => r,
                    Err(e) => {
                        let message = e.to_string();
                        *self.read_error.borrow_mut() = Some(e);
                        return Err(S::Error::custom(message));
                    }
                };
                seq.serialize_element(&serde_json::to_value(r).map_err(S::Error::custom)?)?;
            }
            seq.end()
        }
    }
    let written = |source| SweepError::ResultsWrite {
        action: "writing",
        path: path.to_path_buf(),
        source,
    };
    let report = Report {
        axes: serde_json::to_value(&m.plan.axes).map_err(|e| written(e.into()))?,
        cases: m.plan.cases,
        criteria: &m.plan.criteria,
        duplicates: m.duplicates,
        failed: &m.failed,
        figures,
        format: REPORT_FORMAT,
        missing: &m.missing,
        name: &m.plan.name,
        passed: m.passed(),
        ran: m.ran(),
        results: Results {
            m,
            read_error: RefCell::new(None),
        },
        sweep_file: &m.plan.sweep_file,
        sweep_id: &m.plan.sweep_id,
    };
    let write = || -> std::io::Result<()> {
        let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
        serde_json::to_writer_pretty(&mut out, &report)?;
        std::io::Write::write_all(&mut out, b"\n")?;
        std::io::Write::flush(&mut out)
    };
    write().map_err(|e| match report.results.read_error.take() {
        Some(read) => read,
        None => written(e),
    })
}

/// A short section for another report (the study's): the counts, the
/// failing cases' values, and a link to the full report at `link`.
pub fn summary_markdown(m: &Merged, link: &str) -> Result<String, SweepError> {
    let mut md = format!(
        "\n## Sweep `{}`\n\n{} cases ({} axes): {} ran, {} passed, {} failed, {} missing. Criteria: `{}`. Full report: [{link}]({link}).\n",
        m.plan.name,
        m.plan.cases,
        m.plan.axes.len(),
        m.ran(),
        m.passed(),
        m.failed.len(),
        m.missing.len(),
        m.plan.criteria
    );
    for r in m.failing_records(SUMMARY_FAILURES)? {
        let _ = writeln!(
            md,
            "- case {}: {} ({})",
            r.case,
            r.failures.join("; "),
            values_text(&r)
        );
    }
    if m.failed.len() > SUMMARY_FAILURES {
        let _ = writeln!(md, "- and {} more", m.failed.len() - SUMMARY_FAILURES);
    }
    Ok(md)
}

/// `0-9, 12, 14-15`.
pub fn ranges(cases: &[u64]) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut i = 0;
    while i < cases.len() {
        let mut j = i;
        while j + 1 < cases.len() && cases[j + 1] == cases[j] + 1 {
            j += 1;
        }
        out.push(if i == j {
            cases[i].to_string()
        } else {
            format!("{}-{}", cases[i], cases[j])
        });
        i = j + 1;
    }
    out.join(", ")
}

fn values_text(r: &CaseRecord) -> String {
    r.values
        .iter()
        .map(|(k, v)| format!("{k} = {v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn to_markdown(m: &Merged, figures: &[String]) -> Result<String, SweepError> {
    let mut md = String::new();
    let _ = writeln!(md, "# Sweep `{}`\n", m.plan.name);
    let _ = writeln!(
        md,
        "Sweep file `{}`, id `{}`: {} cases; {} ran, {} passed, {} failed, {} missing.\n",
        m.plan.sweep_file.display(),
        m.plan.sweep_id,
        m.plan.cases,
        m.ran(),
        m.passed(),
        m.failed.len(),
        m.missing.len()
    );
    let _ = writeln!(md, "Criteria: `{}`.\n", m.plan.criteria);
    if m.duplicates > 0 {
        let _ = writeln!(
            md,
            "{} cases were found in more than one shard file; the first was kept.\n",
            m.duplicates
        );
    }
    if !m.missing.is_empty() {
        let _ = writeln!(md, "## Missing cases\n\n{}\n", ranges(&m.missing));
    }
    let _ = writeln!(md, "## Axes\n");
    let _ = writeln!(
        md,
        "| axis | kind | values flown | passed |\n|---|---|---|---|"
    );
    for (i, a) in m.plan.axes.iter().enumerate() {
        let _ = writeln!(md, "{}", axis_row(m, i, a));
    }
    if !m.failed.is_empty() {
        let _ = writeln!(md, "\n## Failing cases\n");
        let _ = writeln!(md, "| case | values | stop | why |\n|---|---|---|---|");
        for r in m.failing_records(MD_FAILURES)? {
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} |",
                r.case,
                values_text(&r).replace('|', "\\|"),
                r.stop,
                r.failures.join("; ").replace('|', "\\|")
            );
        }
        if m.failed.len() > MD_FAILURES {
            let _ = writeln!(
                md,
                "\n{} more in `sweep.json`.",
                m.failed.len() - MD_FAILURES
            );
        }
    }
    if !figures.is_empty() {
        let _ = writeln!(md, "\n## Figures\n");
        for f in figures {
            let _ = writeln!(md, "![{f}]({f})\n");
        }
    }
    Ok(md)
}

/// Axis `i` (`a`): a grid axis's pass counts per value, in the order the
/// cases first fly them; a random axis's range flown.
fn axis_row(m: &Merged, i: usize, a: &AxisRecord) -> String {
    if a.kind == "grid" {
        // (value index, cases, passed), by first case.
        let mut per: Vec<(u32, usize, usize)> = Vec::new();
        let mut slot: Vec<Option<usize>> = vec![None; m.grid_values[i].len()];
        for s in &m.cases {
            let v = s.axes[i].1;
            let k = *slot[v as usize].get_or_insert_with(|| {
                per.push((v, 0, 0));
                per.len() - 1
            });
            per[k].1 += 1;
            per[k].2 += usize::from(s.pass);
        }
        let text: Vec<String> = per
            .iter()
            .map(|(v, n, p)| format!("{}: {p}/{n}", m.grid_values[i][*v as usize]))
            .collect();
        format!(
            "| `{}` | grid | {} | {} |",
            a.path,
            per.len(),
            text.join(", ")
        )
    } else {
        let xs = || m.cases.iter().filter_map(|s| s.axes[i].0);
        let range = match (xs().reduce(f64::min), xs().reduce(f64::max)) {
            (Some(lo), Some(hi)) => format!(
                "{lo} to {hi}{}",
                a.unit.as_ref().map_or(String::new(), |u| format!(" {u}"))
            ),
            _ => "non-numeric".into(),
        };
        format!(
            "| `{}` | random | {} | {}/{} |",
            a.path,
            range,
            m.passed(),
            m.ran()
        )
    }
}

/// The scalar an axis's values are plotted against (its unit, or a bare number).
fn unit_scalar(a: &AxisRecord) -> Option<Scalar> {
    let v = match &a.unit {
        Some(u) => toml::Value::String(format!("1 {u}")),
        None => toml::Value::Float(1.0),
    };
    Scalar::from_toml(&v).ok()
}

/// A value's position on its axis (None: not numeric).
fn position(v: &Value, unit: Option<&Scalar>) -> Option<f64> {
    let t = match v {
        Value::Number(n) if n.is_i64() => toml::Value::Integer(n.as_i64()?),
        Value::Number(n) => toml::Value::Float(n.as_f64()?),
        Value::String(s) => toml::Value::String(s.clone()),
        _ => return None,
    };
    plot_position(&t, unit?)
}

fn axis_label(a: &AxisRecord) -> String {
    match &a.unit {
        Some(u) => format!("{} [{u}]", a.path),
        None => a.path.clone(),
    }
}

/// Passing and failing cases as two marker series.
fn pass_fail_series(points: Vec<(f64, f64, bool)>) -> Vec<Series> {
    [(true, "pass", 2), (false, "fail", 1)]
        .into_iter()
        .map(|(pass, label, run)| {
            let (t_s, y): (Vec<f64>, Vec<f64>) = points
                .iter()
                .filter(|p| p.2 == pass)
                .map(|p| (p.0, p.1))
                .unzip();
            Series {
                label: label.into(),
                run,
                style: LineStyle::Markers,
                t_s,
                y,
            }
        })
        .collect()
}

/// The numeric axes (every case's value has a plot position), by index
/// in the plan.
fn numeric_axes(m: &Merged) -> Vec<(usize, &AxisRecord)> {
    m.plan
        .axes
        .iter()
        .enumerate()
        .filter(|(i, _)| !m.cases.is_empty() && m.cases.iter().all(|s| s.axes[*i].0.is_some()))
        .collect()
}

/// `pass-fail.svg` (a panel per pair of numeric axes) and one
/// `metrics-K.svg` per numeric axis K (settling time and peak of each state).
fn figures_of(m: &Merged) -> Vec<(String, Figure)> {
    let axes = numeric_axes(m);
    let pos = |s: &Summary, i: usize| s.axes[i].0.unwrap_or(f64::NAN);
    let mut out = Vec::new();
    let mut pairs = Vec::new();
    for (k, &(i, a)) in axes.iter().enumerate() {
        for &(j, b) in &axes[k + 1..] {
            pairs.push(Panel {
                title: format!("{} × {}", a.path, b.path),
                x_label: axis_label(a),
                y_label: axis_label(b),
                series: pass_fail_series(
                    m.cases
                        .iter()
                        .map(|s| (pos(s, i), pos(s, j), s.pass))
                        .collect(),
                ),
            });
        }
    }
    pairs.truncate(MAX_PANELS);
    if !pairs.is_empty() {
        out.push((
            "pass-fail.svg".to_string(),
            Figure::new(
                format!("{}: pass/fail over each pair of axes", m.plan.name),
                pairs,
            ),
        ));
    }
    let metrics = metric_names(m);
    for (k, &(i, a)) in axes.iter().enumerate() {
        let mut panels: Vec<Panel> = metrics
            .iter()
            .map(|metric| Panel {
                title: format!("{} of {}", metric.label, metric.state),
                x_label: axis_label(a),
                y_label: format!("{} {} [{}]", metric.state, metric.label, metric.unit),
                series: pass_fail_series(
                    m.cases
                        .iter()
                        .map(|s| (pos(s, i), metric.of(m, s), s.pass))
                        .collect(),
                ),
            })
            .collect();
        panels.truncate(MAX_PANELS);
        if !panels.is_empty() {
            out.push((
                format!("metrics-{k}.svg"),
                Figure::new(
                    format!("{}: metrics against {}", m.plan.name, a.path),
                    panels,
                ),
            ));
        }
    }
    out
}

/// A metric plotted: the settling time or the peak of one state.
struct MetricName {
    state: String,
    unit: String,
    label: &'static str,
    peak: bool,
}

impl MetricName {
    /// Its value in case `s` (NaN when absent): from the first entry of
    /// the state's name.
    fn of(&self, m: &Merged, s: &Summary) -> f64 {
        s.metrics
            .iter()
            .flatten()
            .find(|(id, _, _)| m.states[*id as usize].0.as_deref() == Some(self.state.as_str()))
            .map_or(
                f64::NAN,
                |&(_, settling, peak)| if self.peak { peak } else { settling },
            )
    }
}

/// The settling time and peak of every state that the first case with
/// metrics reports.
fn metric_names(m: &Merged) -> Vec<MetricName> {
    let Some(states) = m.cases.iter().find_map(|s| s.metrics.as_ref()) else {
        return vec![];
    };
    let mut out = Vec::new();
    for &(id, _, _) in states.iter() {
        let (name, unit) = &m.states[id as usize];
        let state = name.clone().unwrap_or_else(|| "?".into());
        out.push(MetricName {
            state: state.clone(),
            unit: "s".into(),
            label: "settling time",
            peak: false,
        });
        out.push(MetricName {
            state,
            unit: unit.clone().unwrap_or_default(),
            label: "peak |error|",
            peak: true,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::sweep::record::{write_plan, RESULTS_FORMAT};
    use serde_json::json;

    fn record(case: u64, pass: bool, a: f64, wall_s: f64) -> CaseRecord {
        CaseRecord {
            sweep_id: "s".into(),
            case,
            shard: "0/2".into(),
            values: json!({"a": a, "b": "1 mph"}).as_object().unwrap().clone(),
            stop: "completed".into(),
            message: "completed".into(),
            pass,
            failures: if pass {
                vec![]
            } else {
                vec!["u too far".into()]
            },
            metrics: json!({"states": [{"state": "u", "unit": "m/s",
                "settling_time_s": a, "peak_abs": 2.0 * a}]}),
            trim: Value::Null,
            log: None,
            wall_s,
        }
    }

    fn write_shard(dir: &Path, name: &str, records: &[CaseRecord]) {
        let text: String = records
            .iter()
            .map(|r| serde_json::to_string(r).unwrap() + "\n")
            .collect();
        std::fs::write(dir.join(name), text).unwrap();
    }

    /// A results directory of 5 cases: 3, 1 and 0 ran, out of order, and
    /// case 1 twice (wall_s 1 read first, then 9).
    fn results() -> (tempfile::TempDir, Vec<CaseRecord>) {
        let dir = tempfile::tempdir().unwrap();
        let axis = |path: &str, kind: &str, unit: Option<&str>| AxisRecord {
            path: path.into(),
            kind: kind.into(),
            unit: unit.map(str::to_string),
        };
        let plan = PlanRecord {
            format: RESULTS_FORMAT.into(),
            sweep_id: "s".into(),
            name: "t".into(),
            sweep_file: "t.toml".into(),
            cases: 5,
            axes: vec![axis("a", "grid", None), axis("b", "random", Some("mph"))],
            criteria: Value::Null,
        };
        write_plan(dir.path(), &plan).unwrap();
        let kept = vec![
            record(0, true, 0.5, 1.0),
            record(1, false, 0.25, 1.0),
            record(3, true, 0.5, 1.0),
        ];
        write_shard(
            dir.path(),
            "shard-0-of-2.jsonl",
            &[kept[2].clone(), kept[1].clone()],
        );
        let again = record(1, false, 0.25, 9.0);
        write_shard(dir.path(), "shard-1-of-2.jsonl", &[kept[0].clone(), again]);
        (dir, kept)
    }

    #[test]
    fn shards_merge_by_case_and_the_records_are_read_back_whole() {
        let (dir, kept) = results();
        let m = merge(&[dir.path().to_path_buf()]).unwrap();
        assert_eq!((m.ran(), m.passed(), m.duplicates), (3, 2, 1));
        assert_eq!(
            (m.failed.as_slice(), m.missing.as_slice()),
            (&[1][..], &[2, 4][..])
        );
        let out = dir.path().join("report");
        write_report(&m, &out).unwrap();
        let report: Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("sweep.json")).unwrap())
                .unwrap();
        let results: Vec<CaseRecord> = serde_json::from_value(report["results"].clone()).unwrap();
        assert_eq!(results, kept);
        let md = std::fs::read_to_string(out.join("sweep.md")).unwrap();
        assert!(
            md.contains("| `a` | grid | 2 | 0.5: 2/2, 0.25: 0/1 |"),
            "{md}"
        );
        assert!(md.contains("| `b` | random | 1 to 1 mph | 2/3 |"), "{md}");
        assert!(
            md.contains("| 1 | a = 0.25, b = \"1 mph\" | completed | u too far |"),
            "{md}"
        );
        let summary = summary_markdown(&m, "x.md").unwrap();
        assert!(summary.contains("- case 1: u too far"), "{summary}");
        // Against the grid axis: the settling time and peak of u.
        let names: Vec<(String, f64)> = metric_names(&m)
            .iter()
            .map(|n| (n.state.clone() + n.label, n.of(&m, &m.cases[1])))
            .collect();
        assert_eq!(
            names,
            [
                ("usettling time".to_string(), 0.25),
                ("upeak |error|".to_string(), 0.5)
            ]
        );
    }

    #[test]
    fn a_shard_file_rewritten_after_the_merge_is_refused() {
        let (dir, _) = results();
        let m = merge(&[dir.path().to_path_buf()]).unwrap();
        write_shard(
            dir.path(),
            "shard-0-of-2.jsonl",
            &[record(1, false, 0.25, 1.0)],
        );
        let e = write_report(&m, &dir.path().join("report")).unwrap_err();
        assert!(matches!(e, SweepError::Results { .. }), "{e:?}");
        assert!(e.to_string().contains("is no longer case"), "{e}");
    }

    #[test]
    fn ranges_collapse_runs() {
        assert_eq!(ranges(&[0, 1, 2, 5, 7, 8]), "0-2, 5, 7-8");
        assert_eq!(ranges(&[]), "");
    }
}
