//! The largest eigenvalue of a small Hermitian matrix, in place and without
//! allocation: Householder reduction to a real symmetric tridiagonal matrix,
//! then bisection on its Sturm sequence.
//!
//! Used for `σ_max(G)² = λ_max(GᴴG)` at every frequency the H∞ iteration
//! visits. Bisection is chosen over QL because it is branch-simple, has a
//! fixed iteration count and returns a *lower* end of its bracket, so the
//! gain it reports never overstates the true value by more than rounding.

use num_complex::Complex64;

/// Bisection steps: halving a Gershgorin bracket of width ≤ 4‖T‖ down to
/// ε‖T‖ takes 54; the cap only matters for pathological brackets.
const BISECTION_MAX_STEPS: usize = 128;

/// Largest eigenvalue of the Hermitian `k x k` row-major matrix `w`
/// (only its lower triangle is read; `w` is overwritten). `scratch` holds at
/// least `2k` complex and `real` at least `2k` real entries.
pub fn largest_eigenvalue_in_place(
    w: &mut [Complex64],
    k: usize,
    scratch: &mut [Complex64],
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
fn tridiagonalize(w: &mut [Complex64], k: usize, scratch: &mut [Complex64], diag: &mut [f64], off: &mut [f64]) {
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
        let phase = if x0.norm() == 0.0 { Complex64::new(1.0, 0.0) } else { x0 / x0.norm() };
        let alpha = -phase * xnorm;
        for i in 0..r {
            v[i] = w[at(j + 1 + i, j)];
        }
        v[0] -= alpha;
        let vnorm2: f64 = v[..r].iter().map(|z| z.norm_sqr()).sum();
        let beta = 2.0 / vnorm2;
        // p = β B v, K = (β/2) vᴴp, q = p − K v;  B ← B − v qᴴ − q vᴴ.
        for i in 0..r {
            let mut acc = Complex64::new(0.0, 0.0);
            for l in 0..r {
                acc += w[at(j + 1 + i, j + 1 + l)] * v[l];
            }
            p[i] = acc * beta;
        }
        let kk: Complex64 = v[..r].iter().zip(&p[..r]).map(|(vi, pi)| vi.conj() * pi).sum::<Complex64>() * (0.5 * beta);
        for i in 0..r {
            p[i] -= kk.re * v[i];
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
        diag[i] = w[at(i, i)].re;
    }
}

/// Largest eigenvalue of the symmetric tridiagonal matrix with diagonal `d`
/// and off-diagonal `e` (`e.len() == d.len() − 1`), by bisection; returns
/// the lower end of the final bracket.
fn largest_tridiagonal_eigenvalue(d: &[f64], e: &[f64]) -> f64 {
    let k = d.len();
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for i in 0..k {
        let radius = if i > 0 { e[i - 1].abs() } else { 0.0 } + if i + 1 < k { e[i].abs() } else { 0.0 };
        lo = lo.min(d[i] - radius);
        hi = hi.max(d[i] + radius);
    }
    let norm = lo.abs().max(hi.abs());
    if norm == 0.0 {
        return 0.0;
    }
    // A zero pivot in the Sturm recurrence is replaced by this tiny negative
    // number (the usual LAPACK `pivmin` safeguard).
    let pivmin = f64::MIN_POSITIVE / f64::EPSILON * norm.max(1.0);
    let below = |x: f64| -> usize {
        let mut count = 0;
        let mut q = d[0] - x;
        for i in 0..k {
            if i > 0 {
                q = d[i] - x - e[i - 1] * e[i - 1] / q;
            }
            if q.abs() < pivmin {
                q = -pivmin;
            }
            if q < 0.0 {
                count += 1;
            }
        }
        count
    };
    let width_goal = 2.0 * f64::EPSILON * norm;
    for _ in 0..BISECTION_MAX_STEPS {
        if hi - lo <= width_goal {
            break;
        }
        let mid = 0.5 * (lo + hi);
        if below(mid) == k {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    lo
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;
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
        let m = DMatrix::from_row_slice(2, 2, &[
            Complex64::new(2.0, 0.0), Complex64::new(0.0, 1.0),
            Complex64::new(0.0, -1.0), Complex64::new(2.0, 0.0),
        ]);
        assert!((lambda_max(&m) - 3.0).abs() < 3.0 * LAMBDA_TOL);
        assert_eq!(lambda_max(&DMatrix::zeros(3, 3)), 0.0);
    }

    proptest! {
        /// Against nalgebra's Hermitian eigensolver, on GᴴG of random complex G.
        #[test]
        fn agrees_with_symmetric_eigen(k in 1usize..9, re in proptest::collection::vec(-3.0f64..3.0, 64), im in proptest::collection::vec(-3.0f64..3.0, 64)) {
            let g = DMatrix::from_fn(k, k, |i, j| Complex64::new(re[i * 8 + j], im[i * 8 + j]));
            let w = g.adjoint() * &g;
            let want = nalgebra::SymmetricEigen::new(w.clone()).eigenvalues.max();
            let got = lambda_max(&w);
            prop_assert!((got - want).abs() <= LAMBDA_TOL * want.max(1.0), "{got} vs {want}");
        }
    }
}
