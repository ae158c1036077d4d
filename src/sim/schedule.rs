//! The gain-schedule file and interpolation of gains and trim on airspeed.
//!
//! # Format `heli-gain-schedule/1`
//!
//! A JSON object (written by `heli schedule`, one DE design per point):
//!
//! | key | type | meaning |
//! |---|---|---|
//! | `format` | string | `"heli-gain-schedule/1"` |
//! | `name` | string | short identifier |
//! | `states` | array | `[{"name": "u", "unit": "m/s"}, ...]`: the columns of every `k` and the entries of `trim.x` |
//! | `inputs` | array | `[{"name": "delta_coll", "unit": "rad"}, ...]`: the rows of every `k` and the entries of `trim.u` |
//! | `points` | array | the design points, strictly increasing in speed |
//! | `notes` | string, optional | free text |
//!
//! Each point:
//!
//! | key | type | meaning |
//! |---|---|---|
//! | `operating_point` | object | `{"speed": 4, "unit": "mph"}` (as in the model format) |
//! | `k` | m×n array | the gain of `u = u_trim − K (x − x_trim)`, rows = inputs |
//! | `trim` | object | `{"x": [n], "u": [m]}`: trim state and input at this speed, units as above |
//! | `r_c` | number | the design's complex stability radius (finite, ≥ 0) |
//! | `poles` | array | closed-loop poles `[[re, im], ...]` in 1/s |
//! | `model` | string | the linear model the point was designed on, relative to the schedule file's directory; must exist when the file is loaded |
//!
//! # Interpolation
//!
//! [`GainSchedule::at`] is piecewise linear in airspeed (m/s) between
//! neighbouring points, entry by entry in `K`, `x_trim` and `u_trim`, and
//! clamped to the first/last point outside the range. It is therefore
//! continuous everywhere, and equal to the point's values at each point.
//! Linear interpolation of gains does not preserve closed-loop properties
//! between points; that is what the transition scenario checks.

use crate::input::{read_text_input, InputError};
use crate::model::{OperatingPoint, Signal, Trim};
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// The `format` string this version reads and writes.
pub const SCHEDULE_FORMAT: &str = "heli-gain-schedule/1";

/// Errors from reading or checking a gain schedule.
#[derive(Debug, Error)]
pub enum ScheduleError {
    #[error("schedule file: {0}")]
    Input(#[from] InputError),
    #[error("schedule file {path} is not valid JSON for a gain schedule: {source}")]
    Json {
        path: PathBuf,
        source: serde_json::Error,
    },
    #[error("schedule format {found:?} is not supported (this build reads {SCHEDULE_FORMAT:?})")]
    Format { found: String },
    #[error("field `{field}`: {problem}")]
    Field { field: String, problem: String },
    #[error("points[{index}].model: file {path} does not exist (paths are relative to the schedule file's directory)")]
    MissingModel { index: usize, path: PathBuf },
}

fn field_err(field: impl Into<String>, problem: impl Into<String>) -> ScheduleError {
    ScheduleError::Field {
        field: field.into(),
        problem: problem.into(),
    }
}

/// Gains and trim at one airspeed: the data the control law needs.
#[derive(Debug, Clone, PartialEq)]
pub struct GainPoint {
    /// m×n.
    pub k: DMatrix<f64>,
    pub x_trim: DVector<f64>,
    pub u_trim: DVector<f64>,
}

/// One design point of a schedule.
#[derive(Debug, Clone, PartialEq)]
pub struct SchedulePoint {
    pub operating_point: OperatingPoint,
    pub gains: GainPoint,
    pub r_c: f64,
    pub poles: Vec<Complex64>,
    /// The model path as written (relative to the schedule file's directory).
    pub model: String,
}

impl SchedulePoint {
    pub fn speed_mps(&self) -> f64 {
        self.operating_point.speed().mps()
    }
}

/// A checked gain schedule: points strictly increasing in speed, every
/// matrix of the shape `states`/`inputs` say. Built only through
/// [`GainSchedule::new`] or a loader, so the checks always hold.
#[derive(Debug, Clone, PartialEq)]
pub struct GainSchedule {
    name: String,
    states: Vec<Signal>,
    inputs: Vec<Signal>,
    points: Vec<SchedulePoint>,
    notes: Option<String>,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(
    deny_unknown_fields,
    expecting = "a heli gain schedule (a JSON object)"
)]
struct ScheduleFile {
    format: String,
    name: String,
    states: Vec<Signal>,
    inputs: Vec<Signal>,
    points: Vec<PointFile>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    notes: Option<String>,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a schedule point object")]
struct PointFile {
    operating_point: OperatingPoint,
    k: Vec<Vec<f64>>,
    trim: Trim,
    r_c: f64,
    poles: Vec<[f64; 2]>,
    model: String,
}

impl GainSchedule {
    /// A schedule from its parts, checked as a loaded file is (except that
    /// model files are not looked up).
    pub fn new(
        name: String,
        states: Vec<Signal>,
        inputs: Vec<Signal>,
        points: Vec<SchedulePoint>,
        notes: Option<String>,
    ) -> Result<Self, ScheduleError> {
        let s = GainSchedule {
            name,
            states,
            inputs,
            points,
            notes,
        };
        s.check()?;
        Ok(s)
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    /// The columns of every gain.
    pub fn states(&self) -> &[Signal] {
        &self.states
    }

    /// The rows of every gain.
    pub fn inputs(&self) -> &[Signal] {
        &self.inputs
    }

    /// The design points, strictly increasing in speed (never empty).
    pub fn points(&self) -> &[SchedulePoint] {
        &self.points
    }

    pub fn notes(&self) -> Option<&str> {
        self.notes.as_deref()
    }

    /// Reads a schedule file and checks it, including that every point's
    /// model file exists relative to the file's directory.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ScheduleError> {
        let path = path.as_ref();
        let text = read_text_input(path)?;
        let s = Self::parse(&text).map_err(|e| match e {
            ScheduleError::Json { source, .. } => ScheduleError::Json {
                path: path.to_path_buf(),
                source,
            },
            other => other,
        })?;
        for (index, model) in s.model_files(path).enumerate() {
            match crate::input::find_regular_file(&model) {
                Ok(Some(_)) => {}
                Ok(None) => return Err(ScheduleError::MissingModel { index, path: model }),
                // A FIFO, a directory, a file that cannot be read.
                Err(e) => return Err(field_err(format!("points[{index}].model"), e.to_string())),
            }
        }
        Ok(s)
    }

    /// Each point's model file, for the schedule read from `path` (the
    /// points' paths are relative to its directory).
    pub fn model_files<'a>(&'a self, path: &'a Path) -> impl Iterator<Item = PathBuf> + 'a {
        let dir = path.parent().unwrap_or(Path::new("."));
        self.points.iter().map(move |p| dir.join(&p.model))
    }

    /// Parses and checks schedule JSON (model files are not looked up).
    pub fn parse(text: &str) -> Result<Self, ScheduleError> {
        let f: ScheduleFile = serde_json::from_str(text).map_err(|source| ScheduleError::Json {
            path: PathBuf::from("<string>"),
            source,
        })?;
        if f.format != SCHEDULE_FORMAT {
            return Err(ScheduleError::Format { found: f.format });
        }
        let (n, m) = (f.states.len(), f.inputs.len());
        let points = f
            .points
            .into_iter()
            .enumerate()
            .map(|(i, p)| {
                let k = matrix(&format!("points[{i}].k"), &p.k, m, n)?;
                Ok(SchedulePoint {
                    operating_point: p.operating_point,
                    gains: GainPoint {
                        k,
                        x_trim: vector(&format!("points[{i}].trim.x"), &p.trim.x, n)?,
                        u_trim: vector(&format!("points[{i}].trim.u"), &p.trim.u, m)?,
                    },
                    r_c: p.r_c,
                    poles: p
                        .poles
                        .iter()
                        .map(|[re, im]| Complex64::new(*re, *im))
                        .collect(),
                    model: p.model,
                })
            })
            .collect::<Result<Vec<_>, ScheduleError>>()?;
        Self::new(f.name, f.states, f.inputs, points, f.notes)
    }

    fn check(&self) -> Result<(), ScheduleError> {
        let (n, m) = (self.states.len(), self.inputs.len());
        if n == 0 {
            return Err(field_err("states", "is empty"));
        }
        if m == 0 {
            return Err(field_err("inputs", "is empty"));
        }
        for (field, signals) in [("states", &self.states), ("inputs", &self.inputs)] {
            if let Some((field, problem)) = crate::model::signals_problem(field, signals) {
                return Err(field_err(field, problem));
            }
        }
        if self.points.is_empty() {
            return Err(field_err("points", "is empty"));
        }
        let mut last: Option<f64> = None;
        for (i, p) in self.points.iter().enumerate() {
            let v = p.speed_mps();
            if !v.is_finite() {
                return Err(field_err(
                    format!("points[{i}].operating_point.speed"),
                    format!("{v} is not finite"),
                ));
            }
            if let Some(prev) = last {
                if v <= prev {
                    return Err(field_err(
                        format!("points[{i}].operating_point"),
                        format!("{} ({v} m/s) is not above the previous point ({prev} m/s); points must increase strictly in speed", p.operating_point.speed()),
                    ));
                }
            }
            last = Some(v);
            let g = &p.gains;
            if g.k.shape() != (m, n) || g.x_trim.len() != n || g.u_trim.len() != m {
                return Err(field_err(
                    format!("points[{i}]"),
                    format!(
                        "gain {}×{} / trim {} + {} does not match {m} inputs and {n} states",
                        g.k.nrows(),
                        g.k.ncols(),
                        g.x_trim.len(),
                        g.u_trim.len()
                    ),
                ));
            }
            if g.k
                .iter()
                .chain(g.x_trim.iter())
                .chain(g.u_trim.iter())
                .any(|v| !v.is_finite())
            {
                return Err(field_err(
                    format!("points[{i}]"),
                    "gain or trim has a non-finite entry",
                ));
            }
            if !(p.r_c.is_finite() && p.r_c >= 0.0) {
                return Err(field_err(
                    format!("points[{i}].r_c"),
                    format!("{} must be finite and ≥ 0", p.r_c),
                ));
            }
            if p.poles
                .iter()
                .any(|z| !(z.re.is_finite() && z.im.is_finite()))
            {
                return Err(field_err(
                    format!("points[{i}].poles"),
                    "has a non-finite pole",
                ));
            }
            if p.model.trim().is_empty() {
                return Err(field_err(format!("points[{i}].model"), "is empty"));
            }
        }
        Ok(())
    }

    /// The schedule as JSON text in this module's format.
    pub fn to_json_string(&self) -> String {
        let rows = |k: &DMatrix<f64>| -> Vec<Vec<f64>> {
            (0..k.nrows())
                .map(|i| k.row(i).iter().copied().collect())
                .collect()
        };
        let file = ScheduleFile {
            format: SCHEDULE_FORMAT.to_string(),
            name: self.name.clone(),
            states: self.states.clone(),
            inputs: self.inputs.clone(),
            points: self
                .points
                .iter()
                .map(|p| PointFile {
                    operating_point: p.operating_point.clone(),
                    k: rows(&p.gains.k),
                    trim: Trim {
                        x: p.gains.x_trim.iter().copied().collect(),
                        u: p.gains.u_trim.iter().copied().collect(),
                    },
                    r_c: p.r_c,
                    poles: p.poles.iter().map(|z| [z.re, z.im]).collect(),
                    model: p.model.clone(),
                })
                .collect(),
            notes: self.notes.clone(),
        };
        serde_json::to_string_pretty(&file).expect("a schedule always serializes")
    }

    /// Gains and trim at `speed_mps`: piecewise linear between points,
    /// clamped outside. A non-finite speed clamps to the nearest end
    /// (NaN to the first point) so the law never sees a NaN gain.
    pub fn at(&self, speed_mps: f64) -> GainPoint {
        let first = &self.points[0];
        let last = &self.points[self.points.len() - 1];
        if speed_mps.is_nan() || speed_mps <= first.speed_mps() {
            return first.gains.clone();
        }
        if speed_mps >= last.speed_mps() {
            return last.gains.clone();
        }
        // The loop finds the segment [lo, hi] holding the speed; it exists
        // because the speed lies strictly inside the range.
        let hi = self
            .points
            .iter()
            .position(|p| p.speed_mps() > speed_mps)
            .expect("speed is below the last point");
        let (a, b) = (&self.points[hi - 1], &self.points[hi]);
        let t = (speed_mps - a.speed_mps()) / (b.speed_mps() - a.speed_mps());
        let lerp_m = |x: &DMatrix<f64>, y: &DMatrix<f64>| x * (1.0 - t) + y * t;
        let lerp_v = |x: &DVector<f64>, y: &DVector<f64>| x * (1.0 - t) + y * t;
        GainPoint {
            k: lerp_m(&a.gains.k, &b.gains.k),
            x_trim: lerp_v(&a.gains.x_trim, &b.gains.x_trim),
            u_trim: lerp_v(&a.gains.u_trim, &b.gains.u_trim),
        }
    }
}

fn matrix(
    field: &str,
    rows: &[Vec<f64>],
    m: usize,
    n: usize,
) -> Result<DMatrix<f64>, ScheduleError> {
    if rows.len() != m || rows.iter().any(|r| r.len() != n) {
        let shape: Vec<usize> = rows.iter().map(Vec::len).collect();
        return Err(field_err(
            field,
            format!("has row lengths {shape:?}, expected {m} rows of {n} (inputs × states)"),
        ));
    }
    Ok(DMatrix::from_fn(m, n, |i, j| rows[i][j]))
}

fn vector(field: &str, v: &[f64], len: usize) -> Result<DVector<f64>, ScheduleError> {
    if v.len() != len {
        return Err(field_err(
            field,
            format!("has {} entries, expected {len}", v.len()),
        ));
    }
    Ok(DVector::from_column_slice(v))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::sig;
    use crate::units::SpeedUnit;
    use proptest::prelude::*;

    fn point(speed_mph: f64, scale: f64) -> SchedulePoint {
        SchedulePoint {
            operating_point: OperatingPoint {
                speed: speed_mph,
                unit: SpeedUnit::MilesPerHour,
                altitude_m: None,
            },
            gains: GainPoint {
                k: DMatrix::from_row_slice(1, 2, &[scale, -2.0 * scale]),
                x_trim: DVector::from_column_slice(&[speed_mph * 0.44704, scale]),
                u_trim: DVector::from_column_slice(&[0.1 * scale]),
            },
            r_c: 1.0,
            poles: vec![Complex64::new(-2.0, 1.0)],
            model: "m.json".into(),
        }
    }

    fn schedule(points: Vec<SchedulePoint>) -> Result<GainSchedule, ScheduleError> {
        GainSchedule::new(
            "t".into(),
            vec![sig("u", "m/s"), sig("q", "rad/s")],
            vec![sig("d", "rad")],
            points,
            None,
        )
    }

    /// Interpolation of small numbers: a few ulps.
    const TOL: f64 = 1e-12;

    #[test]
    fn interpolates_between_points_and_clamps_outside() {
        let s = schedule(vec![point(4.0, 1.0), point(10.0, 3.0), point(16.0, 4.0)]).unwrap();
        // Half-way between 4 and 10 mph: gain scale (1 + 3) / 2 = 2.
        let mid = s.at(7.0 * 0.44704);
        assert!((mid.k[(0, 0)] - 2.0).abs() < TOL && (mid.k[(0, 1)] + 4.0).abs() < TOL);
        assert!((mid.u_trim[0] - 0.2).abs() < TOL);
        assert_eq!(s.at(0.0), s.points()[0].gains);
        assert_eq!(s.at(100.0), s.points()[2].gains);
        assert_eq!(s.at(f64::NAN), s.points()[0].gains);
        assert_eq!(s.at(10.0 * 0.44704), s.points()[1].gains);
    }

    #[test]
    fn round_trips_and_rejects_bad_files() {
        let s = schedule(vec![point(4.0, 1.0), point(16.0, 4.0)]).unwrap();
        let again = GainSchedule::parse(&s.to_json_string()).unwrap();
        assert_eq!(again, s);
        let e = schedule(vec![point(10.0, 1.0), point(4.0, 4.0)]).unwrap_err();
        assert!(e.to_string().contains("increase strictly"), "{e}");
        let text = s
            .to_json_string()
            .replace("heli-gain-schedule/1", "heli-gain-schedule/9");
        assert!(matches!(
            GainSchedule::parse(&text),
            Err(ScheduleError::Format { .. })
        ));
        let mut v: serde_json::Value = serde_json::from_str(&s.to_json_string()).unwrap();
        v["points"][1]["k"] = serde_json::json!([[1.0]]);
        let e = GainSchedule::parse(&v.to_string()).unwrap_err();
        assert!(e.to_string().contains("points[1].k"), "{e}");
        v["points"][1]["bogus"] = serde_json::json!(1);
        assert!(GainSchedule::parse(&v.to_string())
            .unwrap_err()
            .to_string()
            .contains("bogus"));
        // Signal names follow a model's rules: one name twice is refused.
        let twice = GainSchedule::new(
            "t".into(),
            vec![sig("u", "m/s"), sig("u", "m/s")],
            vec![sig("d", "rad")],
            vec![point(4.0, 1.0)],
            None,
        )
        .unwrap_err();
        assert!(twice.to_string().contains("states[1].name"), "{twice}");
    }

    #[test]
    fn load_requires_point_models_next_to_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let s = schedule(vec![point(4.0, 1.0)]).unwrap();
        let path = dir.path().join("schedule.json");
        std::fs::write(&path, s.to_json_string()).unwrap();
        assert!(matches!(
            GainSchedule::load(&path),
            Err(ScheduleError::MissingModel { index: 0, .. })
        ));
        std::fs::write(dir.path().join("m.json"), "{}").unwrap();
        assert!(GainSchedule::load(&path).is_ok());
    }

    proptest! {
        /// No jumps: a step of h in speed moves every entry by at most the
        /// steepest segment slope times h (plus rounding), including across
        /// the schedule points themselves and at the clamped ends.
        #[test]
        fn interpolation_is_continuous(
            gaps in proptest::collection::vec(0.5f64..5.0, 1..5),
            scales in proptest::collection::vec(-10.0f64..10.0, 5),
            v in 0.0f64..30.0,
            h in 1e-9f64..1e-3,
        ) {
            let mut speed = 2.0;
            let mut pts = vec![point(speed, scales[0])];
            for (i, g) in gaps.iter().enumerate() {
                speed += g;
                pts.push(point(speed, scales[i + 1]));
            }
            let s = schedule(pts).unwrap();
            // Largest entry change per m/s over all segments.
            let slope = s.points().windows(2).map(|w| {
                let dv = w[1].speed_mps() - w[0].speed_mps();
                let dk = (&w[1].gains.k - &w[0].gains.k).abs().max();
                let dx = (&w[1].gains.x_trim - &w[0].gains.x_trim).abs().max();
                let du = (&w[1].gains.u_trim - &w[0].gains.u_trim).abs().max();
                dk.max(dx).max(du) / dv
            }).fold(0.0, f64::max);
            let a = s.at(v);
            let b = s.at(v + h);
            let jump = (&a.k - &b.k).abs().max()
                .max((&a.x_trim - &b.x_trim).abs().max())
                .max((&a.u_trim - &b.u_trim).abs().max());
            prop_assert!(jump <= slope * h + 1e-12, "jump {jump} > {slope} * {h}");
            // At every point, both one-sided limits equal the point's values.
            for p in s.points() {
                let left = s.at(p.speed_mps() - 1e-10);
                let right = s.at(p.speed_mps() + 1e-10);
                prop_assert!((&left.k - &p.gains.k).abs().max() <= slope * 1e-10 + 1e-12);
                prop_assert!((&right.k - &p.gains.k).abs().max() <= slope * 1e-10 + 1e-12);
            }
        }
    }
}
