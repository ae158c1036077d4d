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
use super::record::{read_plan, read_records, AxisRecord, CaseRecord, PlanRecord};
use super::value::{plot_position, Scalar};
use crate::plot::{render, Figure, LineStyle, Panel, PlotError, Series, MAX_PANELS};
use serde_json::Value;
use std::collections::btree_map::{BTreeMap, Entry};
use std::fmt::Write;
use std::path::{Path, PathBuf};

pub const REPORT_FORMAT: &str = "heli-sweep-report/1";
/// Failing cases listed one by one in `sweep.md` (all are in `sweep.json`).
const MD_FAILURES: usize = 50;

/// The cases of one sweep gathered from its results directories.
#[derive(Debug, Clone)]
pub struct Merged {
    pub plan: PlanRecord,
    /// One per case, by case.
    pub records: Vec<CaseRecord>,
    pub missing: Vec<u64>,
    pub duplicates: usize,
}

impl Merged {
    pub fn failed(&self) -> impl Iterator<Item = &CaseRecord> {
        self.records.iter().filter(|r| !r.pass)
    }
}

/// Reads every directory's results; all must belong to one sweep.
pub fn merge(dirs: &[PathBuf]) -> Result<Merged, SweepError> {
    let mut plan: Option<PlanRecord> = None;
    let mut by_case: BTreeMap<u64, CaseRecord> = BTreeMap::new();
    let mut duplicates = 0;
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
        for r in read_records(dir, &p.sweep_id)? {
            if r.case >= p.cases {
                return Err(SweepError::Results {
                    dir: dir.clone(),
                    problem: format!("case {} of a sweep of {} cases", r.case, p.cases),
                });
            }
            match by_case.entry(r.case) {
                Entry::Occupied(_) => duplicates += 1,
                Entry::Vacant(v) => {
                    v.insert(r);
                }
            }
        }
        plan.get_or_insert(p);
    }
    let plan = plan.ok_or_else(|| SweepError::Results {
        dir: PathBuf::from("."),
        problem: "no results directory given".into(),
    })?;
    let missing = (0..plan.cases)
        .filter(|c| !by_case.contains_key(c))
        .collect();
    Ok(Merged {
        plan,
        records: by_case.into_values().collect(),
        missing,
        duplicates,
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
    let written = |path: &Path| {
        let path = path.to_path_buf();
        move |source| SweepError::ResultsWrite {
            action: "writing",
            path,
            source,
        }
    };
    write_json(m, &names, &json_path).map_err(written(&json_path))?;
    let md_path = out.join("sweep.md");
    std::fs::write(&md_path, to_markdown(m, &names)).map_err(written(&md_path))?;
    Ok(ReportFiles {
        markdown: md_path,
        json: json_path,
        figures,
    })
}

/// `sweep.json` (module doc).
fn write_json(m: &Merged, figures: &[String], path: &Path) -> std::io::Result<()> {
    let failed: Vec<u64> = m.failed().map(|r| r.case).collect();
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
    // The axes and each record go through a JSON object of their own, for
    // their keys in that order too; the records one at a time, where the
    // report built as one JSON tree copied them all (200,000 cases: max
    // RSS 5.4 GB, now 2.6 GB, the records themselves).
    struct Results<'a>(&'a [CaseRecord]);
    impl serde::Serialize for Results<'_> {
        fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            use serde::ser::{Error, SerializeSeq};
            let mut seq = s.serialize_seq(Some(self.0.len()))?;
            for r in self.0 {
                seq.serialize_element(&serde_json::to_value(r).map_err(S::Error::custom)?)?;
            }
            seq.end()
        }
    }
    let report = Report {
        axes: serde_json::to_value(&m.plan.axes)?,
        cases: m.plan.cases,
        criteria: &m.plan.criteria,
        duplicates: m.duplicates,
        failed: &failed,
        figures,
        format: REPORT_FORMAT,
        missing: &m.missing,
        name: &m.plan.name,
        passed: m.records.len() - failed.len(),
        ran: m.records.len(),
        results: Results(&m.records),
        sweep_file: &m.plan.sweep_file,
        sweep_id: &m.plan.sweep_id,
    };
    let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
    serde_json::to_writer_pretty(&mut out, &report)?;
    std::io::Write::write_all(&mut out, b"\n")?;
    std::io::Write::flush(&mut out)
}

/// A short section for another report (the study's): the counts, the
/// failing cases' values, and a link to the full report at `link`.
pub fn summary_markdown(m: &Merged, link: &str) -> String {
    let failed: Vec<&CaseRecord> = m.failed().collect();
    let mut md = format!(
        "\n## Sweep `{}`\n\n{} cases ({} axes): {} ran, {} passed, {} failed, {} missing. Criteria: `{}`. Full report: [{link}]({link}).\n",
        m.plan.name,
        m.plan.cases,
        m.plan.axes.len(),
        m.records.len(),
        m.records.len() - failed.len(),
        failed.len(),
        m.missing.len(),
        m.plan.criteria
    );
    for r in failed.iter().take(10) {
        let _ = writeln!(
            md,
            "- case {}: {} ({})",
            r.case,
            r.failures.join("; "),
            values_text(r)
        );
    }
    if failed.len() > 10 {
        let _ = writeln!(md, "- and {} more", failed.len() - 10);
    }
    md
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

fn to_markdown(m: &Merged, figures: &[String]) -> String {
    let mut md = String::new();
    let failed: Vec<&CaseRecord> = m.failed().collect();
    let _ = writeln!(md, "# Sweep `{}`\n", m.plan.name);
    let _ = writeln!(
        md,
        "Sweep file `{}`, id `{}`: {} cases; {} ran, {} passed, {} failed, {} missing.\n",
        m.plan.sweep_file.display(),
        m.plan.sweep_id,
        m.plan.cases,
        m.records.len(),
        m.records.len() - failed.len(),
        failed.len(),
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
    for a in &m.plan.axes {
        let _ = writeln!(md, "{}", axis_row(m, a));
    }
    if !failed.is_empty() {
        let _ = writeln!(md, "\n## Failing cases\n");
        let _ = writeln!(md, "| case | values | stop | why |\n|---|---|---|---|");
        for r in failed.iter().take(MD_FAILURES) {
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} |",
                r.case,
                values_text(r).replace('|', "\\|"),
                r.stop,
                r.failures.join("; ").replace('|', "\\|")
            );
        }
        if failed.len() > MD_FAILURES {
            let _ = writeln!(md, "\n{} more in `sweep.json`.", failed.len() - MD_FAILURES);
        }
    }
    if !figures.is_empty() {
        let _ = writeln!(md, "\n## Figures\n");
        for f in figures {
            let _ = writeln!(md, "![{f}]({f})\n");
        }
    }
    md
}

/// A grid axis: pass counts per value; a random axis: the range flown.
fn axis_row(m: &Merged, a: &AxisRecord) -> String {
    let value_of = |r: &CaseRecord| r.values.get(&a.path).cloned().unwrap_or(Value::Null);
    if a.kind == "grid" {
        let mut per: Vec<(Value, usize, usize)> = Vec::new();
        for r in &m.records {
            let v = value_of(r);
            match per.iter_mut().find(|(w, _, _)| *w == v) {
                Some(e) => {
                    e.1 += 1;
                    e.2 += usize::from(r.pass);
                }
                None => per.push((v, 1, usize::from(r.pass))),
            }
        }
        let text: Vec<String> = per
            .iter()
            .map(|(v, n, p)| format!("{v}: {p}/{n}"))
            .collect();
        format!(
            "| `{}` | grid | {} | {} |",
            a.path,
            per.len(),
            text.join(", ")
        )
    } else {
        let unit = unit_scalar(a);
        let xs: Vec<f64> = m
            .records
            .iter()
            .filter_map(|r| position(&value_of(r), unit.as_ref()))
            .collect();
        let range = match (
            xs.iter().copied().reduce(f64::min),
            xs.iter().copied().reduce(f64::max),
        ) {
            (Some(lo), Some(hi)) => format!(
                "{lo} to {hi}{}",
                a.unit.as_ref().map_or(String::new(), |u| format!(" {u}"))
            ),
            _ => "non-numeric".into(),
        };
        let passed = m.records.iter().filter(|r| r.pass).count();
        format!(
            "| `{}` | random | {} | {passed}/{} |",
            a.path,
            range,
            m.records.len()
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

/// The numeric axes with their plot units.
fn numeric_axes(m: &Merged) -> Vec<(&AxisRecord, Scalar)> {
    m.plan
        .axes
        .iter()
        .filter_map(|a| {
            let unit = unit_scalar(a)?;
            let numeric = m.records.iter().all(|r| {
                position(r.values.get(&a.path).unwrap_or(&Value::Null), Some(&unit)).is_some()
            });
            (numeric && !m.records.is_empty()).then_some((a, unit))
        })
        .collect()
}

/// `pass-fail.svg` (a panel per pair of numeric axes) and one
/// `metrics-K.svg` per numeric axis K (settling time and peak of each state).
fn figures_of(m: &Merged) -> Vec<(String, Figure)> {
    let axes = numeric_axes(m);
    let pos = |r: &CaseRecord, (a, unit): &(&AxisRecord, Scalar)| {
        position(r.values.get(&a.path).unwrap_or(&Value::Null), Some(unit)).unwrap_or(f64::NAN)
    };
    let mut out = Vec::new();
    let mut pairs = Vec::new();
    for i in 0..axes.len() {
        for j in i + 1..axes.len() {
            pairs.push(Panel {
                title: format!("{} × {}", axes[i].0.path, axes[j].0.path),
                x_label: axis_label(axes[i].0),
                y_label: axis_label(axes[j].0),
                series: pass_fail_series(
                    m.records
                        .iter()
                        .map(|r| (pos(r, &axes[i]), pos(r, &axes[j]), r.pass))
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
    for (k, axis) in axes.iter().enumerate() {
        let mut panels: Vec<Panel> = metrics
            .iter()
            .map(|(state, unit, key, label)| Panel {
                title: format!("{label} of {state}"),
                x_label: axis_label(axis.0),
                y_label: format!("{state} {label} [{unit}]"),
                series: pass_fail_series(
                    m.records
                        .iter()
                        .map(|r| (pos(r, axis), metric(r, state, key), r.pass))
                        .collect(),
                ),
            })
            .collect();
        panels.truncate(MAX_PANELS);
        if !panels.is_empty() {
            out.push((
                format!("metrics-{k}.svg"),
                Figure::new(
                    format!("{}: metrics against {}", m.plan.name, axis.0.path),
                    panels,
                ),
            ));
        }
    }
    out
}

/// (state, unit, metrics key, label) of the settling time and peak of
/// every state the runs report.
fn metric_names(m: &Merged) -> Vec<(String, String, &'static str, &'static str)> {
    let Some(states) = m
        .records
        .iter()
        .find_map(|r| r.metrics.get("states").and_then(Value::as_array))
    else {
        return vec![];
    };
    let mut out = Vec::new();
    for s in states {
        let name = s
            .get("state")
            .and_then(Value::as_str)
            .unwrap_or("?")
            .to_string();
        let unit = s
            .get("unit")
            .and_then(Value::as_str)
            .unwrap_or("")
            .to_string();
        out.push((
            name.clone(),
            "s".to_string(),
            "settling_time_s",
            "settling time",
        ));
        out.push((name, unit, "peak_abs", "peak |error|"));
    }
    out
}

/// One state's metric of a run (NaN when absent, e.g. not settled).
fn metric(r: &CaseRecord, state: &str, key: &str) -> f64 {
    r.metrics
        .get("states")
        .and_then(Value::as_array)
        .and_then(|v| {
            v.iter()
                .find(|s| s.get("state").and_then(Value::as_str) == Some(state))
        })
        .and_then(|s| s.get(key))
        .and_then(Value::as_f64)
        .unwrap_or(f64::NAN)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_collapse_runs() {
        assert_eq!(ranges(&[0, 1, 2, 5, 7, 8]), "0-2, 5, 7-8");
        assert_eq!(ranges(&[]), "");
    }
}
