//! The lateral/directional stabilizer that holds the JSBSim helicopter's
//! lateral motion while the longitudinal controller under study flies:
//! an LQR (`control::lqr`) on the lateral block of the full JSBSim
//! linearization at the flown trim (on a perturbed plant, a sweep's
//! `plant.*`, the unperturbed plant's at the same speed: the stabilizer is
//! part of the controller a Monte Carlo over the plant holds fixed).
//!
//! # Design
//!
//! States `[v p r phi b1]`, inputs `[delta_lat delta_ped]`, the rows and
//! columns of the full model (`heli trim`'s `*-full.json`, or the host's
//! `linearize` at the flown trim, which is what `heli run` uses), plus the
//! heading `psi`. The lateral flapping `b1` is included because the
//! lateral cyclic acts on the body only through it (its column of `B` is
//! zero elsewhere); without it `delta_lat` would look useless to the
//! design.
//!
//! The heading is held too. The linearization has no heading state
//! (nothing in the dynamics depends on it), so the design appends its
//! kinematics at the trim attitude, `ψ̇ = (q sin φ₀ + r cos φ₀) / cos θ₀`,
//! without the `q` term (`q` belongs to the longitudinal loop under study,
//! and `sin φ₀` is 0.04 at 10 mph). Without heading feedback the yaw rate
//! settled at 0.04 rad/s after the shipped gust and 0.07 rad/s in the
//! 4 → 16 mph transition (the main rotor's torque changes with collective),
//! and the heading ran off by 21° and 55°; a gust held in the earth frame
//! then turns in body axes. The law wraps the heading's deviation to
//! (−π, π] ([`LateralStabilizer::wrap`]).
//!
//! Weights by Bryson's rule, `Q_ii = 1/x_max²`, `R_jj = 1/u_max²`, with the
//! largest deviations [`LATERAL_MAX_DEVIATION`] and inputs
//! [`LATERAL_MAX_INPUT_RAD`]: a loose hold (the lateral loop must not be
//! the fastest thing in the run; at 10 mph its poles are about
//! −29 ± 25j, −11.5, −5.0 ± 1.2j 1/s, well inside what a 1 kHz frame with
//! one frame of input delay can hold). The longitudinal–lateral coupling is
//! ignored by the design, and exercised by the run.

use crate::control::{lqr, ControlError};
use crate::link::linear::{has_servo_states, select, servo_positions_as_inputs};
use crate::model::{LinearModel, ModelError};
use crate::sim::fields::{FieldError, FieldMap};
use crate::sim::law::{HeldCommand, LateralStabilizer};
use crate::units::PhysUnit;
use nalgebra::{DMatrix, DVector};
use num_complex::Complex64;
use serde_json::{json, Value};
use thiserror::Error;

/// The stabilizer's states taken from the full model, in its naming.
pub const LATERAL_STATES: [&str; 5] = ["v", "p", "r", "phi", "b1"];
/// The heading state the design appends (module doc), in rad.
pub const HEADING_STATE: &str = "psi";
/// The stabilizer's inputs.
pub const LATERAL_INPUTS: [&str; 2] = ["delta_lat", "delta_ped"];
/// Bryson's largest acceptable deviations of [`LATERAL_STATES`] and the
/// heading: v 0.5 m/s, p and r 0.5 rad/s, phi 0.1 rad (5.7 deg), b1
/// 0.05 rad, psi 0.2 rad (11.5 deg).
pub const LATERAL_MAX_DEVIATION: [f64; 6] = [0.5, 0.5, 0.5, 0.1, 0.05, 0.2];
/// Bryson's largest acceptable inputs, rad (2.9 deg of cyclic or pedal).
pub const LATERAL_MAX_INPUT_RAD: [f64; 2] = [0.05, 0.05];

#[derive(Debug, Error)]
pub enum StabilizerError {
    #[error("lateral model: {0}")]
    Model(#[from] ModelError),
    #[error("lateral LQR: {0}")]
    Control(#[from] ControlError),
    #[error("lateral stabilizer: {0}")]
    Field(#[from] FieldError),
}

/// A lateral LQR design in model units.
#[derive(Debug, Clone)]
pub struct StabilizerDesign {
    pub model: LinearModel,
    /// 2×5, `u_lat = −K x_lat` in model units.
    pub k: DMatrix<f64>,
    pub poles: Vec<Complex64>,
}

/// The LQR on the lateral block of `full` (see the module doc). On the
/// realistic plant's full model (with servo states) the block takes the
/// lateral servo positions as its inputs, as the design models do.
pub fn lateral_lqr(full: &LinearModel) -> Result<StabilizerDesign, StabilizerError> {
    let block = if has_servo_states(full) {
        servo_positions_as_inputs(full, "lateral", &LATERAL_STATES, &LATERAL_INPUTS)?
    } else {
        select(full, "lateral", &LATERAL_STATES, &LATERAL_INPUTS)?
    };
    let model = with_heading(block, full);
    let weights = |max: &[f64]| {
        DMatrix::from_diagonal(&DVector::from_iterator(
            max.len(),
            max.iter().map(|m| 1.0 / (m * m)),
        ))
    };
    let design = lqr(
        &model.a,
        &model.b,
        &weights(&LATERAL_MAX_DEVIATION),
        &weights(&LATERAL_MAX_INPUT_RAD),
    )?;
    Ok(StabilizerDesign {
        model,
        k: design.k,
        poles: design.poles,
    })
}

/// The full model with the heading appended (module doc): the plant whose
/// states every feedback of a stabilized run names (`super::preflight`).
pub fn with_heading_state(full: &LinearModel) -> LinearModel {
    with_heading(full.clone(), full)
}

/// `lateral` with the heading appended (module doc): `ψ̇ = r cos φ₀ / cos θ₀`
/// at the trim attitude of `full` (level when it has no trim).
fn with_heading(lateral: LinearModel, full: &LinearModel) -> LinearModel {
    let trim_angle = |name: &str| {
        let i = full.state_index(name)?;
        full.trim.as_ref().map(|t| t.x[i])
    };
    let phi0 = trim_angle("phi").unwrap_or(0.0);
    let theta0 = trim_angle("theta").unwrap_or(0.0);
    let (n, m) = (lateral.n(), lateral.m());
    let mut a = DMatrix::zeros(n + 1, n + 1);
    a.view_mut((0, 0), (n, n)).copy_from(&lateral.a);
    if let Some(r) = lateral.state_index("r") {
        a[(n, r)] = phi0.cos() / theta0.cos();
    }
    let mut b = DMatrix::zeros(n + 1, m);
    b.view_mut((0, 0), (n, m)).copy_from(&lateral.b);
    let mut states = lateral.states.clone();
    states.push(crate::model::Signal {
        name: HEADING_STATE.into(),
        unit: PhysUnit::Radians,
    });
    LinearModel {
        states,
        a,
        b,
        e: DMatrix::identity(n + 1, n + 1),
        h: DMatrix::identity(n + 1, n + 1),
        // The heading's rate carries no wind: a zero row.
        b_wind: lateral
            .b_wind
            .as_ref()
            .map(|bw| bw.clone().insert_row(n, 0.0)),
        trim: lateral.trim.clone().map(|mut t| {
            t.x.push(0.0);
            t
        }),
        ..lateral
    }
}

impl StabilizerDesign {
    /// The held commands and the stabilizer on plant fields: trims are the
    /// flown trim (`trim_state`, `trim_commands` in field values), the gain
    /// converted to field units.
    pub fn bind(
        &self,
        state_fields: &[String],
        command_fields: &[String],
        trim_state: &[f64],
        trim_commands: &[f64],
    ) -> Result<(Vec<HeldCommand>, LateralStabilizer), StabilizerError> {
        let states = FieldMap::new("state", &self.model.states, state_fields)?;
        let inputs = FieldMap::new("input", &self.model.inputs, command_fields)?;
        // u_field = u_model / to_model_u = −K (x_field · to_model_x) / to_model_u.
        let k = DMatrix::from_fn(self.k.nrows(), self.k.ncols(), |j, c| {
            self.k[(j, c)] * states.links[c].to_model / inputs.links[j].to_model
        });
        let held = inputs
            .links
            .iter()
            .map(|l| HeldCommand {
                field: command_fields[l.field].clone(),
                trim: trim_commands[l.field],
            })
            .collect();
        let stabilizer = LateralStabilizer {
            states: states
                .links
                .iter()
                .map(|l| state_fields[l.field].clone())
                .collect(),
            x_trim: states.links.iter().map(|l| trim_state[l.field]).collect(),
            k,
            // The model's heading is in rad: a turn is 2π of it.
            wrap: self
                .model
                .states
                .iter()
                .zip(&states.links)
                .map(|(s, l)| (s.name == HEADING_STATE).then(|| std::f64::consts::TAU / l.to_model))
                .collect(),
        };
        Ok((held, stabilizer))
    }

    /// What the log records about the stabilizer (an event's data).
    pub fn to_json(&self) -> Value {
        let rows: Vec<Vec<f64>> = (0..self.k.nrows())
            .map(|i| self.k.row(i).iter().copied().collect())
            .collect();
        json!({
            "states": self.model.states,
            "inputs": self.model.inputs,
            "k": rows,
            "q_max_deviation": LATERAL_MAX_DEVIATION,
            "r_max_input_rad": LATERAL_MAX_INPUT_RAD,
            "poles": self.poles.iter().map(|p| [p.re, p.im]).collect::<Vec<_>>(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn full_10mph() -> LinearModel {
        LinearModel::load(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/aircraft/xcell60/linear/jsbsim-10mph-full.json"
        ))
        .unwrap()
    }

    /// Riccati identities hold to rounding of a 6×6 solve.
    const IDENTITY_TOL: f64 = 1e-8;

    #[test]
    fn lateral_lqr_stabilizes_the_lateral_block_and_satisfies_k_equals_r_inv_bt_p() {
        let full = full_10mph();
        let d = lateral_lqr(&full).unwrap();
        assert_eq!(d.k.shape(), (2, 6));
        assert!(d.poles.iter().all(|p| p.re < 0.0), "{:?}", d.poles);
        // The full model's lateral block, and the heading's kinematics at
        // the trim attitude: only r drives psi, and nothing drives psi's
        // column (no force depends on the heading).
        let lateral = ["v", "p", "r", "phi", "b1"].map(|n| full.state_index(n).unwrap());
        for (i, &fi) in lateral.iter().enumerate() {
            for (j, &fj) in lateral.iter().enumerate() {
                assert_eq!(d.model.a[(i, j)], full.a[(fi, fj)]);
            }
        }
        let trim = full.trim.as_ref().unwrap();
        let (phi0, theta0) = (
            trim.x[full.state_index("phi").unwrap()],
            trim.x[full.state_index("theta").unwrap()],
        );
        let heading_row: Vec<f64> = d.model.a.row(5).iter().copied().collect();
        assert_eq!(
            heading_row,
            [0.0, 0.0, phi0.cos() / theta0.cos(), 0.0, 0.0, 0.0]
        );
        assert!(d.model.a.column(5).iter().all(|&x| x == 0.0));
        assert!(d.model.b.row(5).iter().all(|&x| x == 0.0));
        assert_eq!(d.model.states[5].name, HEADING_STATE);
        // K = R⁻¹BᵀP with the same weights.
        let q = DMatrix::from_diagonal(&DVector::from_iterator(
            6,
            LATERAL_MAX_DEVIATION.iter().map(|m| 1.0 / (m * m)),
        ));
        let r = DMatrix::from_diagonal(&DVector::from_iterator(
            2,
            LATERAL_MAX_INPUT_RAD.iter().map(|m| 1.0 / (m * m)),
        ));
        let full = lqr(&d.model.a, &d.model.b, &q, &r).unwrap();
        let r_inv_bt_p = r.clone().try_inverse().unwrap() * d.model.b.transpose() * &full.p;
        assert!((&r_inv_bt_p - &d.k).abs().max() < IDENTITY_TOL * d.k.abs().max());
        // Riccati residual AᵀP + PA − PBR⁻¹BᵀP + Q = 0, relative to Q.
        let (a, b, p) = (&d.model.a, &d.model.b, &full.p);
        let res =
            a.transpose() * p + p * a - p * b * r.try_inverse().unwrap() * b.transpose() * p + &q;
        assert!(res.abs().max() < IDENTITY_TOL * q.abs().max(), "{res}");
    }

    #[test]
    fn bind_converts_the_gain_to_field_units_and_takes_the_flown_trim() {
        let d = lateral_lqr(&full_10mph()).unwrap();
        let states: Vec<String> = [
            "u_mps", "v_mps", "p_degps", "r_radps", "phi_rad", "b1_rad", "psi_deg",
        ]
        .map(String::from)
        .to_vec();
        let commands: Vec<String> = ["delta_coll_rad", "delta_lat_rad", "delta_ped_deg"]
            .map(String::from)
            .to_vec();
        let trim_state = [4.0, 0.1, 0.2, 0.3, 0.4, 0.5, 90.0];
        let (held, stab) = d
            .bind(&states, &commands, &trim_state, &[0.0, 0.01, 2.0])
            .unwrap();
        assert_eq!(held[0].field, "delta_lat_rad");
        assert_eq!(held[1].field, "delta_ped_deg");
        assert_eq!(held[1].trim, 2.0);
        assert_eq!(
            stab.states,
            ["v_mps", "p_degps", "r_radps", "phi_rad", "b1_rad", "psi_deg"]
        );
        assert_eq!(stab.x_trim, vec![0.1, 0.2, 0.3, 0.4, 0.5, 90.0]);
        // Only the heading wraps, once round in its field's unit.
        let wrap_deg = stab.wrap[5].unwrap();
        assert!((wrap_deg - 360.0).abs() < 1e-9, "{wrap_deg}");
        assert!(stab.wrap[..5].iter().all(Option::is_none));
        let deg = 180.0 / std::f64::consts::PI;
        // p in deg/s: the gain per deg/s is K/deg; delta_ped in deg: ×deg.
        assert!((stab.k[(0, 1)] - d.k[(0, 1)] / deg).abs() < 1e-12);
        assert!((stab.k[(1, 0)] - d.k[(1, 0)] * deg).abs() < 1e-9);
    }
}
