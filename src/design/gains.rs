//! The gains file: one state-feedback gain with where it came from.
//!
//! # Format `heli-gains`, version 1
//!
//! ```json
//! {
//!   "format": "heli-gains/1",
//!   "name": "DE",
//!   "k": [[k11, ..., k1n], [k21, ..., k2n]],
//!   "states": ["u", "w", "q", "theta", "a1"],
//!   "inputs": ["delta_coll", "delta_lon"],
//!   "model": {"name": "paper-10mph", "file": "aircraft/...json", "source": "...",
//!             "operating_point": {"speed": 10, "unit": "mph"}},
//!   "rc": 1.00094,
//!   "de": {"strategy": "rand1bin", "np": 100, "f": 0.5, "cr": 0.9, "generations": 200,
//!          "bound": 10, "zeta": 0.7, "rho": -1, "omega_max_radps": 60},
//!   "seed": 1, "evaluations": 20100, "seconds": 0.05
//! }
//! ```
//!
//! `k` has one row per input and one column per state (`u = −K x`).
//! `de`, `seed`, `evaluations` and `seconds` are present for DE designs
//! only; `de.omega_max_radps` only when the region had a speed limit.
//! Reading checks the format tag, that `k` is a non-empty rectangle of
//! finite numbers, and that `states`/`inputs`, when given, are unique names
//! as many as `k`'s columns/rows.
//!
//! # Binding by name
//!
//! Column `j` of `k` belongs to the state named `states[j]` and row `i` to
//! the input `inputs[i]`; a file without `states` (or `inputs`) is on the
//! paper's `u w q theta a1` (`delta_coll delta_lon`). Every reader binds the
//! gain by these names, never by position: against a model with
//! [`GainsFile::gain_for`] (`heli analyze`), to plant fields in
//! `crate::run::resolve` (`heli run`). A file whose lists are permuted,
//! with `k` permuted alike, is the same controller everywhere. A model
//! state the file does not name gets no feedback (a zero column), a model
//! input it does not name no command (a zero row), as in a run; a name the
//! model does not have is refused.
//!
//! # Integral action
//!
//! A gain designed with `--integral u` has the column `int_u` (after the
//! design states, [`super::integral`]): the control law's own integrator,
//! not a state of the plant model. [`GainsFile::integral`] says which
//! integrators a file has; a model binds them once augmented with them
//! ([`super::integral::augment`], as `heli analyze` does), and binding to a
//! model without them is refused with that advice. `heli run` binds them
//! to the law's integrators ([`crate::sim::integrator`]).

use super::study::ControllerReport;
use crate::input::{read_text_input, InputError};
use crate::model::{LinearModel, OperatingPoint, Signal};
use crate::shown::shown;
use crate::sim::scenario::{PAPER_INPUTS, PAPER_STATES};
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// The `format` string this version reads and writes.
pub const GAINS_FORMAT: &str = "heli-gains/1";

#[derive(Debug, Error)]
pub enum GainsError {
    #[error("gains file: {0}")]
    Input(#[from] InputError),
    #[error("gains file {path} is not valid JSON for a gains file: {source}")]
    Json {
        path: PathBuf,
        source: serde_json::Error,
    },
    #[error("gains format {found:?} is not supported (this build reads {GAINS_FORMAT:?})")]
    Format { found: String },
    #[error("gain `k`: {0}")]
    Shape(String),
    #[error("gains file: {0}")]
    Names(String),
    #[error("the gain does not bind to model {model}: {problem}")]
    Binding { model: String, problem: String },
    #[error("cannot write gains file {path}: {source}")]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// Where a gain was designed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(expecting = "a model reference: an object with `name`, `source` and `operating_point`")]
pub struct ModelRef {
    pub name: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
    pub source: String,
    pub operating_point: OperatingPoint,
}

impl ModelRef {
    pub fn of(model: &LinearModel, file: Option<&Path>) -> Self {
        ModelRef {
            name: model.name.clone(),
            file: file.map(|p| p.display().to_string()),
            source: model.source.clone(),
            operating_point: model.operating_point.clone(),
        }
    }
}

/// The DE settings a gain was found with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(expecting = "a DE record: an object with the DE settings")]
pub struct DeRecord {
    pub strategy: String,
    pub np: usize,
    pub f: f64,
    pub cr: f64,
    pub generations: usize,
    pub bound: f64,
    pub zeta: f64,
    pub rho: f64,
    /// The region's speed limit (rad/s); absent for none (the paper's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub omega_max_radps: Option<f64>,
}

impl DeRecord {
    /// The record of a DE design's settings, `strategy` by its CLI name.
    pub fn of(strategy: &str, settings: &super::DeDesign) -> Self {
        let omega = settings.wedge.omega_max_radps;
        DeRecord {
            strategy: strategy.to_string(),
            np: settings.np,
            f: settings.f,
            cr: settings.cr,
            generations: settings.generations,
            bound: settings.bound,
            zeta: settings.wedge.zeta,
            rho: settings.wedge.rho,
            omega_max_radps: omega.is_finite().then_some(omega),
        }
    }
}

/// A gains file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a heli gains file (a JSON object)")]
pub struct GainsFile {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub format: Option<String>,
    pub name: String,
    pub k: Vec<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub states: Vec<String>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub inputs: Vec<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<ModelRef>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rc: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub de: Option<DeRecord>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub evaluations: Option<usize>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seconds: Option<f64>,
}

impl GainsFile {
    /// A gain `k` on the named `states` (columns) and `inputs` (rows), with
    /// no provenance yet: [`Self::designed_on`] and [`Self::with_de`] add it.
    pub fn new(name: &str, k: Vec<Vec<f64>>, states: &[Signal], inputs: &[Signal]) -> Self {
        GainsFile {
            format: Some(GAINS_FORMAT.to_string()),
            name: name.to_string(),
            k,
            states: states.iter().map(|s| s.name.clone()).collect(),
            inputs: inputs.iter().map(|s| s.name.clone()).collect(),
            model: None,
            rc: None,
            de: None,
            seed: None,
            evaluations: None,
            seconds: None,
        }
    }

    /// The file of a designed gain: `report`'s gain, robustness and run
    /// figures, bound to `model`'s inputs and to its first states, as many
    /// as the gain has columns (a discrete design on a servo model feeds
    /// back its design states only), designed on `model` read from `file`.
    pub fn of_report(report: &ControllerReport, model: &LinearModel, file: &Path) -> Self {
        let n_k = report.k.first().map_or(0, Vec::len).min(model.n());
        let mut gains = Self::new(
            &report.name,
            report.k.clone(),
            &model.states[..n_k],
            &model.inputs,
        )
        .designed_on(model, file);
        gains.rc = Some(report.rc);
        gains.seed = report.seed;
        gains.evaluations = report.evaluations;
        gains.seconds = report.seconds;
        gains
    }

    /// Records the model the gain was designed on, read from `file`.
    pub fn designed_on(mut self, model: &LinearModel, file: &Path) -> Self {
        self.model = Some(ModelRef::of(model, Some(file)));
        self
    }

    /// Records the DE settings the gain was found with.
    pub fn with_de(mut self, de: DeRecord) -> Self {
        self.de = Some(de);
        self
    }

    /// Reads a gains file and checks its format and `k`.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, GainsError> {
        let path = path.as_ref();
        let text = read_text_input(path)?;
        let file: GainsFile = serde_json::from_str(&text).map_err(|source| GainsError::Json {
            path: path.to_path_buf(),
            source,
        })?;
        if let Some(found) = &file.format {
            if found != GAINS_FORMAT {
                return Err(GainsError::Format {
                    found: found.clone(),
                });
            }
        }
        let k = file.gain()?;
        for (list, names, len) in [
            ("states", &file.states, k.ncols()),
            ("inputs", &file.inputs, k.nrows()),
        ] {
            if names.is_empty() {
                continue;
            }
            if names.len() != len {
                return Err(GainsError::Names(format!(
                    "`{list}` names {} signals but k has {len}",
                    names.len()
                )));
            }
            for (i, name) in names.iter().enumerate() {
                if names[..i].contains(name) {
                    return Err(GainsError::Names(format!(
                        "`{list}[{i}]` {:?} appears twice",
                        shown(name)
                    )));
                }
            }
        }
        Ok(file)
    }

    /// The names of `k`'s columns (module doc, "Binding by name").
    pub fn state_names(&self) -> Vec<String> {
        names_or(&self.states, &PAPER_STATES)
    }

    /// The names of `k`'s rows (module doc, "Binding by name").
    pub fn input_names(&self) -> Vec<String> {
        names_or(&self.inputs, &PAPER_INPUTS)
    }

    /// The integral action the file's states carry (module doc).
    pub fn integral(&self) -> super::integral::Integral {
        super::integral::Integral::of_names(self.state_names().iter().map(String::as_str))
    }

    /// `k` bound by name to `model`: an m×n gain in the model's input and
    /// state order (module doc, "Binding by name"). An error when the file
    /// names a signal the model does not have.
    pub fn gain_for(&self, model: &LinearModel) -> Result<DMatrix<f64>, GainsError> {
        let k = self.gain()?;
        let (states, inputs) = (self.state_names(), self.input_names());
        if k.shape() != (inputs.len(), states.len()) {
            return Err(GainsError::Names(format!(
                "k is {}×{} but the file is on {} inputs and {} states",
                k.nrows(),
                k.ncols(),
                inputs.len(),
                states.len()
            )));
        }
        // Where each of the file's signals is in the model.
        let place = |kind: &str, names: &[String], model_signals: &[crate::model::Signal]| {
            names
                .iter()
                .map(|name| {
                    model_signals
                        .iter()
                        .position(|s| s.name == *name)
                        .ok_or_else(|| GainsError::Binding {
                            model: shown(&model.name),
                            problem: format!(
                                "the file's {kind} `{}` is not among the model's {kind}s ({}){}",
                                shown(name),
                                shown(
                                    &model_signals
                                        .iter()
                                        .map(|s| s.name.as_str())
                                        .collect::<Vec<_>>()
                                        .join(" ")
                                ),
                                match super::integral::integrated_state(name) {
                                    Some(x) => format!(
                                        ": it is the integrator of `{}` (integral action), bind the gain to the model augmented with it (`--integral {}`)",
                                        shown(x),
                                        shown(x)
                                    ),
                                    None => String::new(),
                                }
                            ),
                        })
                })
                .collect::<Result<Vec<usize>, _>>()
        };
        let cols = place("state", &states, &model.states)?;
        let rows = place("input", &inputs, &model.inputs)?;
        let mut bound = DMatrix::zeros(model.m(), model.n());
        for (i, &r) in rows.iter().enumerate() {
            for (j, &c) in cols.iter().enumerate() {
                bound[(r, c)] = k[(i, j)];
            }
        }
        Ok(bound)
    }

    /// Writes the file as pretty JSON.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), GainsError> {
        let path = path.as_ref();
        let text = serde_json::to_string_pretty(self).expect("a gains file always serializes");
        std::fs::write(path, text + "\n").map_err(|source| GainsError::Write {
            path: path.to_path_buf(),
            source,
        })
    }

    /// `k` as a matrix, checked to be a non-empty rectangle of finite numbers.
    pub fn gain(&self) -> Result<DMatrix<f64>, GainsError> {
        gain_from_rows(&self.k)
    }
}

fn names_or(given: &[String], default: &[&str]) -> Vec<String> {
    if given.is_empty() {
        default.iter().map(|s| s.to_string()).collect()
    } else {
        given.to_vec()
    }
}

/// A gain from nested rows, checked to be a non-empty rectangle of finite numbers.
pub fn gain_from_rows(rows: &[Vec<f64>]) -> Result<DMatrix<f64>, GainsError> {
    let cols = rows.first().map_or(0, Vec::len);
    if cols == 0 {
        return Err(GainsError::Shape("is empty".into()));
    }
    for (i, row) in rows.iter().enumerate() {
        if row.len() != cols {
            return Err(GainsError::Shape(format!(
                "row {i} has {} entries but row 0 has {cols}",
                row.len()
            )));
        }
        if let Some((j, v)) = row.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(GainsError::Shape(format!(
                "k[{i}][{j}] = {v} is not finite"
            )));
        }
    }
    Ok(DMatrix::from_fn(rows.len(), cols, |i, j| rows[i][j]))
}

/// Parses a gain written as rows separated by `;`, entries by spaces or
/// commas: `"k11 k12 ...; k21 k22 ..."`.
pub fn parse_gain_text(text: &str) -> Result<DMatrix<f64>, GainsError> {
    let rows = text
        .split(';')
        .map(|row| {
            row.split(|c: char| c == ',' || c.is_whitespace())
                .filter(|s| !s.is_empty())
                .map(|s| {
                    s.parse::<f64>()
                        .map_err(|_| GainsError::Shape(format!("{s:?} is not a number")))
                })
                .collect::<Result<Vec<f64>, _>>()
        })
        .collect::<Result<Vec<_>, _>>()?;
    gain_from_rows(&rows)
}

/// Nested rows of a matrix, for JSON.
pub fn rows_of(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_gain_text() {
        let k = parse_gain_text("1 2 3; 4,5,6").unwrap();
        assert_eq!(k.shape(), (2, 3));
        assert_eq!(k[(1, 2)], 6.0);
        assert!(parse_gain_text("1 2; 3")
            .unwrap_err()
            .to_string()
            .contains("row 1"));
        assert!(parse_gain_text("1 x").is_err());
        assert!(parse_gain_text("").is_err());
        assert!(parse_gain_text("1 inf").is_err());
    }

    #[test]
    fn gains_files_round_trip_and_reject_bad_ones() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("g.json");
        let mut file = GainsFile::new("t", vec![vec![1.0, 2.0], vec![3.0, 4.0]], &[], &[]);
        file.rc = Some(0.5);
        file.save(&path).unwrap();
        assert_eq!(GainsFile::load(&path).unwrap(), file);
        std::fs::write(&path, r#"{"name": "t", "k": [[1, 2], [3]]}"#).unwrap();
        assert!(GainsFile::load(&path)
            .unwrap_err()
            .to_string()
            .contains("row 1"));
        std::fs::write(
            &path,
            r#"{"name": "t", "k": [[1]], "format": "heli-gains/9"}"#,
        )
        .unwrap();
        assert!(matches!(
            GainsFile::load(&path),
            Err(GainsError::Format { .. })
        ));
    }
}
