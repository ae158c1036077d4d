//! Exact zero-order-hold discretization of `x' = A x + B u`.
//!
//! `Ad = e^{A dt}` and `Bd = ∫_0^dt e^{A s} ds B` are read off the
//! exponential of the augmented matrix `[[A, B], [0, 0]] dt` (Van Loan), so
//! a stiff closed loop (the paper's DEFC has a pole at -627 1/s) is exact at
//! any frame rate, unlike Euler.

use super::expm::{expm, ExpmError};
use nalgebra::DMatrix;
use thiserror::Error;

/// Why a system could not be discretized.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ZohError {
    #[error("time step {dt_s} s must be finite and positive")]
    BadStep { dt_s: f64 },
    #[error(
        "shape mismatch: {what} is {rows}×{cols}, expected {expected_rows} rows (and A square)"
    )]
    Shape {
        what: &'static str,
        rows: usize,
        cols: usize,
        expected_rows: usize,
    },
    #[error(transparent)]
    Expm(#[from] ExpmError),
    #[error("lag {lag_s} s must be in [0, {dt_s}] s (the frame)")]
    Lag { lag_s: f64, dt_s: f64 },
}

/// The zero-order-hold discretization `(Ad, Bd)` of `x' = A x + B u` with
/// step `dt_s` (what `scipy.signal.cont2discrete(..., method='zoh')` returns).
pub fn zoh(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    dt_s: f64,
) -> Result<(DMatrix<f64>, DMatrix<f64>), ZohError> {
    if !(dt_s.is_finite() && dt_s > 0.0) {
        return Err(ZohError::BadStep { dt_s });
    }
    let n = a.nrows();
    if a.ncols() != n {
        return Err(ZohError::Shape {
            what: "A",
            rows: a.nrows(),
            cols: a.ncols(),
            expected_rows: n,
        });
    }
    if b.nrows() != n {
        return Err(ZohError::Shape {
            what: "B",
            rows: b.nrows(),
            cols: b.ncols(),
            expected_rows: n,
        });
    }
    let m = b.ncols();
    let mut aug = DMatrix::<f64>::zeros(n + m, n + m);
    aug.view_mut((0, 0), (n, n)).copy_from(&(a * dt_s));
    aug.view_mut((0, n), (n, m)).copy_from(&(b * dt_s));
    let e = expm(&aug)?;
    Ok((
        e.view((0, 0), (n, n)).into_owned(),
        e.view((0, n), (n, m)).into_owned(),
    ))
}

/// `(Φ, Γ0, Γ1)` of [`zoh_lagged`]; `Γ1` is None without a lag.
pub type LaggedZoh = (DMatrix<f64>, DMatrix<f64>, Option<DMatrix<f64>>);

/// The exact ZOH of `x' = A x + B u` when the states marked in `lagged`
/// (per state; a missing entry is not lagged) feel a new input `lag_s`
/// after the others, within the frame `dt_s`: the input enters as
/// `B_now u(t) + B_lag u(t − lag)` (`B_now`: the rows of `B` of the other
/// states, `B_lag` the lagged ones'), which discretizes (Åström &
/// Wittenmark, *Computer-Controlled Systems*, §2.3, systems with time
/// delay) as
///
/// ```text
/// x_{k+1} = Φ x_k + Γ0 u_k + Γ1 u_{k−1},
/// Φ = e^{A dt},  Γ(h) = ∫_0^h e^{A s} ds,
/// Γ0 = Γ(dt) B_now + Γ(dt − lag) B_lag,  Γ1 = e^{A (dt − lag)} Γ(lag) B_lag.
/// ```
///
/// A zero lag, or no lagged state, is [`zoh`] itself.
pub fn zoh_lagged(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    dt_s: f64,
    lag_s: f64,
    lagged: &[bool],
) -> Result<LaggedZoh, ZohError> {
    if !(lag_s >= 0.0 && lag_s <= dt_s) {
        return Err(ZohError::Lag { lag_s, dt_s });
    }
    let is_lagged = |r: usize| lagged.get(r).copied().unwrap_or(false);
    if lag_s == 0.0 || !(0..a.nrows()).any(is_lagged) {
        let (ad, bd) = zoh(a, b, dt_s)?;
        return Ok((ad, bd, None));
    }
    let rows = |keep: bool| {
        let mut m = b.clone();
        for r in 0..b.nrows() {
            if is_lagged(r) != keep {
                m.row_mut(r).fill(0.0);
            }
        }
        m
    };
    let (b_now, b_lag) = (rows(false), rows(true));
    let (phi, mut g0) = zoh(a, &b_now, dt_s)?;
    let rest_s = dt_s - lag_s;
    let mut phi_rest = DMatrix::identity(a.nrows(), a.nrows());
    if rest_s > 0.0 {
        let (p, g) = zoh(a, &b_lag, rest_s)?;
        g0 += g;
        phi_rest = p;
    }
    let (_, g_lag) = zoh(a, &b_lag, lag_s)?;
    Ok((phi, g0, Some(phi_rest * g_lag)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Closed forms evaluated in f64 and the scaled Padé agree to a few ulps
    /// of the entries' size; 1e-12 leaves room for the squarings.
    const TOL: f64 = 1e-12;

    fn max_abs_diff(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
        (a - b).abs().max()
    }

    #[test]
    fn first_order_lag_matches_the_closed_form() {
        // x' = -a x + b u: Ad = e^{-a dt}, Bd = b (1 - e^{-a dt}) / a.
        let (a, b, dt) = (3.0, 2.0, 0.1);
        let (ad, bd) = zoh(
            &DMatrix::from_element(1, 1, -a),
            &DMatrix::from_element(1, 1, b),
            dt,
        )
        .unwrap();
        let e = f64::exp(-a * dt);
        assert!((ad[(0, 0)] - e).abs() < TOL);
        assert!((bd[(0, 0)] - b * (1.0 - e) / a).abs() < TOL);
    }

    #[test]
    fn double_integrator_matches_the_closed_form() {
        // x'' = u: Ad = [[1, dt], [0, 1]], Bd = [dt²/2, dt].
        let dt = 0.37;
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        let (ad, bd) = zoh(&a, &b, dt).unwrap();
        assert!(max_abs_diff(&ad, &DMatrix::from_row_slice(2, 2, &[1.0, dt, 0.0, 1.0])) < TOL);
        assert!(max_abs_diff(&bd, &DMatrix::from_row_slice(2, 1, &[dt * dt / 2.0, dt])) < TOL);
    }

    #[test]
    #[rustfmt::skip]
    fn paper_model_matches_scipy_cont2discrete() {
        // scipy 1.17.1: cont2discrete((A, B, eye(5), zeros((5, 2))), 0.01,
        // method='zoh') on aircraft/xcell60/linear/paper-10mph.json.
        let ad_ref = DMatrix::from_row_slice(5, 5, &[
            0.9967336237644223, -8.111163743852062e-05, -0.09947469400379294, 0.09756693700938578, 0.11019120922334115,
            -0.0025500518713044863, 0.9795979990599003, 0.0007597088823387475, -0.000126006380317997, 4.0100687717011345,
            0.019189750844749425, -5.779687153947873e-07, 0.994385107890375, 0.0009387666710554688, 0.0010755524716121948,
            -1.8862133290063726e-05, 0.009931426933930197, -0.0006157543482620538, 0.9999993832925661, 0.020401367202941875,
            3.649120629926643e-05, -0.009526724044414639, -4.715608447417908e-06, 1.6005385593652431e-06, 0.9000516201154849,
        ]);
        let bd_ref = DMatrix::from_row_slice(5, 2, &[
            -0.1028683549253989, 0.01961209295381524,
            -0.15906250752790266, 0.715483816664396,
            1.1734970835963054, 0.00012671267672368803,
            -0.0011636502138651942, 0.0024048054513561468,
            0.0007760561403242741, 0.33410238276861515,
        ]);
        let model = crate::model::LinearModel::load(
            concat!(env!("CARGO_MANIFEST_DIR"), "/aircraft/xcell60/linear/paper-10mph.json"),
        )
        .unwrap();
        let (ad, bd) = zoh(&model.a, &model.b, 0.01).unwrap();
        // scipy uses its own expm (Al-Mohy & Higham); both are ~1e-15 accurate.
        assert!(max_abs_diff(&ad, &ad_ref) < TOL);
        assert!(max_abs_diff(&bd, &bd_ref) < TOL);
    }

    proptest! {
        /// Semigroup identity: two ZOH steps of dt equal one of 2 dt, for
        /// random 3×3 systems.
        #[test]
        fn two_half_steps_equal_one_full_step(
            entries in proptest::collection::vec(-3.0f64..3.0, 9),
            bentries in proptest::collection::vec(-3.0f64..3.0, 3),
            dt in 0.001f64..0.5,
        ) {
            let a = DMatrix::from_row_slice(3, 3, &entries);
            let b = DMatrix::from_row_slice(3, 1, &bentries);
            let (ad1, bd1) = zoh(&a, &b, dt).unwrap();
            let (ad2, bd2) = zoh(&a, &b, 2.0 * dt).unwrap();
            let scale = 1.0 + ad2.abs().max() + bd2.abs().max();
            prop_assert!(max_abs_diff(&(&ad1 * &ad1), &ad2) < 1e-11 * scale);
            prop_assert!(max_abs_diff(&(&ad1 * &bd1 + &bd1), &bd2) < 1e-11 * scale);
        }
    }

    #[test]
    fn bad_input_is_an_error_not_a_nan() {
        let a = DMatrix::from_row_slice(1, 1, &[f64::NAN]);
        let b = DMatrix::from_element(1, 1, 1.0);
        assert!(matches!(
            zoh(&a, &b, 0.1),
            Err(ZohError::Expm(ExpmError::NonFiniteInput { .. }))
        ));
        assert!(matches!(zoh(&b, &b, 0.0), Err(ZohError::BadStep { .. })));
        assert!(matches!(
            zoh(&DMatrix::zeros(2, 2), &b, 0.1),
            Err(ZohError::Shape { what: "B", .. })
        ));
    }
}
