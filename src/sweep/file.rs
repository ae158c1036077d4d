//! The `heli-sweep/1` file (format in [`crate::sweep`]) read and checked:
//! every error names the file and the field.

use super::criteria::{Criteria, RawCriteria};
use super::value::{Distribution, Scalar, ValueError};
use crate::model::{is_plain_name, MAX_NAME_BYTES};
use crate::shown::shown;
use serde::Deserialize;
use std::path::{Path, PathBuf};
use thiserror::Error;

/// The only format this build reads.
pub const FORMAT: &str = "heli-sweep/1";

/// Most cases one sweep may have. Every case's scenario is read before the
/// first is flown (`heli sweep plan` and `run` read each to find a bad draw
/// early), at about 50 µs a case, and a report holds every case's record:
/// a million cases is under a minute of reading and about a gigabyte of
/// report, where ten million (a typo in a grid) would look like a hang.
pub const MAX_CASES: u64 = 1_000_000;

/// Most dot-separated segments in an axis path: the deepest scenario field
/// is three deep (`disturbance.0.u`); a path of thousands would nest the
/// scenario's tables as deep, past what its reader and writer recurse into.
pub const MAX_PATH_SEGMENTS: usize = 8;

/// Errors of a sweep: its file, its cases, its results directory.
#[derive(Debug, Error)]
pub enum SweepError {
    #[error("sweep file: {0}")]
    Input(#[from] crate::input::InputError),
    #[error("sweep {path}: {source}")]
    Toml {
        path: PathBuf,
        source: toml::de::Error,
    },
    #[error("sweep {path}: `{field}`: {problem}")]
    Field {
        path: PathBuf,
        field: String,
        problem: String,
    },
    #[error("sweep {path}: axis `{axis}`: {source}")]
    Axis {
        path: PathBuf,
        axis: String,
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    #[error("sweep {path}: case {case} ({values}): {source}")]
    Case {
        path: PathBuf,
        case: u64,
        values: String,
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    #[error("--shard {0}: expected I/N with 0 <= I < N, e.g. 0/4")]
    Shard(String),
    #[error("--refly {name:?}: not a stop a case is recorded with ({known})")]
    Refly { name: String, known: String },
    #[error("results directory {dir}: {problem}")]
    Results { dir: PathBuf, problem: String },
    #[error("results directory {dir}: {source}")]
    ResultsIo {
        dir: PathBuf,
        source: std::io::Error,
    },
    /// A file of the results that could not be written (`action`:
    /// "writing") or deleted ("deleting").
    #[error("{action} {path}: {source}")]
    ResultsWrite {
        action: &'static str,
        path: PathBuf,
        source: std::io::Error,
    },
}

impl SweepError {
    /// Whether the user's input is at fault (exit 2), not the machine (exit 3).
    pub fn is_input(&self) -> bool {
        !matches!(
            self,
            SweepError::ResultsIo { .. } | SweepError::ResultsWrite { .. }
        )
    }
}

/// One axis as checked.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// The dotted path it sets.
    pub path: String,
    pub kind: AxisKind,
}

#[derive(Debug, Clone, PartialEq)]
pub enum AxisKind {
    Grid(Vec<toml::Value>),
    Random(Distribution),
}

impl Axis {
    /// A value like the ones the axis writes, to try its path with.
    pub fn example(&self) -> toml::Value {
        match &self.kind {
            AxisKind::Grid(values) => values[0].clone(),
            AxisKind::Random(d) => d.example(),
        }
    }

    /// The scalar whose unit the axis is plotted in (None: not numeric).
    pub fn plot_unit(&self) -> Option<Scalar> {
        Scalar::from_toml(&self.example()).ok()
    }
}

/// A sweep file, checked (its base scenario is read by [`super::plan`]).
#[derive(Debug, Clone, PartialEq)]
pub struct SweepFile {
    pub path: PathBuf,
    pub name: String,
    /// The base scenario, resolved against the sweep file's directory.
    pub scenario: PathBuf,
    pub seed: u64,
    /// Random draws per grid cell.
    pub cases: u64,
    pub axes: Vec<Axis>,
    pub criteria: Criteria,
    /// The file's text (part of the sweep's identity).
    pub text: String,
}

#[derive(Debug, Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a heli-sweep/1 file (a TOML document)"
)]
struct RawSweep {
    format: String,
    name: String,
    scenario: String,
    seed: Option<u64>,
    cases: Option<u64>,
    #[serde(default)]
    axis: Vec<RawAxis>,
    #[serde(default)]
    criteria: RawCriteria,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "an `[[axis]]` table")]
struct RawAxis {
    path: String,
    grid: Option<Vec<toml::Value>>,
    random: Option<RandomKind>,
    low: Option<toml::Value>,
    high: Option<toml::Value>,
    mean: Option<toml::Value>,
    std: Option<toml::Value>,
    values: Option<Vec<toml::Value>>,
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "lowercase")]
enum RandomKind {
    Uniform,
    Normal,
    Choice,
}

impl SweepFile {
    pub fn load(path: &Path) -> Result<Self, SweepError> {
        let text = crate::input::read_text_input(path)?;
        Self::parse(&text, path)
    }

    /// Parses sweep text; the base scenario is relative to `path`'s directory.
    pub fn parse(text: &str, path: &Path) -> Result<Self, SweepError> {
        let raw: RawSweep = toml::from_str(text).map_err(|source| SweepError::Toml {
            path: path.to_path_buf(),
            source,
        })?;
        let field = |field: &str, problem: String| SweepError::Field {
            path: path.to_path_buf(),
            field: field.to_string(),
            problem,
        };
        if raw.format != FORMAT {
            return Err(field(
                "format",
                format!(
                    "{:?} is not {FORMAT:?}, the format this build reads",
                    shown(&raw.format)
                ),
            ));
        }
        if raw.name.trim().is_empty() {
            return Err(field("name", "is empty".into()));
        }
        // The name titles every line, report and figure of the sweep.
        if !is_plain_name(&raw.name) {
            return Err(field(
                "name",
                format!(
                    "{:?} is not a name of at most {MAX_NAME_BYTES} bytes without control characters",
                    shown(&raw.name)
                ),
            ));
        }
        if raw.scenario.trim().is_empty() {
            return Err(field("scenario", "is empty".into()));
        }
        let dir = path.parent().unwrap_or(Path::new("."));
        let scenario = dir.join(&raw.scenario);
        if raw.axis.is_empty() {
            return Err(field("axis", "a sweep needs at least one [[axis]]".into()));
        }
        let mut axes: Vec<Axis> = Vec::with_capacity(raw.axis.len());
        for (i, a) in raw.axis.into_iter().enumerate() {
            let axis_err = |axis: &str, problem: String| SweepError::Axis {
                path: path.to_path_buf(),
                axis: shown(axis),
                source: problem.into(),
            };
            let axis = match check_axis(&a) {
                Ok(axis) => axis,
                Err(problem) if a.path.trim().is_empty() => {
                    return Err(field(&format!("axis[{i}].path"), problem))
                }
                Err(problem) => return Err(axis_err(&a.path, problem)),
            };
            if let Some(b) = axes.iter().find(|b| overlaps(&b.path, &axis.path)) {
                let problem = if b.path == axis.path {
                    "appears twice".to_string()
                } else {
                    // One would overwrite what the other set, while each case
                    // still records both values.
                    format!(
                        "overlaps axis `{}`: one sets a part of the other",
                        shown(&b.path)
                    )
                };
                return Err(axis_err(&axis.path, problem));
            }
            axes.push(axis);
        }
        let random = axes.iter().any(|a| matches!(a.kind, AxisKind::Random(_)));
        let cases = raw.cases.unwrap_or(1);
        if cases == 0 {
            return Err(field("cases", "must be at least 1".into()));
        }
        if !random && cases != 1 {
            return Err(field(
                "cases",
                format!("{cases} draws, but no axis is random (a grid is flown once)"),
            ));
        }
        let seed = match (raw.seed, random) {
            (Some(s), _) => s,
            (None, false) => 0,
            (None, true) => {
                return Err(field("seed", "required: the sweep has random axes".into()))
            }
        };
        let total = axes.iter().try_fold(cases, |n, a| match &a.kind {
            AxisKind::Grid(v) => n.checked_mul(v.len() as u64),
            AxisKind::Random(_) => Some(n),
        });
        match total {
            Some(n) if n <= MAX_CASES => {}
            _ => {
                return Err(field(
                    "cases",
                    format!("the grid times {cases} draws is more than {MAX_CASES} cases"),
                ))
            }
        }
        let criteria = Criteria::check(raw.criteria).map_err(|(f, problem)| SweepError::Field {
            path: path.to_path_buf(),
            field: format!("criteria.{f}"),
            problem,
        })?;
        Ok(SweepFile {
            path: path.to_path_buf(),
            name: raw.name,
            scenario,
            seed,
            cases,
            axes,
            criteria,
            text: text.to_string(),
        })
    }

    /// Grid cells times draws.
    pub fn total_cases(&self) -> u64 {
        self.axes.iter().fold(self.cases, |n, a| match &a.kind {
            AxisKind::Grid(v) => n * v.len() as u64,
            AxisKind::Random(_) => n,
        })
    }
}

/// Whether two axis paths set the same field or one a part of the other
/// (`initial` and `initial.u`), segment by segment.
pub(crate) fn overlaps(a: &str, b: &str) -> bool {
    let (mut x, mut y) = (a.split('.'), b.split('.'));
    loop {
        match (x.next(), y.next()) {
            (Some(p), Some(q)) if p == q => {}
            (Some(_), Some(_)) => return false,
            _ => return true,
        }
    }
}

/// One axis checked; `Err(problem)`, which the caller names the axis in.
fn check_axis(a: &RawAxis) -> Result<Axis, String> {
    if a.path.trim().is_empty() {
        return Err("is empty".into());
    }
    let segments = a.path.split('.').count();
    if segments > MAX_PATH_SEGMENTS {
        return Err(format!(
            "has {segments} segments; a scenario field has at most {MAX_PATH_SEGMENTS}"
        ));
    }
    let scalar = |key: &str, v: &Option<toml::Value>| -> Result<Scalar, String> {
        let v = v.as_ref().ok_or_else(|| format!("`{key}` is required"))?;
        Scalar::from_toml(v).map_err(|e| format!("`{key}`: {e}"))
    };
    let unused = |keys: &[(&str, bool)]| -> Result<(), String> {
        match keys.iter().find(|(_, present)| *present) {
            Some((k, _)) => Err(format!("`{k}` does not belong to this kind of axis")),
            None => Ok(()),
        }
    };
    let bounds_err = |e: ValueError| e.to_string();
    let kind = match (&a.grid, &a.random) {
        (Some(_), Some(_)) => return Err("has both `grid` and `random`".into()),
        (None, None) => {
            return Err(
                "needs `grid = [...]` or `random = \"uniform\" | \"normal\" | \"choice\"`".into(),
            )
        }
        (Some(values), None) => {
            unused(&[
                ("low", a.low.is_some()),
                ("high", a.high.is_some()),
                ("mean", a.mean.is_some()),
                ("std", a.std.is_some()),
                ("values", a.values.is_some()),
            ])?;
            if values.is_empty() {
                return Err("`grid` is empty".into());
            }
            AxisKind::Grid(values.clone())
        }
        (None, Some(RandomKind::Uniform)) => {
            unused(&[
                ("mean", a.mean.is_some()),
                ("std", a.std.is_some()),
                ("values", a.values.is_some()),
            ])?;
            let low = scalar("low", &a.low)?;
            let high = scalar("high", &a.high)?;
            AxisKind::Random(Distribution::uniform(low, &high).map_err(bounds_err)?)
        }
        (None, Some(RandomKind::Normal)) => {
            unused(&[("values", a.values.is_some())])?;
            let mean = scalar("mean", &a.mean)?;
            let std = scalar("std", &a.std)?;
            let bounds = match (&a.low, &a.high) {
                (None, None) => None,
                (Some(_), Some(_)) => Some((scalar("low", &a.low)?, scalar("high", &a.high)?)),
                _ => return Err("give both `low` and `high`, or neither".into()),
            };
            AxisKind::Random(
                Distribution::normal(mean, &std, bounds.as_ref().map(|(l, h)| (l, h)))
                    .map_err(bounds_err)?,
            )
        }
        (None, Some(RandomKind::Choice)) => {
            unused(&[
                ("low", a.low.is_some()),
                ("high", a.high.is_some()),
                ("mean", a.mean.is_some()),
                ("std", a.std.is_some()),
            ])?;
            let values = a.values.as_ref().ok_or("`values` is required")?;
            if values.is_empty() {
                return Err("`values` is empty".into());
            }
            AxisKind::Random(Distribution::Choice(values.clone()))
        }
    };
    Ok(Axis {
        path: a.path.trim().to_string(),
        kind,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<SweepFile, SweepError> {
        SweepFile::parse(text, Path::new("/tmp/s.toml"))
    }

    const HEAD: &str = "format = \"heli-sweep/1\"\nname = \"t\"\nscenario = \"b.toml\"\n";

    #[test]
    fn reads_axes_and_counts_cases() {
        let s = parse(&format!(
            "{HEAD}seed = 3\ncases = 5\n\
             [[axis]]\npath = \"trim.speed\"\ngrid = [\"4 mph\", \"10 mph\"]\n\
             [[axis]]\npath = \"initial.u\"\nrandom = \"uniform\"\nlow = \"-1 m/s\"\nhigh = \"1 m/s\"\n"
        ))
        .unwrap();
        assert_eq!(s.total_cases(), 10);
        assert_eq!(s.scenario, Path::new("/tmp/b.toml"));
    }

    #[test]
    fn axes_overlap_by_whole_segments() {
        assert!(overlaps("initial", "initial.u"));
        assert!(overlaps("initial.u", "initial"));
        assert!(overlaps("trim.speed", "trim.speed"));
        assert!(!overlaps("initial.u", "initial.w"));
        assert!(!overlaps("initial.u", "initial.uu"));
        assert!(!overlaps("disturbance.0.u", "disturbance.1.u"));
    }

    #[test]
    fn bad_files_name_the_field() {
        let cases = [
            (format!("{HEAD}[[axis]]\npath = \"trim.speed\"\ngrid = []\n"), "`grid` is empty"),
            (HEAD.to_string(), "`axis`"),
            (
                format!("{HEAD}[[axis]]\npath = \"initial.u\"\nrandom = \"uniform\"\nlow = \"1 m/s\"\nhigh = \"2 deg\"\n"),
                "axis `initial.u`",
            ),
            (
                format!("{HEAD}seed = 1\n[[axis]]\npath = \"a\"\nrandom = \"choice\"\nvalues = []\n"),
                "`values` is empty",
            ),
            (
                format!("{HEAD}[[axis]]\npath = \"a\"\nrandom = \"choice\"\nvalues = [1]\n"),
                "`seed`",
            ),
            (
                format!("{HEAD}[[axis]]\npath = \"a\"\ngrid = [1]\nlow = 1\n"),
                "`low` does not belong",
            ),
            (format!("{HEAD}cases = 4\n[[axis]]\npath = \"a\"\ngrid = [1]\n"), "`cases`"),
            (
                "format = \"heli-sweep/2\"\nname = \"t\"\nscenario = \"b.toml\"\n".into(),
                "`format`",
            ),
            (format!("{HEAD}colour = 1\n"), "colour"),
            (
                "format = \"heli-sweep/1\"\nname = \"x\\u001b[31m\"\nscenario = \"b.toml\"\n".into(),
                "`name`: \"x\\\\u{1b}[31m\" is not a name",
            ),
            (
                format!("format = \"heli-sweep/1\"\nname = \"{}\"\nscenario = \"b.toml\"\n", "n".repeat(129)),
                "at most 128 bytes",
            ),
            (
                format!("{HEAD}[[axis]]\npath = \"initial.u\"\ngrid = [1]\n[[axis]]\npath = \"initial\"\ngrid = [{{w = 1}}]\n"),
                "axis `initial`: overlaps axis `initial.u`",
            ),
            (
                format!("{HEAD}[[axis]]\npath = \"disturbance\"\ngrid = [[]]\n[[axis]]\npath = \"disturbance.0.u\"\ngrid = [1]\n"),
                "axis `disturbance.0.u`: overlaps axis `disturbance`",
            ),
            (
                format!("{HEAD}[[axis]]\npath = \"initial.u\"\ngrid = [1]\n[[axis]]\npath = \"initial.u\"\ngrid = [2]\n"),
                "appears twice",
            ),
            (
                format!("{HEAD}[[axis]]\npath = \"initial{}\"\ngrid = [1]\n", ".a".repeat(20_000)),
                "has 20001 segments",
            ),
        ];
        for (text, needle) in cases {
            let e = parse(&text).unwrap_err().to_string();
            assert!(e.contains(needle), "{needle:?} not in {e:?}");
        }
    }
}
