//! The linear-model file format: `x' = A x + B u` with the perturbation
//! structure `(E, H)` of the complex stability radius.
//!
//! # Format `heli-linear-model`, version 1
//!
//! A JSON object:
//!
//! | key | type | meaning |
//! |---|---|---|
//! | `format` | string, optional | `"heli-linear-model/1"`; another version is rejected |
//! | `name` | string | short identifier, e.g. `"paper-10mph"` |
//! | `source` | string | where the numbers come from (paper, JSBSim linearization, ...) |
//! | `operating_point` | object | `{"speed": 10, "unit": "mph"}` plus optional `altitude_m` |
//! | `states` | array | `[{"name": "u", "unit": "m/s"}, ...]`, one per row of `a` |
//! | `inputs` | array | `[{"name": "delta_coll", "unit": "rad"}, ...]`, one per column of `b` |
//! | `a` | n×n array of arrays | row-major |
//! | `b` | n×m array of arrays | row-major |
//! | `e` | n×p, optional | perturbation input matrix; identity (n×n) when absent |
//! | `h` | q×n, optional | perturbation output matrix; identity (n×n) when absent |
//! | `b_wind` | n×2, optional | the body-axis wind inputs: `x' = A x + B u + B_wind (u_g, w_g)`, with `(u_g, w_g)` the air mass's velocity along body x and z in m/s (a head wind is a negative `u_g`); when absent, [`LinearModel::wind_inputs`] takes `−A[:, {u, w}]` (forces that depend on the air-relative velocity only) |
//! | `trim` | object, optional | `{"x": [n], "u": [m]}`: the operating point's state and input values, in the units above, that `x` and `u` are deviations from |
//! | `notes` | string, optional | free text (known caveats) |
//! | `extra` | any, optional | tool-specific data, carried through untouched |
//!
//! Units are those of [`PhysUnit`]; an unknown unit is an error. Every number
//! must be finite; every matrix must be non-empty and its shape must agree
//! with `states` and `inputs`. Errors name the field and the bad value.
//!
//! # Names and sizes
//!
//! A state or input name follows the run log's field-name rule
//! ([`crate::log::schema::field_name_problem`]: ASCII letters, digits and
//! `_`, starting with a letter or `_`, at most 64 bytes, not `k` or `t_s`)
//! since it becomes a log field, and is unique among the states (or the
//! inputs): signals are bound to plant fields and gains by name. A model
//! has at most [`MAX_SIGNALS`] (64) states, inputs, and rows of `h` and
//! columns of `e`: the dense O(n³) eigenvalue and Riccati solvers keep
//! their iteration caps well inside that size (the largest model shipped
//! has 9 states), and anything larger is refused as bad input rather than
//! failing numerically. The model `name` is at most [`MAX_NAME_BYTES`]
//! (128) bytes without control characters. The file itself is capped by
//! [`crate::input::TEXT_CAP_BYTES`].

use crate::input::{read_text_input, InputError};
use crate::log::schema::field_name_problem;
use crate::shown::shown;
use crate::units::{PhysUnit, Speed, SpeedUnit};
use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// The most states, inputs, perturbation inputs or outputs a model may
/// have (module doc, "Names and sizes").
pub const MAX_SIGNALS: usize = 64;

/// The longest model `name`, bytes (module doc, "Names and sizes").
pub const MAX_NAME_BYTES: usize = 128;

/// Whether `name` keeps the model's rule for a name (module doc, "Names
/// and sizes"): at most [`MAX_NAME_BYTES`] bytes, no control characters.
/// Other files whose name titles output (a sweep's) keep it too.
pub fn is_plain_name(name: &str) -> bool {
    name.len() <= MAX_NAME_BYTES && !name.chars().any(char::is_control)
}

/// Columns of `b_wind`: the body-axis wind along x and z (module doc).
pub const WIND_INPUTS: usize = 2;

/// The `format` string this version reads and writes.
pub const MODEL_FORMAT: &str = "heli-linear-model/1";

/// Errors from reading or validating a model file.
#[derive(Debug, Error)]
pub enum ModelError {
    #[error("model file: {0}")]
    Input(#[from] InputError),
    #[error("model file {path} is not valid JSON for a linear model: {source}")]
    Json {
        path: PathBuf,
        source: serde_json::Error,
    },
    #[error("model format {found:?} is not supported (this build reads {MODEL_FORMAT:?})")]
    Format { found: String },
    #[error("field `{field}`: {problem}")]
    Field { field: String, problem: String },
}

fn field_err(field: impl Into<String>, problem: impl Into<String>) -> ModelError {
    ModelError::Field {
        field: field.into(),
        problem: problem.into(),
    }
}

/// A named signal with its unit (read by [`crate::units`]'s grammar).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(expecting = "a signal: an object with `name` and `unit`")]
pub struct Signal {
    pub name: String,
    pub unit: PhysUnit,
}

/// A signal from its name and unit text, for tests (the unit must parse).
#[cfg(test)]
pub(crate) fn sig(name: &str, unit: &str) -> Signal {
    Signal {
        name: name.into(),
        unit: unit.parse().unwrap(),
    }
}

/// The flight condition a linear model belongs to.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(expecting = "an operating point: an object with `speed` and `unit`")]
pub struct OperatingPoint {
    pub speed: f64,
    pub unit: SpeedUnit,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub altitude_m: Option<f64>,
}

impl OperatingPoint {
    pub fn speed(&self) -> Speed {
        Speed {
            value: self.speed,
            unit: self.unit,
        }
    }
}

/// The trim state and input a model is linearized about.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(expecting = "a trim: an object with `x` and `u`")]
pub struct Trim {
    pub x: Vec<f64>,
    pub u: Vec<f64>,
}

/// The file's shape, as serde sees it; [`LinearModel`] is the checked form.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a heli linear model (a JSON object)")]
struct ModelFile {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    format: Option<String>,
    name: String,
    source: String,
    operating_point: OperatingPoint,
    states: Vec<Signal>,
    inputs: Vec<Signal>,
    a: Vec<Vec<f64>>,
    b: Vec<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    e: Option<Vec<Vec<f64>>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    h: Option<Vec<Vec<f64>>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    b_wind: Option<Vec<Vec<f64>>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    trim: Option<Trim>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    notes: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    extra: Option<serde_json::Value>,
}

/// A checked linear model. Matrices are dense `f64`; `e` and `h` are always
/// present (identity when the file omits them).
#[derive(Debug, Clone, PartialEq)]
pub struct LinearModel {
    pub name: String,
    pub source: String,
    pub operating_point: OperatingPoint,
    pub states: Vec<Signal>,
    pub inputs: Vec<Signal>,
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
    pub e: DMatrix<f64>,
    pub h: DMatrix<f64>,
    /// Whether `e`/`h` were given in the file (false: identity by default).
    pub e_given: bool,
    pub h_given: bool,
    /// The file's `b_wind` (n×2, per m/s of body wind), if it has one.
    pub b_wind: Option<DMatrix<f64>>,
    pub trim: Option<Trim>,
    pub notes: Option<String>,
    pub extra: Option<serde_json::Value>,
}

impl LinearModel {
    /// Number of states.
    pub fn n(&self) -> usize {
        self.a.nrows()
    }

    /// Number of inputs.
    pub fn m(&self) -> usize {
        self.b.ncols()
    }

    /// Reads and checks a model file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ModelError> {
        let path = path.as_ref();
        let text = read_text_input(path)?;
        Self::from_json_str(&text).map_err(|e| match e {
            ModelError::Json { source, .. } => ModelError::Json {
                path: path.to_path_buf(),
                source,
            },
            other => other,
        })
    }

    /// Parses and checks a model from JSON text.
    pub fn from_json_str(text: &str) -> Result<Self, ModelError> {
        let file: ModelFile = serde_json::from_str(text).map_err(|source| ModelError::Json {
            path: PathBuf::from("<string>"),
            source,
        })?;
        Self::from_file(file)
    }

    fn from_file(f: ModelFile) -> Result<Self, ModelError> {
        if let Some(fmt) = &f.format {
            if fmt != MODEL_FORMAT {
                return Err(ModelError::Format { found: fmt.clone() });
            }
        }
        if !f.operating_point.speed.is_finite() {
            return Err(field_err(
                "operating_point.speed",
                format!("{} is not finite", f.operating_point.speed),
            ));
        }
        if !is_plain_name(&f.name) {
            return Err(field_err(
                "name",
                format!(
                    "{:?} must be at most {MAX_NAME_BYTES} bytes without control characters",
                    shown(&f.name)
                ),
            ));
        }
        check_signals("states", &f.states)?;
        check_signals("inputs", &f.inputs)?;
        let n = f.states.len();
        let m = f.inputs.len();
        if n == 0 {
            return Err(field_err("states", "is empty"));
        }
        if m == 0 {
            return Err(field_err("inputs", "is empty"));
        }
        let a = matrix("a", &f.a, Some(n), Some(n))?;
        let b = matrix("b", &f.b, Some(n), Some(m))?;
        let e = match &f.e {
            Some(rows) => matrix("e", rows, Some(n), None)?,
            None => DMatrix::identity(n, n),
        };
        let h = match &f.h {
            Some(rows) => matrix("h", rows, None, Some(n))?,
            None => DMatrix::identity(n, n),
        };
        let b_wind = match &f.b_wind {
            Some(rows) => Some(matrix("b_wind", rows, Some(n), Some(WIND_INPUTS))?),
            None => None,
        };
        for (field, size) in [("e (columns)", e.ncols()), ("h (rows)", h.nrows())] {
            if size > MAX_SIGNALS {
                return Err(field_err(
                    field,
                    format!("has {size}, more than the {MAX_SIGNALS} a model may have"),
                ));
            }
        }
        if let Some(trim) = &f.trim {
            check_vector("trim.x", &trim.x, n)?;
            check_vector("trim.u", &trim.u, m)?;
        }
        Ok(LinearModel {
            name: f.name,
            source: f.source,
            operating_point: f.operating_point,
            states: f.states,
            inputs: f.inputs,
            a,
            b,
            e,
            h,
            e_given: f.e.is_some(),
            h_given: f.h.is_some(),
            b_wind,
            trim: f.trim,
            notes: f.notes,
            extra: f.extra,
        })
    }

    /// The model as JSON text in this module's format (`e`/`h` written only
    /// when they were given).
    pub fn to_json_string(&self) -> String {
        let rows = |m: &DMatrix<f64>| -> Vec<Vec<f64>> {
            (0..m.nrows())
                .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
                .collect()
        };
        let file = ModelFile {
            format: Some(MODEL_FORMAT.to_string()),
            name: self.name.clone(),
            source: self.source.clone(),
            operating_point: self.operating_point.clone(),
            states: self.states.clone(),
            inputs: self.inputs.clone(),
            a: rows(&self.a),
            b: rows(&self.b),
            e: self.e_given.then(|| rows(&self.e)),
            h: self.h_given.then(|| rows(&self.h)),
            b_wind: self.b_wind.as_ref().map(rows),
            trim: self.trim.clone(),
            notes: self.notes.clone(),
            extra: self.extra.clone(),
        };
        serde_json::to_string_pretty(&file).expect("a model always serializes")
    }

    /// The body-axis wind inputs, n×2 per m/s of wind along body x and z:
    /// the file's `b_wind`, or else `−A[:, {u, w}]` (module doc) scaled
    /// from m/s to the `u` and `w` states' units; `None` when the model
    /// has neither (no `b_wind`, and no velocity states `u` and `w`).
    pub fn wind_inputs(&self) -> Option<DMatrix<f64>> {
        if let Some(b) = &self.b_wind {
            return Some(b.clone());
        }
        let column = |name: &str| {
            let i = self.state_index(name)?;
            let to_state =
                crate::units::conversion_factor(PhysUnit::MetresPerSecond, self.states[i].unit)?;
            Some(-self.a.column(i) * to_state)
        };
        Some(DMatrix::from_columns(&[column("u")?, column("w")?]))
    }

    /// Index of the state called `name`.
    pub fn state_units(&self) -> Vec<PhysUnit> {
        self.states.iter().map(|s| s.unit).collect()
    }

    pub fn input_units(&self) -> Vec<PhysUnit> {
        self.inputs.iter().map(|s| s.unit).collect()
    }

    pub fn state_index(&self, name: &str) -> Option<usize> {
        self.states.iter().position(|s| s.name == name)
    }

    /// Index of the input called `name`.
    pub fn input_index(&self, name: &str) -> Option<usize> {
        self.inputs.iter().position(|s| s.name == name)
    }
}

/// Checks the signal names (module doc, "Names and sizes").
fn check_signals(field: &str, signals: &[Signal]) -> Result<(), ModelError> {
    match signals_problem(field, signals) {
        Some((field, problem)) => Err(field_err(field, problem)),
        None => Ok(()),
    }
}

/// What is wrong with a list of signals, as (field, problem), by the
/// model's rules (module doc, "Names and sizes"); other files that name
/// signals (a gain schedule) hold theirs to the same.
pub(crate) fn signals_problem(field: &str, signals: &[Signal]) -> Option<(String, String)> {
    if signals.len() > MAX_SIGNALS {
        return Some((
            field.to_string(),
            format!(
                "has {} entries, more than the {MAX_SIGNALS} a model may have",
                signals.len()
            ),
        ));
    }
    for (i, s) in signals.iter().enumerate() {
        let name_field = || format!("{field}[{i}].name");
        if let Some(problem) = field_name_problem(&s.name) {
            return Some((name_field(), format!("{:?}: {problem}", shown(&s.name))));
        }
        if let Some(j) = signals[..i].iter().position(|o| o.name == s.name) {
            return Some((
                name_field(),
                format!("{:?} repeats {field}[{j}].name", shown(&s.name)),
            ));
        }
    }
    None
}

fn check_vector(field: &str, v: &[f64], len: usize) -> Result<(), ModelError> {
    if v.len() != len {
        return Err(field_err(
            field,
            format!("has {} entries, expected {len}", v.len()),
        ));
    }
    if let Some((i, x)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        return Err(field_err(
            format!("{field}[{i}]"),
            format!("{x} is not finite"),
        ));
    }
    Ok(())
}

/// Checks a row-major nested array and turns it into a matrix. `rows`/`cols`
/// are the expected shape where the format fixes it.
fn matrix(
    field: &str,
    data: &[Vec<f64>],
    rows: Option<usize>,
    cols: Option<usize>,
) -> Result<DMatrix<f64>, ModelError> {
    if data.is_empty() || data[0].is_empty() {
        return Err(field_err(field, "is empty"));
    }
    let ncols = data[0].len();
    for (i, row) in data.iter().enumerate() {
        if row.len() != ncols {
            return Err(field_err(
                field,
                format!("row {i} has {} entries but row 0 has {ncols}", row.len()),
            ));
        }
        if let Some((j, x)) = row.iter().enumerate().find(|(_, x)| !x.is_finite()) {
            return Err(field_err(
                format!("{field}[{i}][{j}]"),
                format!("{x} is not finite"),
            ));
        }
    }
    if let Some(r) = rows {
        if data.len() != r {
            return Err(field_err(
                field,
                format!("has {} rows, expected {r} (one per state)", data.len()),
            ));
        }
    }
    if let Some(c) = cols {
        if ncols != c {
            return Err(field_err(
                field,
                format!("has {ncols} columns, expected {c}"),
            ));
        }
    }
    Ok(DMatrix::from_fn(data.len(), ncols, |i, j| data[i][j]))
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"{
        "name": "t", "source": "test",
        "operating_point": {"speed": 10, "unit": "mph"},
        "states": [{"name": "x1", "unit": "m/s"}, {"name": "x2", "unit": "rad"}],
        "inputs": [{"name": "u1", "unit": "rad"}],
        "a": [[-1, 0], [1, -2]], "b": [[1], [0]]
    }"#;

    fn with(key: &str, value: &str) -> String {
        let mut v: serde_json::Value = serde_json::from_str(GOOD).unwrap();
        v[key] = serde_json::from_str(value).unwrap();
        v.to_string()
    }

    fn err_of(text: &str) -> String {
        LinearModel::from_json_str(text).unwrap_err().to_string()
    }

    #[test]
    fn reads_a_good_model_with_identity_structure() {
        let m = LinearModel::from_json_str(GOOD).unwrap();
        assert_eq!((m.n(), m.m()), (2, 1));
        assert_eq!(m.e, DMatrix::identity(2, 2));
        assert_eq!(m.h, DMatrix::identity(2, 2));
        assert!(!m.e_given);
        let again = LinearModel::from_json_str(&m.to_json_string()).unwrap();
        assert_eq!(again, m);
    }

    #[test]
    fn rejects_bad_shapes_and_values_naming_the_field() {
        assert!(err_of(&with("a", "[[1, 2, 3], [1, 2, 3]]")).contains("`a`"));
        assert!(err_of(&with("a", "[[1, 2], [1]]")).contains("row 1"));
        assert!(err_of(&with("b", "[[1, 2], [0, 1]]")).contains("`b`"));
        assert!(err_of(&with("b", "[]")).contains("empty"));
        assert!(err_of(&with("e", "[[1], [0], [0]]")).contains("`e`"));
        assert!(err_of(&with("h", "[[1, 0, 0]]")).contains("`h`"));
        assert!(err_of(&with("states", "[]")).contains("states"));
        assert!(err_of(&with("trim", r#"{"x": [0], "u": [0]}"#)).contains("trim.x"));
        // What was expected, in the file's words, not the Rust type's.
        let msg = err_of(&with("operating_point", "3"));
        assert!(msg.contains("an object with `speed` and `unit`"), "{msg}");
        assert!(err_of("3").contains("a heli linear model"));
        // JSON has no NaN literal, and serde_json refuses a literal that
        // overflows to infinity; the non-finite check is for other producers.
        assert!(err_of(&GOOD.replace("[[-1, 0]", "[[1e999, 0]")).contains("out of range"));
    }

    #[test]
    fn rejects_unknown_units_and_formats() {
        let bad_unit = with(
            "states",
            r#"[{"name": "x1", "unit": "furlong/s"}, {"name": "x2", "unit": "rad"}]"#,
        );
        let msg = err_of(&bad_unit);
        assert!(
            msg.contains("furlong/s") && msg.contains("accepted: m/s, mph"),
            "{msg}"
        );
        let bad_speed = with("operating_point", r#"{"speed": 10, "unit": "mps"}"#);
        assert!(LinearModel::from_json_str(&bad_speed).is_err());
        assert!(err_of(&with("format", r#""heli-linear-model/2""#)).contains("not supported"));
        assert!(err_of(&with("bogus", "1")).contains("bogus"));
    }

    #[test]
    fn non_square_perturbation_structure_is_allowed() {
        let m = LinearModel::from_json_str(&with("e", "[[1], [0]]")).unwrap();
        assert_eq!(m.e.shape(), (2, 1));
        assert!(m.e_given);
    }
}
