//! Integral action: a linear model augmented with the integral of the
//! error of chosen speed states (`heli design --integral u[,w]`), so that
//! a state-feedback gain on the augmented model carries an integrator and a
//! steady disturbance (a head wind) leaves no steady speed error.
//!
//! For each integrated state `x_i` (a speed, e.g. `u` in m/s) the model
//! gains the state `int_<x_i>` in metres with `d/dt int_x = x − x_ref`:
//! the model's `x` is already the deviation from the trim (the reference),
//! so its row of `A` is the unit conversion of `x` to m/s on column `i`
//! and zero elsewhere, its rows of `B` zero. The integrators are inserted
//! right after the model's design states, so a `-servo` model keeps its
//! servo states last (as [`super::point`] requires) and the gain feeds back
//! `[design states, integrators]` (2×6 for `--integral u` on the X-Cell's
//! 5 design states, 2×7 with `w`).
//!
//! The perturbation channel `(E, H)` of the robustness measure leaves the
//! integrators out (a zero row of `E`, a zero column of `H`): they are the
//! controller's own exact arithmetic, not uncertain plant dynamics.
//!
//! Discrete evaluation ([`super::point::Timing::Discrete`]) discretizes
//! the augmented model by ZOH like any other, so the integrator gains
//! `∫ x dt` over the frame; the control law ([`crate::sim::law`]) sums
//! `x_k · T` (forward Euler). The two differ by a fraction of a frame of
//! lag on a mode that the region keeps below 30 rad/s, against a frame
//! rate of 628 rad/s at 100 Hz.
//!
//! Names are the contract: the gains file, the schedule and the run log
//! carry the integrators by these names ([`state_name`],
//! [`integrated_state`]), and the control law recognizes them as its own
//! states rather than plant fields.

use crate::model::{LinearModel, Signal, Trim};
use crate::units::{conversion_factor, Dimension, PhysUnit};
use nalgebra::DMatrix;
use thiserror::Error;

/// The prefix of an integrator state's name: `int_u` integrates `u`.
pub const PREFIX: &str = "int_";

/// The unit of every integrator state: the integral of a speed.
pub const UNIT: PhysUnit = PhysUnit::Metres;

/// The states `--integral` may name: the airspeed components a steady wind
/// offsets (issue: `u`, and optionally `w`).
pub const INTEGRABLE: [&str; 2] = ["u", "w"];

#[derive(Debug, Error)]
pub enum IntegralError {
    #[error(transparent)]
    Point(#[from] super::point::PointError),
    #[error("--integral {given:?}: `{name}` is not an integrable state (one or more of {}, or `none`)", INTEGRABLE.join(", "))]
    Unknown { given: String, name: String },
    #[error("--integral {given:?}: `{name}` is named twice")]
    Twice { given: String, name: String },
    #[error("model {model:?} has no design state `{name}` to integrate (design states: {states})")]
    NoState {
        model: String,
        name: String,
        states: String,
    },
    #[error("model {model:?}: state `{name}` is in {unit}, not a speed, so its integral is not a length")]
    NotSpeed {
        model: String,
        name: String,
        unit: PhysUnit,
    },
    #[error("model {model:?} already has a state `{name}`")]
    Taken { model: String, name: String },
}

/// Which states are integrated, in the order their integrators follow the
/// design states. Empty: no integral action (the paper's design).
#[derive(Debug, Clone, Default, PartialEq, Eq, Hash)]
pub struct Integral {
    states: Vec<String>,
}

impl Integral {
    /// No integral action.
    pub fn none() -> Self {
        Integral::default()
    }

    /// The integral of `u` alone: the preset's choice ([`super::preset`]).
    pub fn u() -> Self {
        Integral {
            states: vec!["u".to_string()],
        }
    }

    /// Reads the CLI's list: `u`, `u,w`, `w`, or `none`.
    pub fn parse(text: &str) -> Result<Self, IntegralError> {
        let given = text.trim();
        if given.eq_ignore_ascii_case("none") {
            return Ok(Integral::none());
        }
        let mut states: Vec<String> = Vec::new();
        for name in given.split(',').map(str::trim) {
            if !INTEGRABLE.contains(&name) {
                return Err(IntegralError::Unknown {
                    given: given.to_string(),
                    name: name.to_string(),
                });
            }
            if states.iter().any(|s| s == name) {
                return Err(IntegralError::Twice {
                    given: given.to_string(),
                    name: name.to_string(),
                });
            }
            states.push(name.to_string());
        }
        Ok(Integral { states })
    }

    /// The integrals that state names (a gains file's, a schedule's) carry:
    /// every `int_<x>` among them, in their order.
    pub fn of_names<'a>(names: impl IntoIterator<Item = &'a str>) -> Self {
        Integral {
            states: names
                .into_iter()
                .filter_map(integrated_state)
                .map(str::to_string)
                .collect(),
        }
    }

    pub fn is_none(&self) -> bool {
        self.states.is_empty()
    }

    /// The integrated states' names.
    pub fn states(&self) -> &[String] {
        &self.states
    }

    /// The CLI's spelling: `u,w`, or `none`.
    pub fn label(&self) -> String {
        if self.is_none() {
            "none".to_string()
        } else {
            self.states.join(",")
        }
    }
}

/// The integrator state of `state`: `u` → `int_u`.
pub fn state_name(state: &str) -> String {
    format!("{PREFIX}{state}")
}

/// The state an integrator state integrates: `int_u` → `u`; `None` for a
/// name that is not an integrator's.
pub fn integrated_state(name: &str) -> Option<&str> {
    name.strip_prefix(PREFIX).filter(|s| !s.is_empty())
}

/// The factor from a speed in `speed_unit` held for one second to a length
/// in `length_unit` (1 mph · 1 s = 0.44704 m); `None` unless the units are
/// a speed and a length. The design's augmentation and the control law's
/// integrators both scale by it, so a gain means the same in both.
pub fn integration_factor(speed_unit: PhysUnit, length_unit: PhysUnit) -> Option<f64> {
    if speed_unit.dimension() != Dimension::Speed || length_unit.dimension() != Dimension::Length {
        return None;
    }
    Some(
        conversion_factor(speed_unit, PhysUnit::MetresPerSecond)?
            * conversion_factor(PhysUnit::Metres, length_unit)?,
    )
}

/// `model` with the integrators of `integral` (module doc); the model
/// itself when `integral` is none. The name is kept, so a `-servo` model
/// stays one.
pub fn augment(model: &LinearModel, integral: &Integral) -> Result<LinearModel, IntegralError> {
    if integral.is_none() {
        return Ok(model.clone());
    }
    let n_k = super::point::feedback_states(model)?;
    insert(model, integral, n_k)
}

/// `model` with the integrators of `integral` after all of its states, for
/// a model that is not split into design and servo states (the plant's
/// full linearization that the run's preflight closes the law on); any of
/// its states may be integrated.
pub fn append(model: &LinearModel, integral: &Integral) -> Result<LinearModel, IntegralError> {
    if integral.is_none() {
        return Ok(model.clone());
    }
    insert(model, integral, model.n())
}

/// `model` with the integrators of `integral` inserted at index `n_k`, of
/// states among the first `n_k`.
fn insert(
    model: &LinearModel,
    integral: &Integral,
    n_k: usize,
) -> Result<LinearModel, IntegralError> {
    let (n, m, c) = (model.n(), model.m(), integral.states.len());
    let mut rows = Vec::with_capacity(c);
    for name in &integral.states {
        let int_name = state_name(name);
        if model.states.iter().any(|s| s.name == int_name) {
            return Err(IntegralError::Taken {
                model: model.name.clone(),
                name: int_name,
            });
        }
        let i = model.states[..n_k]
            .iter()
            .position(|s| &s.name == name)
            .ok_or_else(|| IntegralError::NoState {
                model: model.name.clone(),
                name: name.clone(),
                states: model.states[..n_k]
                    .iter()
                    .map(|s| s.name.as_str())
                    .collect::<Vec<_>>()
                    .join(" "),
            })?;
        let unit = model.states[i].unit;
        let to_mps = integration_factor(unit, UNIT).ok_or_else(|| IntegralError::NotSpeed {
            model: model.name.clone(),
            name: name.clone(),
            unit,
        })?;
        rows.push((i, to_mps));
    }
    // Old state j sits at new index `at(j)`: integrators at n_k..n_k + c.
    let at = |j: usize| if j < n_k { j } else { j + c };
    let size = n + c;
    let mut a = DMatrix::zeros(size, size);
    let mut b = DMatrix::zeros(size, m);
    let mut e = DMatrix::zeros(size, model.e.ncols());
    let mut h = DMatrix::zeros(model.h.nrows(), size);
    for j in 0..n {
        for l in 0..n {
            a[(at(j), at(l))] = model.a[(j, l)];
        }
        b.row_mut(at(j)).copy_from(&model.b.row(j));
        e.row_mut(at(j)).copy_from(&model.e.row(j));
        h.column_mut(at(j)).copy_from(&model.h.column(j));
    }
    for (r, &(i, to_mps)) in rows.iter().enumerate() {
        a[(n_k + r, i)] = to_mps;
    }
    // The integrators integrate the speed states, which carry the wind
    // already: their rows of the wind inputs are zero.
    let b_wind = model.b_wind.as_ref().map(|bw| {
        let mut out = DMatrix::zeros(size, bw.ncols());
        for j in 0..n {
            out.row_mut(at(j)).copy_from(&bw.row(j));
        }
        out
    });
    let mut states = model.states[..n_k].to_vec();
    states.extend(integral.states.iter().map(|s| Signal {
        name: state_name(s),
        unit: UNIT,
    }));
    states.extend_from_slice(&model.states[n_k..]);
    let trim = model.trim.as_ref().map(|t| {
        let mut x = t.x[..n_k].to_vec();
        x.extend(std::iter::repeat_n(0.0, c));
        x.extend_from_slice(&t.x[n_k..]);
        Trim { x, u: t.u.clone() }
    });
    Ok(LinearModel {
        states,
        a,
        b,
        e,
        h,
        // The channel leaves the integrators out, which the default
        // (identity) would not: it is given from here on.
        e_given: true,
        h_given: true,
        b_wind,
        trim,
        ..model.clone()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::paper_data::paper_model;

    fn servo_model() -> LinearModel {
        LinearModel::load(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/aircraft/xcell60/linear/jsbsim-realistic-10mph-servo.json"
        ))
        .unwrap()
    }

    #[test]
    fn integration_factor_follows_the_unit_definitions() {
        // Exact by definition (NIST SP 811, appendix B): 1 mi = 1609.344 m,
        // 1 ft = 0.3048 m, so 1 mph for 1 s is 1609.344 / 3600 m.
        const EXACT_TOL: f64 = 1e-15;
        let mph_m = integration_factor(PhysUnit::MilesPerHour, PhysUnit::Metres).unwrap();
        assert!((mph_m - 0.44704).abs() < EXACT_TOL);
        let fps_ft = integration_factor(PhysUnit::FeetPerSecond, PhysUnit::Feet).unwrap();
        assert!((fps_ft - 1.0).abs() < EXACT_TOL);
        let mps_ft = integration_factor(PhysUnit::MetresPerSecond, PhysUnit::Feet).unwrap();
        assert!((mps_ft * 0.3048 - 1.0).abs() < EXACT_TOL);
        assert_eq!(
            integration_factor(PhysUnit::Degrees, PhysUnit::Metres),
            None
        );
        assert_eq!(
            integration_factor(PhysUnit::MetresPerSecond, PhysUnit::Degrees),
            None
        );
    }

    #[test]
    fn parses_the_cli_list() {
        assert_eq!(Integral::parse("u").unwrap(), Integral::u());
        assert_eq!(Integral::parse(" u, w ").unwrap().states(), ["u", "w"]);
        assert!(Integral::parse("none").unwrap().is_none());
        assert!(matches!(
            Integral::parse("q"),
            Err(IntegralError::Unknown { .. })
        ));
        assert!(matches!(
            Integral::parse("u,u"),
            Err(IntegralError::Twice { .. })
        ));
        assert_eq!(
            Integral::of_names(["u", "int_w", "q", "int_u"]).states(),
            ["w", "u"]
        );
        assert_eq!(integrated_state("int_"), None);
        assert_eq!(state_name("u"), "int_u");
    }

    /// On a servo model the integrators go between the design and the servo
    /// states, their rows integrate the named states, and every other entry
    /// is the model's, moved.
    #[test]
    fn augments_a_servo_model_before_its_servos() {
        let model = servo_model();
        let aug = augment(&model, &Integral::parse("u,w").unwrap()).unwrap();
        let names: Vec<&str> = aug.states.iter().map(|s| s.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "u",
                "w",
                "q",
                "theta",
                "a1",
                "int_u",
                "int_w",
                "servo_coll",
                "servo_lon"
            ]
        );
        assert_eq!(aug.name, model.name);
        assert_eq!(super::super::point::feedback_states(&aug).unwrap(), 7);
        // Integrator rows: d/dt int_u = u, d/dt int_w = w; nothing else.
        for (row, col) in [(5, 0), (6, 1)] {
            for j in 0..9 {
                assert_eq!(aug.a[(row, j)], if j == col { 1.0 } else { 0.0 });
            }
            assert!(aug.b.row(row).iter().all(|&v| v == 0.0));
            assert!(aug.e.row(row).iter().all(|&v| v == 0.0));
            assert!(aug.h.column(row).iter().all(|&v| v == 0.0));
        }
        // The servo block moved by two, exactly.
        assert_eq!(aug.a[(7, 7)], model.a[(5, 5)]);
        assert_eq!(aug.a[(0, 8)], model.a[(0, 6)]);
        assert_eq!(aug.b[(8, 1)], model.b[(6, 1)]);
        // No integrator feeds the plant.
        assert!(aug.a.column(5).iter().all(|&v| v == 0.0));
    }

    /// Integrators add a pole at 0 each and keep the model's own (the
    /// augmented A is block triangular).
    #[test]
    fn augmented_poles_are_the_models_and_zeros() {
        let model = paper_model();
        let aug = augment(&model, &Integral::u()).unwrap();
        let mut poles = crate::control::eigenvalues(&aug.a).unwrap();
        let mut own = crate::control::eigenvalues(&model.a).unwrap();
        let key = |p: &num_complex::Complex64| (p.re, p.im);
        poles.sort_by(|a, b| key(a).partial_cmp(&key(b)).unwrap());
        own.push(num_complex::Complex64::new(0.0, 0.0));
        own.sort_by(|a, b| key(a).partial_cmp(&key(b)).unwrap());
        for (p, q) in poles.iter().zip(&own) {
            // Eigenvalues of one matrix with one exact zero row added.
            assert!((p - q).norm() < 1e-9, "{p} vs {q}");
        }
    }

    #[test]
    fn refuses_what_it_cannot_integrate() {
        let model = paper_model();
        let aug = augment(&model, &Integral::u()).unwrap();
        assert!(matches!(
            augment(&aug, &Integral::u()),
            Err(IntegralError::Taken { .. })
        ));
        let mut no_w = model.clone();
        no_w.states[1].name = "vz".into();
        assert!(matches!(
            augment(&no_w, &Integral::parse("w").unwrap()),
            Err(IntegralError::NoState { .. })
        ));
        let mut angle = model.clone();
        angle.states[0].unit = PhysUnit::Radians;
        assert!(matches!(
            augment(&angle, &Integral::u()),
            Err(IntegralError::NotSpeed { .. })
        ));
        assert_eq!(augment(&model, &Integral::none()).unwrap(), model);
    }
}
