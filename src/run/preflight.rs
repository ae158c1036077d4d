//! The preflight check of `heli run`: is the run's control law stable, as a
//! linear small-signal loop, on the plant's full linearization at the run's
//! frame rate with its input delay (and, on the realistic profile, its
//! servo states)?
//!
//! # The loop
//!
//! The plant is the full linear model `x' = A x + B u` of the flown trim
//! (on JSBSim the host's own linearization about the run's trim, as the
//! lateral stabilizer is designed on, [`super::stabilizer`]; on a linear
//! plant its model). Every state feedback the law applies is bound to it
//! **by signal name**, with unit conversion: the controller's gain on its
//! states and inputs, and the lateral stabilizer's on `[v p r phi b1 psi]`
//! (the plant model then carries the heading the stabilizer appends,
//! [`super::stabilizer::with_heading_state`]). A plant state no feedback names is
//! not fed back; a plant input no feedback drives is held at its trim. The
//! result is one gain `F` (plant inputs × plant states), `u = −F x`.
//!
//! The loop is closed at the run's frame time `T` with its `N` frames of
//! input delay as a discrete design closes it (`design::point`): the
//! zero-order-hold plant, the delay line, `A_cl = A₀ − G F`. Actuator
//! limits are ignored (this is the small-signal check), and so are the
//! sensors (noise, bias and latency).
//!
//! The law is stable iff the spectral radius of `A_cl` is below 1 (within
//! [`UNIT_CIRCLE_TOL`]). The worst pole is reported in the z-plane and as
//! its continuous equivalent `s = ln(z)/T`.
//!
//! # Extra controller states
//!
//! A law with states of its own feeds them back like any other state, by
//! name: the run appends their rows to the plant model (as the
//! stabilizer's heading is appended), so the law's gain binds to them. The
//! integrators of integral action (`int_u`, `int_w`) are appended by
//! [`crate::design::integral::append`], as the continuous integral of the
//! speed's deviation (the law's forward-Euler sum differs from it by a
//! fraction of a frame, `design::integral`). A feedback on a state the model
//! does not have is refused ([`PreflightError::UnknownState`]).

use crate::control::{eigenvalues, s_of_z, ControlError};
use crate::design::point::{DesignPoint, PointError, Timing};
use crate::model::{LinearModel, Signal};
use crate::units::conversion_factor;
use nalgebra::DMatrix;
use num_complex::Complex64;
use serde_json::{json, Value};
use thiserror::Error;

/// How far outside the unit circle a pole may lie and still count as
/// stable: the rounding of the eigenvalues, not a dynamic. The QR
/// iteration's backward error is about `n ε ‖A_cl‖`, with `n` ≤ 20 loop
/// states and `‖A_cl‖` of order 1 for a discrete loop (its entries are
/// `e^{AT}` and the gains times `∫e^{As}ds B`), about 1e-14; a neutral
/// mode (a pole at z = 1 that no feedback moves) must not be called
/// unstable for that. A pole at this |z| grows by e in 1e9 frames, 11
/// days at 1 kHz: no run flies that long ([`crate::sim::scenario::MAX_FRAMES`]).
pub const UNIT_CIRCLE_TOL: f64 = 1e-9;

#[derive(Debug, Error)]
pub enum PreflightError {
    #[error("the law feeds back state `{name}`, which the plant's linearization {model} does not have (it has: {have})")]
    UnknownState {
        name: String,
        model: String,
        have: String,
    },
    #[error("the law drives input `{name}`, which the plant's linearization {model} does not have (it has: {have})")]
    UnknownInput {
        name: String,
        model: String,
        have: String,
    },
    #[error("the law's `{name}` is in {law}, the plant's linearization has it in {plant}")]
    Unit {
        name: String,
        law: String,
        plant: String,
    },
    #[error("the law's gain is {rows}×{cols}, but it names {inputs} inputs and {states} states")]
    GainShape {
        rows: usize,
        cols: usize,
        inputs: usize,
        states: usize,
    },
    #[error("plant input `{0}` is driven by two feedbacks")]
    DrivenTwice(String),
    #[error(transparent)]
    Point(#[from] PointError),
    /// The law's integrators could not be added to the plant's model.
    #[error("the law's integrators: {0}")]
    Integral(#[from] crate::design::integral::IntegralError),
    #[error("closed-loop poles: {0}")]
    Eigen(#[from] ControlError),
}

impl PreflightError {
    /// Whether the law or the scenario is at fault (exit 2), not the
    /// numerics (exit 3).
    pub fn is_input(&self) -> bool {
        match self {
            PreflightError::Point(e) => e.is_input(),
            PreflightError::Eigen(_) => false,
            _ => true,
        }
    }
}

/// One state feedback `u = −K x` of the law, in its own signals' units.
#[derive(Debug, Clone, Copy)]
pub struct Feedback<'a> {
    pub states: &'a [Signal],
    pub inputs: &'a [Signal],
    /// inputs × states.
    pub k: &'a DMatrix<f64>,
}

/// The loop the preflight closes (module doc).
#[derive(Debug, Clone)]
pub struct PreflightLoop<'a> {
    /// The plant's full linearization, with any states the feedbacks add.
    pub plant: &'a LinearModel,
    pub feedbacks: Vec<Feedback<'a>>,
    pub rate_hz: f64,
    pub delay_frames: usize,
}

/// What the preflight found.
#[derive(Debug, Clone, PartialEq)]
pub struct Preflight {
    /// The plant's linearization (its model name).
    pub plant: String,
    pub rate_hz: f64,
    pub delay_frames: usize,
    /// States of the discrete loop: plant states plus the delay line.
    pub loop_states: usize,
    /// The discrete closed-loop poles.
    pub poles_z: Vec<Complex64>,
    /// The pole of largest |z|.
    pub worst_z: Complex64,
    /// `ln(worst_z)/T`, 1/s.
    pub worst_s_per_s: Complex64,
    pub stable: bool,
}

/// `u = −F x` on the plant's states and inputs: every feedback bound by
/// name with its units converted (module doc).
pub fn feedback_gain(
    plant: &LinearModel,
    feedbacks: &[Feedback<'_>],
) -> Result<DMatrix<f64>, PreflightError> {
    let names = |v: &[Signal]| {
        v.iter()
            .map(|s| s.name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let factor = |law: &Signal, plant_signal: &Signal, from_plant: bool| {
        let f = if from_plant {
            conversion_factor(plant_signal.unit, law.unit)
        } else {
            conversion_factor(law.unit, plant_signal.unit)
        };
        f.ok_or_else(|| PreflightError::Unit {
            name: law.name.clone(),
            law: law.unit.to_string(),
            plant: plant_signal.unit.to_string(),
        })
    };
    let mut gain = DMatrix::zeros(plant.m(), plant.n());
    let mut driven = vec![false; plant.m()];
    for fb in feedbacks {
        if fb.k.shape() != (fb.inputs.len(), fb.states.len()) {
            return Err(PreflightError::GainShape {
                rows: fb.k.nrows(),
                cols: fb.k.ncols(),
                inputs: fb.inputs.len(),
                states: fb.states.len(),
            });
        }
        // x_law = fx · x_plant, u_plant = fu · u_law.
        let columns = fb
            .states
            .iter()
            .map(|s| {
                let j = plant
                    .state_index(&s.name)
                    .ok_or_else(|| PreflightError::UnknownState {
                        name: s.name.clone(),
                        model: plant.name.clone(),
                        have: names(&plant.states),
                    })?;
                Ok((j, factor(s, &plant.states[j], true)?))
            })
            .collect::<Result<Vec<_>, PreflightError>>()?;
        for (r, input) in fb.inputs.iter().enumerate() {
            let i = plant
                .input_index(&input.name)
                .ok_or_else(|| PreflightError::UnknownInput {
                    name: input.name.clone(),
                    model: plant.name.clone(),
                    have: names(&plant.inputs),
                })?;
            if std::mem::replace(&mut driven[i], true) {
                return Err(PreflightError::DrivenTwice(input.name.clone()));
            }
            let fu = factor(input, &plant.inputs[i], false)?;
            for (c, &(j, fx)) in columns.iter().enumerate() {
                gain[(i, j)] += fu * fb.k[(r, c)] * fx;
            }
        }
    }
    Ok(gain)
}

impl PreflightLoop<'_> {
    /// Closes the loop and judges its poles (module doc).
    pub fn check(&self) -> Result<Preflight, PreflightError> {
        let gain = feedback_gain(self.plant, &self.feedbacks)?;
        let point = DesignPoint::new(
            self.plant,
            Timing::Discrete {
                rate_hz: self.rate_hz,
                delay_frames: self.delay_frames,
            },
        )?;
        // The gain on every plant state, row-major (the design's servo
        // split does not apply: the law names what it feeds back).
        let rows: Vec<f64> = gain.transpose().iter().copied().collect();
        let mut a_cl = Vec::new();
        point.closed_loop_rows(&rows, self.plant.n(), &mut a_cl);
        let size = point.size();
        let poles_z = eigenvalues(&DMatrix::from_row_slice(size, size, &a_cl))?;
        // Of a conjugate pair, the one with the positive imaginary part.
        let worst_z = poles_z
            .iter()
            .copied()
            .max_by(|a, b| {
                (a.norm(), a.im)
                    .partial_cmp(&(b.norm(), b.im))
                    .unwrap_or(std::cmp::Ordering::Equal)
            })
            .unwrap_or_default();
        Ok(Preflight {
            plant: self.plant.name.clone(),
            rate_hz: self.rate_hz,
            delay_frames: self.delay_frames,
            loop_states: size,
            worst_s_per_s: s_of_z(worst_z, 1.0 / self.rate_hz),
            stable: worst_z.norm() < 1.0 + UNIT_CIRCLE_TOL,
            poles_z,
            worst_z,
        })
    }
}

/// `a ± bj` with `digits` decimals (the sign of the imaginary part kept).
fn complex(c: Complex64, digits: usize) -> String {
    if c.im == 0.0 {
        format!("{:.digits$}", c.re)
    } else {
        let sign = if c.im < 0.0 { '-' } else { '+' };
        format!("{:.digits$} {sign} {:.digits$}j", c.re, c.im.abs())
    }
}

impl Preflight {
    /// The spectral radius of the closed loop.
    pub fn spectral_radius(&self) -> f64 {
        self.worst_z.norm()
    }

    /// "at 100 Hz with 1 frame of delay".
    pub fn timing_text(&self) -> String {
        let frames = if self.delay_frames == 1 {
            "frame"
        } else {
            "frames"
        };
        format!(
            "at {} Hz with {} {frames} of delay",
            self.rate_hz, self.delay_frames
        )
    }

    /// "pole z = … (|z| = …, s = … 1/s)".
    pub fn worst_pole_text(&self) -> String {
        format!(
            "pole z = {} (|z| = {:.4}, s = {} 1/s)",
            complex(self.worst_z, 4),
            self.spectral_radius(),
            complex(self.worst_s_per_s, 1)
        )
    }

    /// The `--json` object (`crate::run::report`).
    pub fn to_json(&self) -> Value {
        let pair = |c: Complex64| json!([c.re, c.im]);
        json!({
            "stable": self.stable,
            "plant": self.plant,
            "rate_hz": self.rate_hz,
            "delay_frames": self.delay_frames,
            "loop_states": self.loop_states,
            "spectral_radius": self.spectral_radius(),
            "worst_pole_z": pair(self.worst_z),
            "worst_pole_s_per_s": pair(self.worst_s_per_s),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::paper_data::paper_model;
    use crate::design::paper::{table_iii, DEFC_K, LQR1_K};

    fn model_dir() -> std::path::PathBuf {
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("aircraft/xcell60/linear")
    }

    /// Rounding of an n ≤ 20 eigenvalue problem against a hand-built loop.
    const POLE_TOL: f64 = 1e-9;

    /// A scalar plant `x' = a x + b u` with `u = −k x` and one frame of
    /// delay is `x⁺ = e^{aT} x + β d`, `d⁺ = −k x` with `β = (e^{aT}−1) b/a`:
    /// its poles are the roots of `z² − e^{aT} z + β k = 0`.
    #[test]
    fn a_scalar_loop_with_one_frame_of_delay_has_the_roots_of_its_characteristic_polynomial() {
        let text = r#"{"name": "scalar", "source": "test",
            "operating_point": {"speed": 10, "unit": "mph"},
            "states": [{"name": "w", "unit": "m/s"}], "inputs": [{"name": "delta_coll", "unit": "rad"}],
            "a": [[-2.0]], "b": [[-140.0]]}"#;
        let plant = LinearModel::from_json_str(text).unwrap();
        // The law's input in degrees: the gain converts to the plant's rad.
        let states = [Signal {
            name: "w".into(),
            unit: crate::units::PhysUnit::MetresPerSecond,
        }];
        let inputs = [Signal {
            name: "delta_coll".into(),
            unit: crate::units::PhysUnit::Degrees,
        }];
        let k_deg = DMatrix::from_element(1, 1, -0.5);
        let rate_hz = 100.0;
        let pf = PreflightLoop {
            plant: &plant,
            feedbacks: vec![Feedback {
                states: &states,
                inputs: &inputs,
                k: &k_deg,
            }],
            rate_hz,
            delay_frames: 1,
        }
        .check()
        .unwrap();
        let t = 1.0 / rate_hz;
        let ead = (-2.0 * t).exp();
        let beta = (ead - 1.0) * -140.0 / -2.0;
        let k_rad = -0.5f64.to_radians();
        // z² − e^{aT} z + β k: roots by the quadratic formula.
        let disc = Complex64::new(ead * ead - 4.0 * beta * k_rad, 0.0).sqrt();
        let roots = [(ead + disc) / 2.0, (ead - disc) / 2.0];
        assert_eq!(pf.loop_states, 2);
        for r in roots {
            assert!(
                pf.poles_z.iter().any(|p| (p - r).norm() < POLE_TOL),
                "{r} not in {:?}",
                pf.poles_z
            );
        }
        let worst = roots.iter().map(|r| r.norm()).fold(0.0, f64::max);
        assert!((pf.spectral_radius() - worst).abs() < POLE_TOL);
        assert_eq!(pf.stable, worst < 1.0);
        // s = ln z / T of the worst pole.
        let s = s_of_z(pf.worst_z, t);
        assert!((pf.worst_s_per_s - s).norm() < POLE_TOL);
    }

    /// The sampled loop `A_d − B_d K` is `I + (A − BK)T + O(T²)`, its
    /// O(T²) term not that of `e^{(A−BK)T}`: its s-plane poles `ln z / T`
    /// lie within O(|λ|max² T) of the continuous loop's, |λ|max · 6e-4 at
    /// 1 MHz for DEFC's fastest pole (630 1/s).
    const CONTINUOUS_LIMIT_TOL: f64 = 1e-3;

    /// As the frame time shrinks with no delay, the discrete loop's poles
    /// tend to the continuous loop's `eig(A − BK)` (the paper's DEFC on
    /// its model).
    #[test]
    fn without_delay_the_poles_tend_to_the_continuous_loops() {
        let model = paper_model();
        let k = table_iii(&DEFC_K);
        let rate_hz = 1e6;
        let pf = PreflightLoop {
            plant: &model,
            feedbacks: vec![Feedback {
                states: &model.states,
                inputs: &model.inputs,
                k: &k,
            }],
            rate_hz,
            delay_frames: 0,
        }
        .check()
        .unwrap();
        let continuous = eigenvalues(&(&model.a - &model.b * &k)).unwrap();
        let fastest = continuous.iter().map(|l| l.norm()).fold(0.0, f64::max);
        for lambda in continuous {
            let nearest = pf
                .poles_z
                .iter()
                .map(|&z| (s_of_z(z, 1.0 / rate_hz) - lambda).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(
                nearest < CONTINUOUS_LIMIT_TOL * fastest,
                "{lambda}: nearest {nearest} in {:?}",
                pf.poles_z
            );
        }
        assert!(pf.stable);
    }

    /// The shipped scenarios' comment on LQR2 (scripts/scenarios/
    /// jsbsim-lqr2-*.toml): on the JSBSim 10 mph model with one frame of
    /// delay its collective loop is unstable at 1 kHz (|z| ≈ 1.18 as a
    /// scalar loop) and stable at 4 kHz (≈ 0.59).
    #[test]
    fn lqr2_on_the_jsbsim_model_is_unstable_at_1_khz_and_stable_at_4_khz() {
        let model = LinearModel::load(model_dir().join("jsbsim-10mph.json")).unwrap();
        let k = crate::design::paper_lqr(&model, crate::design::PaperLqr::Lqr2).unwrap();
        let at = |rate_hz| {
            PreflightLoop {
                plant: &model,
                feedbacks: vec![Feedback {
                    states: &model.states,
                    inputs: &model.inputs,
                    k: &k,
                }],
                rate_hz,
                delay_frames: 1,
            }
            .check()
            .unwrap()
        };
        let (slow, fast) = (at(1000.0), at(4000.0));
        assert!(!slow.stable && slow.spectral_radius() > 1.1, "{slow:?}");
        assert!(fast.stable && fast.spectral_radius() < 1.0, "{fast:?}");
        let text = slow.worst_pole_text();
        assert!(
            text.starts_with("pole z = ") && text.contains("1/s"),
            "{text}"
        );
        assert_eq!(slow.timing_text(), "at 1000 Hz with 1 frame of delay");
    }

    #[test]
    fn a_feedback_must_name_the_plant_signals_in_a_compatible_unit() {
        let model = paper_model();
        let k = table_iii(&LQR1_K);
        // The error of the law LQR1 on `model` when it names `states`.
        let err_with = |states: &[Signal]| {
            feedback_gain(
                &model,
                &[Feedback {
                    states,
                    inputs: &model.inputs,
                    k: &k,
                }],
            )
            .unwrap_err()
        };
        let mut states = model.states.clone();
        states[0].name = "x_int".into();
        let err = err_with(&states);
        assert!(
            matches!(err, PreflightError::UnknownState { ref name, .. } if name == "x_int"),
            "{err}"
        );
        let mut states = model.states.clone();
        states[0].unit = crate::units::PhysUnit::Radians;
        let err = err_with(&states);
        assert!(
            matches!(err, PreflightError::Unit { .. }) && err.is_input(),
            "{err}"
        );
        let law = Feedback {
            states: &model.states,
            inputs: &model.inputs,
            k: &k,
        };
        assert!(matches!(
            feedback_gain(&model, &[law, law]),
            Err(PreflightError::DrivenTwice(_))
        ));
    }
}
