//! The discrete Lyapunov equation `A P Aᵀ − P + Q = 0` for a Schur `A`:
//! `P = Σ_{j≥0} Aʲ Q (Aʲ)ᵀ`, the stationary covariance of
//! `x_{k+1} = A x_k + w_k` driven by white `w` of covariance `Q`, like
//! `scipy.linalg.solve_discrete_lyapunov(A, Q)`.
//!
//! Method: Smith's doubling iteration (R. A. Smith, "Matrix equation
//! XA + BX = C", SIAM J. Appl. Math. 16(1), 1968): with `A₀ = A`, `P₀ = Q`,
//!
//! ```text
//! P_{k+1} = P_k + A_k P_k A_kᵀ,   A_{k+1} = A_k²
//! ```
//!
//! so `P_k` sums the first `2ᵏ` terms of the series and the error falls as
//! `ρ(A)^{2ᵏ}`: quadratic convergence, no eigenvalue decomposition, and a
//! singular `A` (the delay line of a discrete design loop) is no special
//! case. The iteration is capped; a non-Schur `A` (the series diverges) is
//! an `Err` naming its spectral radius, and the result is checked by its
//! residual before it is returned.

use super::error::{check_finite, check_shape, ControlError};
use nalgebra::DMatrix;

/// Doubling steps allowed: `2⁶⁴` terms of the series, enough for any `A`
/// whose spectral radius is below 1 by more than rounding; hitting it
/// means `A` is not Schur to working precision.
pub const DLYAP_MAX_STEPS: usize = 64;

/// `‖A_k P_k A_kᵀ‖ ≤ DLYAP_STEP_TOL ‖P_{k+1}‖` ends the iteration: the
/// rest of the series changes `P` at rounding level only.
const DLYAP_STEP_TOL: f64 = 1e-15;

/// Largest relative residual `‖A P Aᵀ − P + Q‖ / (‖Q‖ + ‖P‖ (1 + ‖A‖²))`
/// accepted: the doubling's rounding accumulates over its ~20 steps
/// (measured ~1e-16 on the design loops), so 1e-10 flags only a broken solve.
pub const DLYAP_RESIDUAL_TOL: f64 = 1e-10;

/// The solution `P` of `A P Aᵀ − P + Q = 0` (`A`, `Q` n×n, `Q` symmetric).
pub fn dlyap(a: &DMatrix<f64>, q: &DMatrix<f64>) -> Result<DMatrix<f64>, ControlError> {
    let n = a.nrows();
    check_shape("A", a, n, n)?;
    check_shape("Q", q, n, n)?;
    check_finite("A", a)?;
    check_finite("Q", q)?;
    let (mut ak, mut pk) = (a.clone(), (q + q.transpose()) * 0.5);
    let mut converged = false;
    for _ in 0..DLYAP_MAX_STEPS {
        let term = &ak * &pk * ak.transpose();
        pk += &term;
        // Norms, not entries: entries near 1e160 are finite but their
        // squares are not, and inf ≤ inf would pass the test below.
        let (term_norm, p_norm) = (term.norm(), pk.norm());
        if !(term_norm.is_finite() && p_norm.is_finite()) {
            break;
        }
        if term_norm <= DLYAP_STEP_TOL * p_norm {
            converged = true;
            break;
        }
        ak = &ak * &ak;
    }
    if !converged {
        let spectral_radius = super::eigenvalues(a)?
            .iter()
            .map(|z| z.norm())
            .fold(0.0, f64::max);
        return Err(if spectral_radius >= 1.0 {
            ControlError::NotSchur { spectral_radius }
        } else {
            ControlError::NoConvergence {
                what: "Smith doubling (discrete Lyapunov)",
                iterations: DLYAP_MAX_STEPS,
                size: n,
            }
        });
    }
    let p = (&pk + pk.transpose()) * 0.5;
    let residual = dlyap_residual(a, q, &p);
    let scale = q.norm() + p.norm() * (1.0 + a.norm_squared());
    if residual.is_nan() || residual > DLYAP_RESIDUAL_TOL * scale.max(f64::MIN_POSITIVE) {
        return Err(ControlError::CheckFailed {
            what: "discrete Lyapunov solution",
            quantity: "relative residual",
            value: residual / scale,
            tolerance: DLYAP_RESIDUAL_TOL,
        });
    }
    Ok(p)
}

/// `‖A P Aᵀ − P + Q‖_F`.
fn dlyap_residual(a: &DMatrix<f64>, q: &DMatrix<f64>, p: &DMatrix<f64>) -> f64 {
    (a * p * a.transpose() - p + q).norm()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::reference::assert_matches;
    use proptest::prelude::*;

    /// Agreement with scipy's solution, printed to 11 significant digits.
    const SCIPY_TOL: f64 = 1e-9;

    /// Relative residual of the random draws below (the solver's own check
    /// is 1e-10; well-conditioned draws reach ~1e-16): a 100x margin.
    const RESIDUAL_TOL: f64 = 1e-12;

    #[test]
    fn scipy_reference() {
        // A singular A (a delay-line row of zeros) and a full Q.
        let a = DMatrix::from_row_slice(3, 3, &[0.9, 0.2, 0.0, -0.1, 0.8, 0.3, 0.0, 0.0, 0.0]);
        let q = DMatrix::from_row_slice(3, 3, &[1.0, 0.2, 0.0, 0.2, 0.5, 0.1, 0.0, 0.1, 2.0]);
        let p = dlyap(&a, &q).unwrap();
        assert_matches(&p, &SCIPY_P, SCIPY_TOL, "scipy's P");
    }

    /// `scipy.linalg.solve_discrete_lyapunov(a, q)` (scipy 1.17.1) on the
    /// problem of `scipy_reference`, printed with `%.10e`.
    const SCIPY_P: [[f64; 3]; 3] = [
        [5.8600178891e+00, 7.5983899821e-02, 0.0],
        [7.5983899821e-02, 2.1512298748e+00, 1.0e-01],
        [0.0, 1.0e-01, 2.0],
    ];

    #[test]
    fn a_scalar_is_the_geometric_series() {
        // p = q / (1 − a²) for a scalar (the series Σ a^{2j} q).
        let p = dlyap(
            &DMatrix::from_element(1, 1, 0.99),
            &DMatrix::from_element(1, 1, 2.0),
        )
        .unwrap();
        let want = 2.0 / (1.0 - 0.99f64 * 0.99);
        assert!(
            (p[(0, 0)] - want).abs() <= 1e-12 * want,
            "{} vs {want}",
            p[(0, 0)]
        );
    }

    #[test]
    fn refuses_what_is_not_schur_naming_the_radius() {
        let a = DMatrix::from_row_slice(2, 2, &[1.2, 0.0, 0.3, 0.5]);
        let err = dlyap(&a, &DMatrix::identity(2, 2)).unwrap_err();
        match err {
            ControlError::NotSchur { spectral_radius } => {
                assert!((spectral_radius - 1.2).abs() < 1e-12, "{spectral_radius}")
            }
            other => panic!("{other}"),
        }
        // A marginal one never converges: refused too.
        let rotation = DMatrix::from_row_slice(2, 2, &[0.0, -1.0, 1.0, 0.0]);
        assert!(dlyap(&rotation, &DMatrix::identity(2, 2)).is_err());
        let nan = DMatrix::from_element(1, 1, f64::NAN);
        assert!(matches!(
            dlyap(&nan, &DMatrix::identity(1, 1)),
            Err(ControlError::NonFinite { .. })
        ));
    }

    proptest! {
        /// The residual identity on random Schur matrices (a random matrix
        /// scaled to spectral radius up to 0.995) with random PSD `Q`.
        #[test]
        fn residual_identity(n in 1usize..7, radius in 0.05f64..0.995, seed in proptest::collection::vec(-1.0f64..1.0, 72)) {
            let raw = DMatrix::from_fn(n, n, |i, j| seed[i * 6 + j]);
            let rho = crate::control::eigenvalues(&raw).unwrap().iter().map(|z| z.norm()).fold(0.0, f64::max);
            prop_assume!(rho > 1e-6);
            let a = raw * (radius / rho);
            let f = DMatrix::from_fn(n, n, |i, j| seed[36 + i * 6 + j]);
            let q = &f * f.transpose();
            let p = dlyap(&a, &q).unwrap();
            let res = dlyap_residual(&a, &q, &p);
            let scale = q.norm() + p.norm() * (1.0 + a.norm_squared());
            prop_assert!(res <= RESIDUAL_TOL * scale, "residual {res:e}, scale {scale:e}");
            // A covariance: P ⪰ Q ⪰ 0 (P − Q = A P Aᵀ).
            let min = (&p - &q).symmetric_eigen().eigenvalues.min();
            prop_assert!(min >= -RESIDUAL_TOL * scale, "P − Q has eigenvalue {min:e}");
        }
    }
}
