//! The continuous algebraic Riccati equation
//! `AᵀP + PA − PBR⁻¹BᵀP + Q = 0` and its stabilizing solution.
//!
//! Method: the ordered Schur method (Laub 1979) on the Hamiltonian
//! `[[A, −BR⁻¹Bᵀ], [−Q, −Aᵀ]]`. nalgebra has no Schur reordering, so the
//! Hamiltonian is decomposed in *complex* arithmetic, where the Schur form is
//! triangular and moving an eigenvalue up is one Givens rotation; the first
//! `n` Schur vectors then span the stable invariant subspace `[U₁; U₂]` and
//! `P = U₂U₁⁻¹`. The result is checked (symmetric, positive semidefinite,
//! stabilizing, small residual) before it is returned, after one
//! Newton–Kleinman step that restores a rounding-level residual when `U₁` is
//! ill-conditioned.

use super::eig::{eigenvalues, schur_cap};
use super::error::{check_finite, check_shape, ControlError};
use nalgebra::{Complex, DMatrix, Schur, SymmetricEigen};
use num_complex::Complex64;

/// Relative size of `|Re λ|` below which a Hamiltonian eigenvalue counts as
/// lying on the imaginary axis: the eigenvalues of a well-scaled Hamiltonian
/// are accurate to about `ε·‖H‖`, so 1e-10 leaves a wide margin above
/// rounding while still flagging genuine axis eigenvalues.
const AXIS_TOL: f64 = 1e-10;

/// Largest relative Riccati residual `‖AᵀP + PA − PGP + Q‖ / (‖Q‖ + 2‖A‖‖P‖ +
/// ‖G‖‖P‖²)` accepted: a backward-stable solve gives ~1e-15; 1e-9 rejects
/// only genuinely ill-conditioned problems.
pub const CARE_RESIDUAL_TOL: f64 = 1e-9;

/// Relative tolerance on the symmetry of the weights and on the positive
/// semidefiniteness of `Q` and `P` (rounding of a symmetric input typed to a
/// few digits, or of a computed `P`).
const SYM_TOL: f64 = 1e-10;

/// Smallest singular value of the `U₁` block (of an orthonormal basis, so
/// `‖U₁‖ ≤ 1`) accepted: below it `P = U₂U₁⁻¹` would carry more than ~1e-5
/// relative error and the problem is treated as not stabilizable. An
/// uncontrollable unstable mode gives σ_min at rounding level (~1e-17).
const U1_MIN_SINGULAR: f64 = 1e-11;

/// Stabilizing solution `P` of `AᵀP + PA − PBR⁻¹BᵀP + Q = 0`
/// (`A` n×n, `B` n×m, `Q` n×n symmetric positive semidefinite, `R` m×m
/// symmetric positive definite), like python-control's `care(A, B, Q, R)`.
pub fn care(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<DMatrix<f64>, ControlError> {
    let g = checked_gramian(a, b, q, r)?;
    let p = stable_subspace_solution(a, &g, q)?;
    let p = newton_kleinman_step(a, &g, q, p);
    check_solution(a, &g, q, &p)?;
    Ok(p)
}

/// Checks the inputs of a Riccati equation, continuous or discrete (`A`
/// n×n, `B` n×m, `Q` n×n symmetric positive semidefinite, `R` m×m symmetric
/// positive definite, all finite) and returns `G = B R⁻¹ Bᵀ`.
pub(crate) fn checked_gramian(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<DMatrix<f64>, ControlError> {
    let n = a.nrows();
    check_shape("A", a, n, n)?;
    if n == 0 {
        return Err(ControlError::Shape {
            what: "A",
            rows: 0,
            cols: 0,
            expected: "at least 1x1".into(),
        });
    }
    let m = b.ncols();
    check_shape("B", b, n, m)?;
    check_shape("Q", q, n, n)?;
    check_shape("R", r, m, m)?;
    for (what, mat) in [("A", a), ("B", b), ("Q", q), ("R", r)] {
        check_finite(what, mat)?;
    }
    check_symmetric("Q", q)?;
    check_symmetric("R", r)?;
    let q_min = min_eigenvalue("eigenvalues of Q", q)?;
    if q_min < -SYM_TOL * q.amax().max(f64::MIN_POSITIVE) {
        return Err(ControlError::NotPositiveDefinite {
            what: "Q (must be positive semidefinite)",
            min_eigenvalue: q_min,
        });
    }
    let r_chol = r
        .clone()
        .cholesky()
        .ok_or_else(|| ControlError::NotPositiveDefinite {
            what: "R",
            min_eigenvalue: min_eigenvalue("eigenvalues of R", r).unwrap_or(f64::NAN),
        })?;
    // G = B R⁻¹ Bᵀ, through the Cholesky factor so it is symmetric by construction.
    let rinv_bt = r_chol.solve(&b.transpose());
    let g = b * &rinv_bt;
    let g = (&g + g.transpose()) * 0.5;
    Ok(g)
}

fn stable_subspace_solution(
    a: &DMatrix<f64>,
    g: &DMatrix<f64>,
    q: &DMatrix<f64>,
) -> Result<DMatrix<f64>, ControlError> {
    let n = a.nrows();
    let mut ham = DMatrix::<Complex64>::zeros(2 * n, 2 * n);
    for i in 0..n {
        for j in 0..n {
            ham[(i, j)] = Complex::new(a[(i, j)], 0.0);
            ham[(i, n + j)] = Complex::new(-g[(i, j)], 0.0);
            ham[(n + i, j)] = Complex::new(-q[(i, j)], 0.0);
            ham[(n + i, n + j)] = Complex::new(-a[(j, i)], 0.0);
        }
    }
    let scale = ham.iter().map(|z| z.norm()).fold(0.0, f64::max);
    let (mut u, mut t) = complex_schur(ham, scale)?;
    for i in 0..2 * n {
        if t[(i, i)].re.abs() <= AXIS_TOL * scale {
            return Err(ControlError::NoStabilizingSolution {
                reason: format!(
                    "Hamiltonian eigenvalue {} lies on the imaginary axis \
                     ((A, B) not stabilizable or (Q, A) has an unobservable mode on the axis)",
                    t[(i, i)]
                ),
            });
        }
    }
    order_stable_first(&mut t, &mut u);
    let stable = (0..2 * n).filter(|&i| t[(i, i)].re < 0.0).count();
    if stable != n {
        return Err(ControlError::NoStabilizingSolution {
            reason: format!("Hamiltonian has {stable} stable eigenvalues, expected {n}"),
        });
    }
    let u1 = u.view((0, 0), (n, n)).clone_owned();
    let u2 = u.view((n, 0), (n, n)).clone_owned();
    let u1_min = u1
        .clone()
        .try_svd(false, false, f64::EPSILON, schur_cap(n))
        .map(|svd| svd.singular_values.min())
        .ok_or(ControlError::NoConvergence {
            what: "singular values of U₁",
            iterations: schur_cap(n),
            size: n,
        })?;
    if u1_min < U1_MIN_SINGULAR {
        return Err(ControlError::NoStabilizingSolution {
            reason: format!(
                "the stable invariant subspace has a singular U₁ block (σ_min = {u1_min:e}): \
                 (A, B) is not stabilizable"
            ),
        });
    }
    // P = U₂ U₁⁻¹  ⇔  U₁ᵀ Pᵀ = U₂ᵀ.
    let lu = u1.transpose().lu();
    let pt = lu
        .solve(&u2.transpose())
        .ok_or_else(|| ControlError::NoStabilizingSolution {
            reason: "the stable invariant subspace has a singular U₁ block".into(),
        })?;
    let p = DMatrix::from_fn(n, n, |i, j| 0.5 * (pt[(j, i)].re + pt[(i, j)].re));
    check_finite("P", &p).map_err(|_| ControlError::NoStabilizingSolution {
        reason: "the stable invariant subspace has a singular U₁ block".into(),
    })?;
    Ok(p)
}

/// Largest order for the Newton–Kleinman refinement, whose Lyapunov
/// equation is solved as an n²×n² linear system (400×400 at n = 20, a few
/// milliseconds); larger problems keep the Schur solution as it is.
const REFINE_MAX_ORDER: usize = 20;

/// One Newton–Kleinman step `P ← P + Δ`, with `Δ` solving the Lyapunov
/// equation `(A − GP)ᵀΔ + Δ(A − GP) = −Res(P)`: the Schur solution is
/// backward stable but its residual grows with the conditioning of `U₁`;
/// one Newton step from it brings the residual back to rounding level.
/// The step is kept only if it lowers the residual.
fn newton_kleinman_step(
    a: &DMatrix<f64>,
    g: &DMatrix<f64>,
    q: &DMatrix<f64>,
    p: DMatrix<f64>,
) -> DMatrix<f64> {
    let n = a.nrows();
    if n > REFINE_MAX_ORDER {
        return p;
    }
    let residual = a.transpose() * &p + &p * a - &p * g * &p + q;
    let closed_t = (a - g * &p).transpose();
    // Column-major vec: vec(MᵀΔ + ΔM) = (I ⊗ Mᵀ + Mᵀ ⊗ I) vec(Δ).
    let eye = DMatrix::<f64>::identity(n, n);
    let kron = eye.kronecker(&closed_t) + closed_t.kronecker(&eye);
    let rhs = nalgebra::DVector::from_iterator(n * n, residual.iter().map(|x| -x));
    let Some(delta) = kron.lu().solve(&rhs) else {
        return p;
    };
    let delta = DMatrix::from_column_slice(n, n, delta.as_slice());
    let refined = &p + (&delta + delta.transpose()) * 0.5;
    if check_finite("P", &refined).is_ok() && care_residual(a, g, q, &refined) < residual.norm() {
        refined
    } else {
        p
    }
}

/// Imaginary shifts (relative to the largest entry) tried in turn when
/// nalgebra's complex QR iteration, which has no exceptional shifts, stalls.
const SCHUR_RETRY_SHIFTS: [f64; 3] = [0.0, 0.1, 0.37];

/// Complex Schur form `(U, T)` of the Hamiltonian. `H + jσI` has the same
/// Schur vectors as `H` and eigenvalues with the same real parts (all that
/// the ordering uses), but takes a different iteration path, so a stalled
/// decomposition is retried with a shift that is then removed from `T`.
fn complex_schur(
    ham: DMatrix<Complex64>,
    scale: f64,
) -> Result<(DMatrix<Complex64>, DMatrix<Complex64>), ControlError> {
    let dim = ham.nrows();
    for shift in SCHUR_RETRY_SHIFTS {
        let jshift = Complex::new(0.0, shift * scale);
        let mut m = ham.clone();
        for i in 0..dim {
            m[(i, i)] += jshift;
        }
        if let Some(schur) = Schur::try_new(m, f64::EPSILON, schur_cap(dim)) {
            let (u, mut t) = schur.unpack();
            for i in 0..dim {
                t[(i, i)] -= jshift;
            }
            return Ok((u, t));
        }
    }
    Err(ControlError::NoConvergence {
        what: "complex Schur of the Hamiltonian",
        iterations: schur_cap(dim) * SCHUR_RETRY_SHIFTS.len(),
        size: dim,
    })
}

/// Reorders a complex upper-triangular Schur form `T = UᴴMU` so that the
/// eigenvalues with negative real part come first, updating `U`.
fn order_stable_first(t: &mut DMatrix<Complex64>, u: &mut DMatrix<Complex64>) {
    let dim = t.nrows();
    let mut placed = 0;
    for i in 0..dim {
        if t[(i, i)].re < 0.0 {
            for k in (placed..i).rev() {
                swap_adjacent(t, u, k);
            }
            placed += 1;
        }
    }
}

/// Swaps the diagonal entries `k` and `k+1` of a triangular `T` by a unitary
/// rotation `Z` (`T ← ZᴴTZ`, `U ← UZ`). `Z`'s first column is the eigenvector
/// `[t₀₁, t₁₁ − t₀₀]` of the 2x2 block for the eigenvalue `t₁₁`.
fn swap_adjacent(t: &mut DMatrix<Complex64>, u: &mut DMatrix<Complex64>, k: usize) {
    let (a, b, c) = (t[(k, k)], t[(k, k + 1)], t[(k + 1, k + 1)]);
    let (x1, x2) = (b, c - a);
    let norm = (x1.norm_sqr() + x2.norm_sqr()).sqrt();
    if norm == 0.0 {
        return; // equal eigenvalues and a diagonal block: nothing to swap
    }
    let (c1, s1) = (x1 / norm, x2 / norm);
    // Z = [[c1, −s̄1], [s1, c̄1]].
    let dim = t.nrows();
    for j in 0..dim {
        let (r0, r1) = (t[(k, j)], t[(k + 1, j)]);
        t[(k, j)] = c1.conj() * r0 + s1.conj() * r1;
        t[(k + 1, j)] = -s1 * r0 + c1 * r1;
    }
    for mat in [&mut *t, &mut *u] {
        for i in 0..dim {
            let (c0, cc1) = (mat[(i, k)], mat[(i, k + 1)]);
            mat[(i, k)] = c0 * c1 + cc1 * s1;
            mat[(i, k + 1)] = -c0 * s1.conj() + cc1 * c1.conj();
        }
    }
    t[(k + 1, k)] = Complex::new(0.0, 0.0);
}

fn check_solution(
    a: &DMatrix<f64>,
    g: &DMatrix<f64>,
    q: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> Result<(), ControlError> {
    let residual = care_residual(a, g, q, p);
    let scale = q.norm() + 2.0 * a.norm() * p.norm() + g.norm() * p.norm_squared();
    let relative = residual / scale.max(f64::MIN_POSITIVE);
    if relative > CARE_RESIDUAL_TOL {
        return Err(ControlError::CheckFailed {
            what: "Riccati solution",
            quantity: "relative residual",
            value: relative,
            tolerance: CARE_RESIDUAL_TOL,
        });
    }
    let p_min = min_eigenvalue("eigenvalues of P", p)?;
    if p_min < -SYM_TOL * p.amax().max(1.0) {
        return Err(ControlError::CheckFailed {
            what: "Riccati solution",
            quantity: "negative eigenvalue of P",
            value: -p_min,
            tolerance: SYM_TOL * p.amax().max(1.0),
        });
    }
    let closed = a - g * p;
    let abscissa = super::eig::spectral_abscissa(&eigenvalues(&closed)?);
    if abscissa >= 0.0 {
        return Err(ControlError::NoStabilizingSolution {
            reason: format!("A − BR⁻¹BᵀP has an eigenvalue with real part {abscissa:e}"),
        });
    }
    Ok(())
}

/// Frobenius norm of `AᵀP + PA − PGP + Q` with `G = BR⁻¹Bᵀ`.
pub(crate) fn care_residual(
    a: &DMatrix<f64>,
    g: &DMatrix<f64>,
    q: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> f64 {
    (a.transpose() * p + p * a - p * g * p + q).norm()
}

fn check_symmetric(what: &'static str, m: &DMatrix<f64>) -> Result<(), ControlError> {
    let asymmetry = (m - m.transpose()).amax();
    if asymmetry > SYM_TOL * m.amax().max(f64::MIN_POSITIVE) {
        return Err(ControlError::NotSymmetric { what, asymmetry });
    }
    Ok(())
}

pub(crate) fn min_eigenvalue(what: &'static str, m: &DMatrix<f64>) -> Result<f64, ControlError> {
    let n = m.nrows();
    let sym = (m + m.transpose()) * 0.5;
    SymmetricEigen::try_new(sym, f64::EPSILON, schur_cap(n))
        .map(|e| e.eigenvalues.min())
        .ok_or(ControlError::NoConvergence {
            what,
            iterations: schur_cap(n),
            size: n,
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Relative residual a backward-stable solve must reach on the small,
    /// well-scaled random systems below (measured ~1e-14; margin 100x).
    const RESIDUAL_TOL: f64 = 1e-12;

    fn relative_residual(
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        q: &DMatrix<f64>,
        r: &DMatrix<f64>,
        p: &DMatrix<f64>,
    ) -> f64 {
        let g = b * r.clone().try_inverse().unwrap() * b.transpose();
        care_residual(a, &g, q, p)
            / (q.norm() + 2.0 * a.norm() * p.norm() + g.norm() * p.norm_squared())
    }

    #[test]
    fn scalar_closed_form() {
        // a = 1, b = 1, q = 1, r = 1: 2p − p² + 1 = 0, stabilizing p = 1 + √2.
        let one = DMatrix::from_element(1, 1, 1.0);
        let p = care(&one, &one, &one, &one).unwrap();
        assert!((p[(0, 0)] - (1.0 + 2f64.sqrt())).abs() < 1e-13);
    }

    #[test]
    fn failures_are_values() {
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1.0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        let q = DMatrix::identity(2, 2);
        let r = DMatrix::identity(1, 1);
        // The unstable mode at +1 is not controllable.
        assert!(matches!(
            care(&a, &b, &q, &r),
            Err(ControlError::NoStabilizingSolution { .. })
        ));
        let b_ok = DMatrix::from_row_slice(2, 1, &[1.0, 1.0]);
        assert!(care(&a, &b_ok, &q, &r).is_ok());
        assert!(matches!(
            care(&a, &b_ok, &q, &DMatrix::from_element(1, 1, -1.0)),
            Err(ControlError::NotPositiveDefinite { what: "R", .. })
        ));
        assert!(matches!(
            care(&a, &b_ok, &q, &DMatrix::identity(2, 2)),
            Err(ControlError::Shape { what: "R", .. })
        ));
        let mut a_nan = a.clone();
        a_nan[(0, 1)] = f64::NAN;
        assert!(matches!(
            care(&a_nan, &b_ok, &q, &r),
            Err(ControlError::NonFinite { what: "A", .. })
        ));
        let q_asym = DMatrix::from_row_slice(2, 2, &[1.0, 0.5, 0.0, 1.0]);
        assert!(matches!(
            care(&a, &b_ok, &q_asym, &r),
            Err(ControlError::NotSymmetric { .. })
        ));
    }

    fn system() -> impl Strategy<Value = (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>)> {
        (1usize..7, 1usize..4).prop_flat_map(|(n, m)| {
            (
                proptest::collection::vec(-2.0f64..2.0, n * n),
                proptest::collection::vec(-2.0f64..2.0, n * m),
                proptest::collection::vec(-1.0f64..1.0, n * n),
                proptest::collection::vec(-1.0f64..1.0, m * m),
            )
                .prop_map(move |(a, b, c, d)| {
                    let c = DMatrix::from_vec(n, n, c);
                    let d = DMatrix::from_vec(m, m, d);
                    (
                        DMatrix::from_vec(n, n, a),
                        DMatrix::from_vec(n, m, b),
                        // Q = CᵀC + 0.1 I > 0 makes every stabilizable system solvable.
                        c.transpose() * c + DMatrix::identity(n, n) * 0.1,
                        d.transpose() * d + DMatrix::identity(m, m) * 0.5,
                    )
                })
        })
    }

    proptest! {
        /// Random B is generically stabilizing; when care() succeeds its
        /// solution satisfies the equation, is symmetric PSD and stabilizing.
        #[test]
        fn riccati_residual_on_random_systems((a, b, q, r) in system()) {
            match care(&a, &b, &q, &r) {
                Ok(p) => {
                    let res = relative_residual(&a, &b, &q, &r, &p);
                    prop_assert!(res < RESIDUAL_TOL, "relative residual {res:e}");
                    prop_assert!((&p - p.transpose()).amax() <= 1e-12 * p.amax().max(1.0));
                }
                // A genuinely unstabilizable draw must say so, not fail otherwise.
                Err(e) => prop_assert!(matches!(e, ControlError::NoStabilizingSolution { .. }), "{e}"),
            }
        }
    }
}
