//! The discrete algebraic Riccati equation
//! `P = AᵀPA − AᵀPB (R + BᵀPB)⁻¹ BᵀPA + Q` and its stabilizing solution.
//!
//! Method: the structure-preserving doubling algorithm (SDA) of Chu, Fan,
//! Lin & Wang, "Structure-preserving algorithms for periodic discrete-time
//! algebraic Riccati equations", Int. J. Control 77(8), 2004, in the form
//! analysed by Lin & Xu, "Convergence analysis of structure-preserving
//! doubling algorithms for Riccati-type matrix equations", SIAM J. Matrix
//! Anal. Appl. 28(1), 2006: with `A₀ = A`, `G₀ = B R⁻¹ Bᵀ`, `H₀ = Q`,
//!
//! ```text
//! W_k     = I + G_k H_k
//! A_{k+1} = A_k W_k⁻¹ A_k
//! G_{k+1} = G_k + A_k W_k⁻¹ G_k A_kᵀ
//! H_{k+1} = H_k + A_kᵀ H_k W_k⁻¹ A_k
//! ```
//!
//! `H_k` converges quadratically to the stabilizing `P` whenever it exists
//! (the closed loop is then Schur, `A_k → 0`). Unlike the Schur-vector
//! method it needs no eigenvalue reordering and no invertible `A`: the
//! delay-augmented models of a discrete design have a singular `A`. The
//! iteration is capped, and the result is checked (residual, positive
//! semidefinite, closed loop Schur) before it is returned.

use super::care::{checked_gramian, min_eigenvalue};
use super::error::ControlError;
use nalgebra::DMatrix;

/// Doubling steps allowed. Each squares the contraction `A_k`, so a closed
/// loop with spectral radius 0.999 converges in ~15; 64 means failure.
pub const DARE_MAX_STEPS: usize = 64;

/// `‖H_{k+1} − H_k‖ ≤ DARE_STEP_TOL ‖H_{k+1}‖` ends the iteration: the next
/// step would change `P` at rounding level only.
const DARE_STEP_TOL: f64 = 1e-14;

/// Largest relative residual `‖AᵀPA − P − AᵀPB(R + BᵀPB)⁻¹BᵀPA + Q‖ /
/// (‖Q‖ + ‖P‖ + ‖A‖²‖P‖)` accepted (backward-stable solves reach ~1e-15).
pub const DARE_RESIDUAL_TOL: f64 = 1e-9;

/// Relative tolerance on the positive semidefiniteness of `P`.
const PSD_TOL: f64 = 1e-10;

/// Stabilizing solution `P` of the DARE (`A` n×n, `B` n×m, `Q` n×n
/// symmetric positive semidefinite, `R` m×m symmetric positive definite),
/// like `scipy.linalg.solve_discrete_are(A, B, Q, R)`.
pub fn dare(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<DMatrix<f64>, ControlError> {
    let g0 = checked_gramian(a, b, q, r)?;
    let n = a.nrows();
    let eye = DMatrix::<f64>::identity(n, n);
    let (mut ak, mut gk, mut hk) = (a.clone(), g0, (q + q.transpose()) * 0.5);
    let mut converged = false;
    for _ in 0..DARE_MAX_STEPS {
        let w = &eye + &gk * &hk;
        let lu = w.lu();
        let singular = || ControlError::NoStabilizingSolution {
            reason: "I + G H became singular in the doubling iteration".into(),
        };
        let w_inv_a = lu.solve(&ak).ok_or_else(singular)?;
        let w_inv_g = lu.solve(&gk).ok_or_else(singular)?;
        let a_next = &ak * &w_inv_a;
        let g_next = &gk + &ak * w_inv_g * ak.transpose();
        let h_next = &hk + ak.transpose() * &hk * &w_inv_a;
        let g_next = (&g_next + g_next.transpose()) * 0.5;
        let h_next = (&h_next + h_next.transpose()) * 0.5;
        if h_next.iter().any(|v| !v.is_finite()) {
            return Err(ControlError::NoStabilizingSolution {
                reason: "the doubling iteration diverged ((A, B) not stabilizable, or an unobservable mode on the unit circle)".into(),
            });
        }
        let step = (&h_next - &hk).norm();
        (ak, gk, hk) = (a_next, g_next, h_next);
        if step <= DARE_STEP_TOL * hk.norm().max(f64::MIN_POSITIVE) {
            converged = true;
            break;
        }
    }
    if !converged {
        return Err(ControlError::NoConvergence {
            what: "DARE doubling iteration",
            iterations: DARE_MAX_STEPS,
            size: n,
        });
    }
    check_solution(a, b, q, r, &hk)?;
    Ok(hk)
}

/// `K = (R + BᵀPB)⁻¹ BᵀPA`, the gain of `u = −K x` for the solution `P`.
pub(crate) fn dlqr_gain(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> Result<DMatrix<f64>, ControlError> {
    let btp = b.transpose() * p;
    let lhs = r + &btp * b;
    lhs.clone()
        .cholesky()
        .map(|c| c.solve(&(&btp * a)))
        .ok_or(ControlError::NotPositiveDefinite {
            what: "R + BᵀPB",
            min_eigenvalue: min_eigenvalue("eigenvalues of R + BᵀPB", &lhs).unwrap_or(f64::NAN),
        })
}

/// Frobenius norm of `AᵀPA − P − AᵀPB(R + BᵀPB)⁻¹BᵀPA + Q`.
pub(crate) fn dare_residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> Result<f64, ControlError> {
    let k = dlqr_gain(a, b, r, p)?;
    let btpa = b.transpose() * p * a;
    Ok((a.transpose() * p * a - p - btpa.transpose() * k + q).norm())
}

fn check_solution(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> Result<(), ControlError> {
    let scale = q.norm() + p.norm() * (1.0 + a.norm_squared());
    let relative = dare_residual(a, b, q, r, p)? / scale.max(f64::MIN_POSITIVE);
    if relative > DARE_RESIDUAL_TOL {
        return Err(ControlError::CheckFailed {
            what: "discrete Riccati solution",
            quantity: "relative residual",
            value: relative,
            tolerance: DARE_RESIDUAL_TOL,
        });
    }
    let p_min = min_eigenvalue("eigenvalues of P", p)?;
    if p_min < -PSD_TOL * p.amax().max(1.0) {
        return Err(ControlError::CheckFailed {
            what: "discrete Riccati solution",
            quantity: "negative eigenvalue of P",
            value: -p_min,
            tolerance: PSD_TOL * p.amax().max(1.0),
        });
    }
    let k = dlqr_gain(a, b, r, p)?;
    let radius = super::eigenvalues(&(a - b * k))?
        .iter()
        .map(|z| z.norm())
        .fold(0.0, f64::max);
    if radius >= 1.0 {
        return Err(ControlError::NoStabilizingSolution {
            reason: format!("A − BK has an eigenvalue of modulus {radius:e}"),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::reference::assert_matches;
    use proptest::prelude::*;

    /// Agreement with scipy's solution, printed to 11 significant digits.
    const SCIPY_TOL: f64 = 1e-8;

    /// Relative residual a backward-stable solve reaches on the small
    /// random systems below: ~1e-14 when well conditioned, but a nearly
    /// unstabilizable draw has ‖P‖ ~ 1e6 and the residual grows with the
    /// conditioning (proptest found 1.1e-12 at ‖P‖ = 7.6e5), so 1e-10 keeps
    /// a 100x margin there and stays 10x inside the solver's own check.
    const RESIDUAL_TOL: f64 = 1e-10;

    #[test]
    fn scipy_reference() {
        // A singular A (a one-frame input delay on a 2-state plant):
        // the reference is scipy's solution of the same problem (SCIPY_P).
        let a = DMatrix::from_row_slice(3, 3, &[1.0, 0.1, 0.0, 0.0, 0.95, 0.1, 0.0, 0.0, 0.0]);
        let b = DMatrix::from_row_slice(3, 1, &[0.0, 0.0, 1.0]);
        let q = DMatrix::from_diagonal(&nalgebra::DVector::from_row_slice(&[1.0, 0.5, 0.0]));
        let r = DMatrix::from_element(1, 1, 2.0);
        let p = dare(&a, &b, &q, &r).unwrap();
        assert_matches(&p, &SCIPY_P, SCIPY_TOL, "scipy's P");
    }

    /// `scipy.linalg.solve_discrete_are` (scipy 1.17.1) on the problem of
    /// `scipy_reference`, printed with `%.10e`.
    const SCIPY_P: [[f64; 3]; 3] = [
        [2.1400070557e+01, 1.6088740443e+01, 1.4788140408e+00],
        [1.6088740443e+01, 2.0380657184e+01, 1.9233455936e+00],
        [1.4788140408e+00, 1.9233455936e+00, 1.8689096732e-01],
    ];

    #[test]
    fn rejects_what_has_no_stabilizing_solution() {
        // An unstable mode that B cannot reach.
        let a = DMatrix::from_row_slice(2, 2, &[1.5, 0.0, 0.0, 0.5]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        let q = DMatrix::identity(2, 2);
        let r = DMatrix::identity(1, 1);
        assert!(dare(&a, &b, &q, &r).is_err());
        let bad_r = DMatrix::from_element(1, 1, -1.0);
        assert!(matches!(
            dare(&a, &b, &q, &bad_r),
            Err(ControlError::NotPositiveDefinite { .. })
        ));
    }

    proptest! {
        /// The residual identity and a Schur closed loop on random
        /// stabilizable systems (any that are not must be an `Err`).
        #[test]
        fn residual_identity(n in 1usize..6, seed in proptest::collection::vec(-1.5f64..1.5, 36 + 12)) {
            let a = DMatrix::from_fn(n, n, |i, j| seed[i * 6 + j]);
            let b = DMatrix::from_fn(n, 2, |i, j| seed[36 + i * 2 + j]);
            let q = DMatrix::identity(n, n);
            let r = DMatrix::from_row_slice(2, 2, &[2.0, 0.5, 0.5, 1.0]);
            if let Ok(p) = dare(&a, &b, &q, &r) {
                let res = dare_residual(&a, &b, &q, &r, &p).unwrap();
                let scale = q.norm() + p.norm() * (1.0 + a.norm_squared());
                prop_assert!(res <= RESIDUAL_TOL * scale, "residual {res:e}, scale {scale:e}");
                let k = dlqr_gain(&a, &b, &r, &p).unwrap();
                let radius = crate::control::eigenvalues(&(&a - &b * k)).unwrap()
                    .iter().map(|z| z.norm()).fold(0.0, f64::max);
                prop_assert!(radius < 1.0);
            }
        }
    }
}
