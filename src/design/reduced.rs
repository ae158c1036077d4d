//! The design-state model of a servo model: the servos taken at their
//! steady state, so that a design that feeds back the design states only
//! (LQR1/LQR2, their discrete LQR1-d/LQR2-d, the paper's DE) is made on
//! the states the control law flies, and then judged on the full servo
//! loop (`design::point`).
//!
//! A `-servo` model (see [`super::point`]) partitions as
//! `x' = A₁₁x + A₁₂s + B₁u`, `s' = A₂₁x + A₂₂s + B₂u` with `x` the `n_k`
//! design states and `s` the `m` servo states. Setting `s' = 0` (the
//! quasi-steady-state, or singular-perturbation, reduction: Kokotović,
//! Khalil & O'Reilly, *Singular Perturbation Methods in Control*, 1986,
//! §2.1) gives `s = −A₂₂⁻¹(A₂₁x + B₂u)` and
//!
//! - `A_r = A₁₁ − A₁₂A₂₂⁻¹A₂₁`, `B_r = B₁ − A₁₂A₂₂⁻¹B₂`;
//! - the perturbation channel, when the file gives `e` or `h`:
//!   `E_r = E₁ − A₁₂A₂₂⁻¹E₂`, `H_r = H₁ − H₂A₂₂⁻¹A₂₁` (the channel's
//!   steady state with the command held); when it gives neither, identity
//!   on the design states, as the file format's default would be;
//! - the wind inputs, when the file gives `b_wind`:
//!   `B_wind,r = B_wind,1 − A₁₂A₂₂⁻¹B_wind,2` (else the reduced model's own
//!   default, `−A_r[:, {u, w}]`, applies).
//!
//! For first-order servos of unit steady-state gain (`A₂₂ = −I/τ`,
//! `B₂ = I/τ`, `A₂₁ = 0`, `B₁ = 0`) this is `(A₁₁, A₁₂)`: the model with
//! the servos ideal, as the shipped `jsbsim-realistic-<v>mph.json` beside
//! each `-servo` model (tested). A model that is not a servo model is its
//! own design-state model.

use super::point::{feedback_states, PointError, SERVO_SUFFIX};
use crate::model::{LinearModel, Trim};
use nalgebra::DMatrix;

/// The model of `model`'s design states with its servos at steady state
/// (module doc); a non-servo model unchanged.
pub fn design_state_model(model: &LinearModel) -> Result<LinearModel, PointError> {
    let n_k = feedback_states(model)?;
    let (n, m) = (model.n(), model.m());
    if n_k == n {
        return Ok(model.clone());
    }
    let s = n - n_k;
    let a22_inv = model
        .a
        .view((n_k, n_k), (s, s))
        .into_owned()
        .try_inverse()
        .filter(|inv| inv.iter().all(|v| v.is_finite()))
        .ok_or_else(|| PointError::SingularServo {
            model: model.name.clone(),
        })?;
    let a12 = model.a.view((0, n_k), (n_k, s));
    let a21 = model.a.view((n_k, 0), (s, n_k));
    let a12_a22inv = a12 * &a22_inv;
    let a = model.a.view((0, 0), (n_k, n_k)) - &a12_a22inv * a21;
    let b = model.b.view((0, 0), (n_k, m)) - &a12_a22inv * model.b.view((n_k, 0), (s, m));
    let (e, h) = if model.e_given || model.h_given {
        let p = model.e.ncols();
        let q = model.h.nrows();
        let e = model.e.view((0, 0), (n_k, p)) - &a12_a22inv * model.e.view((n_k, 0), (s, p));
        let h = model.h.view((0, 0), (q, n_k)) - model.h.view((0, n_k), (q, s)) * &a22_inv * a21;
        (e, h)
    } else {
        (DMatrix::identity(n_k, n_k), DMatrix::identity(n_k, n_k))
    };
    Ok(LinearModel {
        name: model
            .name
            .strip_suffix(SERVO_SUFFIX)
            .unwrap_or(&model.name)
            .to_string(),
        source: model.source.clone(),
        operating_point: model.operating_point.clone(),
        states: model.states[..n_k].to_vec(),
        inputs: model.inputs.clone(),
        a,
        b,
        e,
        h,
        e_given: model.e_given,
        h_given: model.h_given,
        b_wind: model.b_wind.as_ref().map(|bw| {
            let w = bw.ncols();
            bw.view((0, 0), (n_k, w)) - &a12_a22inv * bw.view((n_k, 0), (s, w))
        }),
        trim: model.trim.as_ref().map(|t| Trim {
            x: t.x[..n_k].to_vec(),
            u: t.u.clone(),
        }),
        notes: Some(format!(
            "the design states of {:?} with its servos at steady state (quasi-steady-state reduction)",
            model.name
        )),
        extra: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::paper_data::paper_model;

    /// The servo and ideal-servo files are both cut from one `-full`
    /// linearization and carry its numbers printed to 17 digits; the
    /// reduction divides by `A₂₂` and multiplies by `B₂` once.
    const SIBLING_TOL: f64 = 1e-9;

    fn shipped(name: &str) -> LinearModel {
        LinearModel::load(format!(
            "{}/aircraft/xcell60/linear/{name}.json",
            env!("CARGO_MANIFEST_DIR")
        ))
        .unwrap()
    }

    #[test]
    fn servo_model_reduces_to_its_ideal_servo_sibling() {
        for v in [4, 10, 16] {
            let servo = shipped(&format!("jsbsim-realistic-{v}mph-servo"));
            let ideal = shipped(&format!("jsbsim-realistic-{v}mph"));
            let r = design_state_model(&servo).unwrap();
            assert_eq!(r.name, ideal.name);
            assert_eq!(r.n(), 5);
            let scale = 1.0 + ideal.a.amax().max(ideal.b.amax());
            assert!((&r.a - &ideal.a).amax() <= SIBLING_TOL * scale, "{v} mph A");
            assert!((&r.b - &ideal.b).amax() <= SIBLING_TOL * scale, "{v} mph B");
            assert_eq!(r.e, ideal.e);
            assert_eq!(r.h, ideal.h);
            assert_eq!(r.trim.unwrap().x, ideal.trim.unwrap().x);
        }
    }

    #[test]
    fn a_model_without_servos_is_its_own() {
        let m = paper_model();
        let r = design_state_model(&m).unwrap();
        assert_eq!((r.a, r.b, r.name), (m.a, m.b, m.name));
    }

    #[test]
    fn a_servo_block_without_steady_state_is_refused() {
        let mut servo = shipped("jsbsim-realistic-10mph-servo");
        servo.a[(5, 5)] = 0.0;
        let err = design_state_model(&servo).unwrap_err();
        assert!(matches!(err, PointError::SingularServo { .. }), "{err}");
        assert!(err.is_input());
        assert!(err.to_string().contains("jsbsim-realistic-10mph-servo"));
    }
}
