//! The largest eigenvalue of a small Hermitian matrix, in place and without
//! allocation: Householder reduction to a real symmetric tridiagonal matrix,
//! then Newton's method on its characteristic polynomial from above.
//!
//! Used for `σ_max(G)² = λ_max(GᴴG)` at every frequency the H∞ iteration
//! visits. The characteristic polynomial of a symmetric matrix has only
//! real roots, so Newton started above the largest root decreases
//! monotonically onto it: no bracketing, no overshoot, and from the trace
//! bound (`λ_max ≤ tr W` for positive semidefinite `W`) a dominant top
//! eigenvalue — the usual case near a resonance peak — takes 3–5 steps,
//! against ~54 for bisection.

use super::scalar::Entry;

/// Newton steps allowed. Near-equal top eigenvalues make the first phase
/// behave like a double root (the distance halves per step), so the worst
/// case is about as long as bisection's 54 steps; 128 is never reached on a
/// finite matrix.
const NEWTON_MAX_STEPS: usize = 128;

/// Largest eigenvalue of the Hermitian (real: symmetric) `k x k` row-major
/// matrix `w` (only its lower triangle is read; `w` is overwritten).
/// `scratch` holds at least `2k` entries and `real` at least `2k` reals.
pub(crate) fn largest_eigenvalue_in_place<T: Entry>(
    w: &mut [T],
    k: usize,
    scratch: &mut [T],
    real: &mut [f64],
) -> f64 {
    if k == 0 {
        return 0.0;
    }
    let (diag, off) = real[..2 * k].split_at_mut(k);
    tridiagonalize(w, k, scratch, diag, off);
    largest_tridiagonal_eigenvalue(diag, &off[..k - 1])
}

/// Reduces the Hermitian `w` to tridiagonal form by unitary Householder
/// similarities; writes the (real) diagonal and the moduli of the
/// subdiagonal, which give a real symmetric tridiagonal with the same
/// eigenvalues.
fn tridiagonalize<T: Entry>(
    w: &mut [T],
    k: usize,
    scratch: &mut [T],
    diag: &mut [f64],
    off: &mut [f64],
) {
    let at = |i: usize, j: usize| i * k + j;
    // Mirror the lower triangle so the updates below can use full rows.
    for i in 0..k {
        for j in 0..i {
            w[at(j, i)] = w[at(i, j)].conj();
        }
    }
    let (v, p) = scratch[..2 * k].split_at_mut(k);
    for j in 0..k.saturating_sub(2) {
        let r = k - j - 1; // size of the trailing block
        let x0 = w[at(j + 1, j)];
        let tail: f64 = (j + 2..k).map(|i| w[at(i, j)].norm_sqr()).sum();
        if tail == 0.0 {
            off[j] = x0.norm();
            continue;
        }
        let xnorm = (x0.norm_sqr() + tail).sqrt();
        let phase = if x0.norm() == 0.0 {
            T::ONE
        } else {
            x0 / x0.norm()
        };
        let alpha = -phase * xnorm;
        for i in 0..r {
            v[i] = w[at(j + 1 + i, j)];
        }
        v[0] -= alpha;
        let vnorm2: f64 = v[..r].iter().map(|z| z.norm_sqr()).sum();
        let beta = 2.0 / vnorm2;
        // p = β B v, K = (β/2) vᴴp, q = p − K v;  B ← B − v qᴴ − q vᴴ.
        for i in 0..r {
            let mut acc = T::ZERO;
            for l in 0..r {
                acc += w[at(j + 1 + i, j + 1 + l)] * v[l];
            }
            p[i] = acc * beta;
        }
        let kk: T = v[..r]
            .iter()
            .zip(&p[..r])
            .map(|(&vi, &pi)| vi.conj() * pi)
            .sum::<T>()
            * (0.5 * beta);
        for i in 0..r {
            p[i] -= v[i] * kk.re();
        }
        for i in 0..r {
            for l in 0..r {
                w[at(j + 1 + i, j + 1 + l)] -= v[i] * p[l].conj() + p[i] * v[l].conj();
            }
        }
        off[j] = xnorm;
    }
    if k >= 2 {
        off[k - 2] = w[at(k - 1, k - 2)].norm();
    }
    for i in 0..k {
        diag[i] = w[at(i, i)].re();
    }
}

/// Largest eigenvalue of the symmetric tridiagonal matrix with diagonal `d`
/// and off-diagonal `e` (`e.len() == d.len() − 1`), by Newton's method on
/// `det(T − xI)` from an upper bound.
///
/// The determinant is evaluated through the pivots of `T − xI = LDLᵀ`,
/// `q₁ = d₁ − x`, `qᵢ = dᵢ − x − eᵢ₋₁²/qᵢ₋₁`, and its logarithmic derivative
/// through `rᵢ = dqᵢ/dx`: the Newton step is `1 / Σ rᵢ/qᵢ`. Above `λ_max`
/// every pivot is negative; a non-negative pivot means rounding has reached
/// `λ_max` and ends the iteration.
fn largest_tridiagonal_eigenvalue(d: &[f64], e: &[f64]) -> f64 {
    let k = d.len();
    let mut gershgorin = f64::NEG_INFINITY;
    let mut trace = 0.0;
    let mut norm = 0.0f64;
    for i in 0..k {
        let radius =
            if i > 0 { e[i - 1].abs() } else { 0.0 } + if i + 1 < k { e[i].abs() } else { 0.0 };
        gershgorin = gershgorin.max(d[i] + radius);
        norm = norm.max(d[i].abs() + radius);
        trace += d[i];
    }
    if norm == 0.0 {
        return 0.0;
    }
    // The trace bounds λ_max only for positive semidefinite matrices; use it
    // only when every diagonal entry is non-negative (necessary for PSD) and
    // nudge it up by rounding so it is safely above.
    let mut x = if d.iter().all(|&v| v >= 0.0) {
        gershgorin.min(trace * (1.0 + 4.0 * f64::EPSILON * k as f64))
    } else {
        gershgorin
    };
    for _ in 0..NEWTON_MAX_STEPS {
        let mut q = d[0] - x;
        let mut r = -1.0;
        if q >= 0.0 {
            return x;
        }
        let mut sum = r / q;
        for i in 1..k {
            let inv = 1.0 / q;
            let e2 = e[i - 1] * e[i - 1];
            r = -1.0 + e2 * r * inv * inv;
            q = d[i] - x - e2 * inv;
            if q >= 0.0 {
                return x;
            }
            sum += r / q;
        }
        // Σ rᵢ/qᵢ > 0 above λ_max (each rᵢ ≤ −1 < 0, qᵢ < 0).
        let step = 1.0 / sum;
        if step.is_nan() || step <= 2.0 * f64::EPSILON * norm {
            return x - step.max(0.0);
        }
        x -= step;
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;
    use num_complex::Complex64;
    use proptest::prelude::*;

    /// The largest eigenvalue of a Hermitian matrix is perfectly conditioned:
    /// a backward-stable method is accurate to a few ε‖W‖.
    const LAMBDA_TOL: f64 = 1e-13;

    fn lambda_max(w: &DMatrix<Complex64>) -> f64 {
        let k = w.nrows();
        let mut buf: Vec<Complex64> = (0..k * k).map(|i| w[(i / k, i % k)]).collect();
        let mut scratch = vec![Complex64::new(0.0, 0.0); 2 * k];
        let mut real = vec![0.0; 2 * k];
        largest_eigenvalue_in_place(&mut buf, k, &mut scratch, &mut real)
    }

    #[test]
    fn diagonal_and_two_by_two() {
        let d = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![
            Complex64::new(1.0, 0.0),
            Complex64::new(7.0, 0.0),
            Complex64::new(-2.0, 0.0),
        ]));
        assert!((lambda_max(&d) - 7.0).abs() < 7.0 * LAMBDA_TOL);
        // [[2, j], [−j, 2]] has eigenvalues 1 and 3.
        let m = DMatrix::from_row_slice(
            2,
            2,
            &[
                Complex64::new(2.0, 0.0),
                Complex64::new(0.0, 1.0),
                Complex64::new(0.0, -1.0),
                Complex64::new(2.0, 0.0),
            ],
        );
        assert!((lambda_max(&m) - 3.0).abs() < 3.0 * LAMBDA_TOL);
        assert_eq!(lambda_max(&DMatrix::zeros(3, 3)), 0.0);
    }

    proptest! {
        /// Against nalgebra's Hermitian eigensolver, on GᴴG of random complex G
        /// (and on GᵀG of its real part, for the real kernel).
        #[test]
        fn agrees_with_symmetric_eigen(k in 1usize..9, re in proptest::collection::vec(-3.0f64..3.0, 64), im in proptest::collection::vec(-3.0f64..3.0, 64)) {
            let g = DMatrix::from_fn(k, k, |i, j| Complex64::new(re[i * 8 + j], im[i * 8 + j]));
            let w = g.adjoint() * &g;
            let want = nalgebra::SymmetricEigen::new(w.clone()).eigenvalues.max();
            let got = lambda_max(&w);
            prop_assert!((got - want).abs() <= LAMBDA_TOL * want.max(1.0), "{got} vs {want}");
            // The real kernel on the real part's Gram matrix.
            let g_re = g.map(|z| z.re);
            let w_re = g_re.transpose() * &g_re;
            let want_re = nalgebra::SymmetricEigen::new(w_re.clone()).eigenvalues.max();
            let mut buf: Vec<f64> = (0..k * k).map(|i| w_re[(i / k, i % k)]).collect();
            let (mut scratch, mut real) = (vec![0.0; 2 * k], vec![0.0; 2 * k]);
            let got_re = largest_eigenvalue_in_place(&mut buf, k, &mut scratch, &mut real);
            prop_assert!((got_re - want_re).abs() <= LAMBDA_TOL * want_re.max(1.0), "{got_re} vs {want_re}");
        }
    }
}
