//! Eigenvalues only, in place, without allocation: balancing, reduction to
//! Hessenberg form by stabilized elimination, and the Francis double-shift
//! QR iteration (the EISPACK `balanc`/`elmhes`/`hqr` sequence).
//!
//! This is the fast path of [`super::eig`]: the H∞ level-set iteration needs
//! the eigenvalues of a 2n×2n Hamiltonian several times per evaluation and
//! thousands of evaluations per design, and nalgebra's Schur always builds
//! the Schur vectors too, which alone costs about the whole budget of a
//! stability radius (`benches/stability_radius.rs` measures it).
//! Matrices are row-major `n*n` slices owned by the caller.

use super::error::ControlError;
use num_complex::Complex64;

/// QR sweeps allowed per eigenvalue before giving up (EISPACK allows 30; the
/// exceptional shifts every 10 sweeps make more than that a lost cause, and
/// 60 leaves room for them).
pub const HQR_SWEEPS_PER_EIGENVALUE: usize = 60;

/// Balancing passes allowed (each pass rescales every row/column by powers
/// of two; real matrices settle in a handful).
const BALANCE_MAX_PASSES: usize = 100;

/// Whether to balance the matrix before the QR iteration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Balancing {
    /// Diagonal similarity scaling first: better accuracy on badly scaled
    /// matrices (the default choice).
    On,
    /// Skip it, for callers that need only eigenvalues of modulus near the
    /// matrix norm or near the axis and cannot afford the passes (the H∞
    /// Hamiltonians: balancing them was ~7% of the instructions of a stability
    /// radius under callgrind).
    Off,
}

/// Overwrites the row-major `n x n` matrix `a` and writes its eigenvalues to
/// `out[..n]` (a complex pair is written as `re ± j·im`, adjacent).
///
/// Errors: a non-finite entry, or no convergence within
/// [`HQR_SWEEPS_PER_EIGENVALUE`] sweeps for some eigenvalue.
pub fn eigenvalues_in_place(
    a: &mut [f64],
    n: usize,
    out: &mut [Complex64],
    balancing: Balancing,
) -> Result<(), ControlError> {
    debug_assert!(a.len() >= n * n && out.len() >= n);
    if let Some(k) = a[..n * n].iter().position(|x| !x.is_finite()) {
        return Err(ControlError::NonFinite {
            what: "matrix",
            row: k / n,
            col: k % n,
            value: a[k],
        });
    }
    if balancing == Balancing::On {
        balance(a, n);
    }
    to_hessenberg(a, n);
    hessenberg_qr(a, n, out)
}

/// Similarity scaling by powers of two so that each row and column have
/// comparable norms (improves the accuracy of the eigenvalues of badly
/// scaled matrices such as the Hamiltonians built from `EEᵀ/γ`, `HᵀH/γ`).
fn balance(a: &mut [f64], n: usize) {
    const RADIX: f64 = 2.0;
    const SQRDX: f64 = RADIX * RADIX;
    for _ in 0..BALANCE_MAX_PASSES {
        let mut done = true;
        for i in 0..n {
            let diag = a[i * n + i].abs();
            let r: f64 = a[i * n..(i + 1) * n].iter().map(|x| x.abs()).sum::<f64>() - diag;
            let mut c = -diag;
            for j in 0..n {
                c += a[j * n + i].abs();
            }
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let s = c + r;
            let mut f = 1.0;
            let mut g = r / RADIX;
            while c < g {
                f *= RADIX;
                c *= SQRDX;
            }
            g = r * RADIX;
            while c > g {
                f /= RADIX;
                c /= SQRDX;
            }
            if (c + r) / f < 0.95 * s {
                done = false;
                let g = 1.0 / f;
                for j in 0..n {
                    a[i * n + j] *= g;
                    a[j * n + i] *= f;
                }
            }
        }
        if done {
            return;
        }
    }
}

/// Reduction to upper Hessenberg form by Gaussian elimination with
/// partial pivoting (similarity transforms; entries below the subdiagonal
/// are cleared).
fn to_hessenberg(a: &mut [f64], n: usize) {
    for m in 1..n.saturating_sub(1) {
        let mut x = 0.0f64;
        let mut piv = m;
        for j in m..n {
            if a[j * n + m - 1].abs() > x.abs() {
                x = a[j * n + m - 1];
                piv = j;
            }
        }
        if piv != m {
            for j in (m - 1)..n {
                a.swap(piv * n + j, m * n + j);
            }
            for j in 0..n {
                a.swap(j * n + piv, j * n + m);
            }
        }
        if x != 0.0 {
            for i in (m + 1)..n {
                let mut y = a[i * n + m - 1];
                if y != 0.0 {
                    y /= x;
                    a[i * n + m - 1] = 0.0;
                    let (upper, lower) = a.split_at_mut(i * n);
                    let pivot_row = &upper[m * n + m..(m + 1) * n];
                    for (aij, amj) in lower[m..n].iter_mut().zip(pivot_row) {
                        *aij -= y * amj;
                    }
                    for row in a[..n * n].chunks_exact_mut(n) {
                        row[m] += y * row[i];
                    }
                }
            }
        }
    }
}

/// Francis double-shift QR on an upper Hessenberg matrix, eigenvalues only.
/// Indices below are 1-based (as in the EISPACK formulation the deflation
/// and bulge-chasing logic is easiest to check against); `at(i, j)` maps them.
fn hessenberg_qr(a: &mut [f64], n: usize, out: &mut [Complex64]) -> Result<(), ControlError> {
    let at = |i: usize, j: usize| (i - 1) * n + (j - 1);
    let mut anorm = 0.0;
    for i in 1..=n {
        for j in i.saturating_sub(1).max(1)..=n {
            anorm += a[at(i, j)].abs();
        }
    }
    let mut nn = n;
    let mut t = 0.0; // accumulated exceptional shift
    while nn >= 1 {
        let mut its = 0;
        loop {
            // Look for a single small subdiagonal element.
            let mut l = nn;
            while l >= 2 {
                let mut s = a[at(l - 1, l - 1)].abs() + a[at(l, l)].abs();
                if s == 0.0 {
                    s = anorm;
                }
                if a[at(l, l - 1)].abs() + s == s {
                    a[at(l, l - 1)] = 0.0;
                    break;
                }
                l -= 1;
            }
            let mut x = a[at(nn, nn)];
            if l == nn {
                // One root found.
                out[nn - 1] = Complex64::new(x + t, 0.0);
                nn -= 1;
                break;
            }
            let mut y = a[at(nn - 1, nn - 1)];
            let mut w = a[at(nn, nn - 1)] * a[at(nn - 1, nn)];
            if l == nn - 1 {
                // Two roots found.
                let p = 0.5 * (y - x);
                let q = p * p + w;
                let z = q.abs().sqrt();
                x += t;
                if q >= 0.0 {
                    let z = p + z.copysign(p);
                    let hi = x + z;
                    let lo = if z != 0.0 { x - w / z } else { hi };
                    out[nn - 2] = Complex64::new(hi, 0.0);
                    out[nn - 1] = Complex64::new(lo, 0.0);
                } else {
                    out[nn - 2] = Complex64::new(x + p, z);
                    out[nn - 1] = Complex64::new(x + p, -z);
                }
                nn -= 2;
                break;
            }
            if its == HQR_SWEEPS_PER_EIGENVALUE {
                return Err(ControlError::NoConvergence {
                    what: "Hessenberg QR iteration",
                    iterations: its,
                    size: n,
                });
            }
            if its > 0 && its % 10 == 0 {
                // Exceptional shift: break a cycle of the standard shifts.
                t += x;
                for i in 1..=nn {
                    a[at(i, i)] -= x;
                }
                let s = a[at(nn, nn - 1)].abs() + a[at(nn - 1, nn - 2)].abs();
                x = 0.75 * s;
                y = x;
                w = -0.4375 * s * s;
            }
            its += 1;
            // Look for two consecutive small subdiagonal elements.
            let mut m = nn - 2;
            let (mut p, mut q, mut r);
            loop {
                let z = a[at(m, m)];
                let rr = x - z;
                let ss = y - z;
                p = (rr * ss - w) / a[at(m + 1, m)] + a[at(m, m + 1)];
                q = a[at(m + 1, m + 1)] - z - rr - ss;
                r = a[at(m + 2, m + 1)];
                let s = p.abs() + q.abs() + r.abs();
                p /= s;
                q /= s;
                r /= s;
                if m == l {
                    break;
                }
                let u = a[at(m, m - 1)].abs() * (q.abs() + r.abs());
                let v = p.abs() * (a[at(m - 1, m - 1)].abs() + z.abs() + a[at(m + 1, m + 1)].abs());
                if u + v == v {
                    break;
                }
                m -= 1;
            }
            for i in (m + 2)..=nn {
                a[at(i, i - 2)] = 0.0;
                if i != m + 2 {
                    a[at(i, i - 3)] = 0.0;
                }
            }
            // Double QR step on rows l..nn, columns m..nn.
            for k in m..nn {
                if k != m {
                    p = a[at(k, k - 1)];
                    q = a[at(k + 1, k - 1)];
                    r = if k != nn - 1 {
                        a[at(k + 2, k - 1)]
                    } else {
                        0.0
                    };
                    x = p.abs() + q.abs() + r.abs();
                    if x != 0.0 {
                        p /= x;
                        q /= x;
                        r /= x;
                    }
                }
                let s = (p * p + q * q + r * r).sqrt().copysign(p);
                if s == 0.0 {
                    continue;
                }
                if k == m {
                    if l != m {
                        a[at(k, k - 1)] = -a[at(k, k - 1)];
                    }
                } else {
                    a[at(k, k - 1)] = -s * x;
                }
                p += s;
                x = p / s;
                y = q / s;
                let z = r / s;
                q /= p;
                r /= p;
                // Rows k, k+1, k+2 (1-based) from column k on, as disjoint
                // slices so the update runs without per-element index checks.
                let cols = (k - 1)..nn;
                let (head, tail) = a.split_at_mut(k * n);
                let row0 = &mut head[(k - 1) * n..][cols.clone()];
                if k != nn - 1 {
                    let (row1, rest) = tail.split_at_mut(n);
                    let (row1, row2) = (&mut row1[cols.clone()], &mut rest[cols]);
                    for ((a0, a1), a2) in row0.iter_mut().zip(row1).zip(row2) {
                        let pp = *a0 + q * *a1 + r * *a2;
                        *a2 -= pp * z;
                        *a1 -= pp * y;
                        *a0 -= pp * x;
                    }
                } else {
                    for (a0, a1) in row0.iter_mut().zip(&mut tail[cols]) {
                        let pp = *a0 + q * *a1;
                        *a1 -= pp * y;
                        *a0 -= pp * x;
                    }
                }
                let mmin = nn.min(k + 3);
                let rows = a[(l - 1) * n..mmin * n].chunks_exact_mut(n);
                if k != nn - 1 {
                    for c in rows.map(|row| &mut row[k - 1..k + 2]) {
                        let pp = x * c[0] + y * c[1] + z * c[2];
                        c[2] -= pp * r;
                        c[1] -= pp * q;
                        c[0] -= pp;
                    }
                } else {
                    for c in rows.map(|row| &mut row[k - 1..k + 1]) {
                        let pp = x * c[0] + y * c[1];
                        c[1] -= pp * q;
                        c[0] -= pp;
                    }
                }
            }
            if l >= nn - 1 {
                break;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::eig::{eigenvalues, spectrum_distance as distance};
    use nalgebra::DMatrix;
    use proptest::prelude::*;

    /// Both solvers are backward stable; on matrices of order ≤ 12 with
    /// entries of order 1 and distinct eigenvalues they agree to ~1e-12.
    const AGREE_TOL: f64 = 1e-8;

    fn fast(m: &DMatrix<f64>) -> Vec<Complex64> {
        let n = m.nrows();
        let mut buf: Vec<f64> = (0..n * n).map(|k| m[(k / n, k % n)]).collect();
        let mut out = vec![Complex64::new(0.0, 0.0); n];
        eigenvalues_in_place(&mut buf, n, &mut out, Balancing::On).unwrap();
        out
    }

    #[test]
    fn cyclic_permutation_needs_exceptional_shifts() {
        // The 6-cycle permutation: eigenvalues are the 6th roots of unity, and
        // the standard shifts stall on it without the exceptional ones.
        let n = 6;
        let m = DMatrix::from_fn(n, n, |i, j| if j == (i + 1) % n { 1.0 } else { 0.0 });
        let got = fast(&m);
        let want: Vec<Complex64> = (0..n)
            .map(|k| Complex64::from_polar(1.0, 2.0 * std::f64::consts::PI * k as f64 / n as f64))
            .collect();
        assert!(distance(&got, &want) < 1e-12, "{got:?}");
    }

    /// The buffer may be longer than `n*n` (the contract says at least):
    /// only the leading `n*n` are the matrix, and the rest is neither read
    /// nor written.
    #[test]
    fn a_longer_buffer_holds_the_matrix_in_its_first_n_squared_entries() {
        let n = 5;
        let m = DMatrix::from_fn(n, n, |i, j| ((3 * i + 7 * j) % 11) as f64 - 5.0);
        let want = fast(&m);
        let mut buf: Vec<f64> = (0..n * n).map(|k| m[(k / n, k % n)]).collect();
        buf.extend_from_slice(&[7.0; 3 * 5 + 2]);
        let mut out = vec![Complex64::new(0.0, 0.0); n];
        eigenvalues_in_place(&mut buf, n, &mut out, Balancing::On).unwrap();
        assert_eq!(out, want);
        assert!(buf[n * n..].iter().all(|&x| x == 7.0));
    }

    #[test]
    fn tiny_sizes_and_non_finite_input() {
        assert_eq!(
            fast(&DMatrix::from_element(1, 1, -3.0)),
            vec![Complex64::new(-3.0, 0.0)]
        );
        let rot = DMatrix::from_row_slice(2, 2, &[0.0, -2.0, 2.0, 0.0]);
        assert!(
            distance(
                &fast(&rot),
                &[Complex64::new(0.0, 2.0), Complex64::new(0.0, -2.0)]
            ) < 1e-15
        );
        let mut buf = [1.0, f64::INFINITY, 0.0, 1.0];
        let mut out = [Complex64::new(0.0, 0.0); 2];
        assert!(matches!(
            eigenvalues_in_place(&mut buf, 2, &mut out, Balancing::On),
            Err(ControlError::NonFinite { row: 0, col: 1, .. })
        ));
    }

    proptest! {
        #[test]
        fn agrees_with_schur((n, entries) in (1usize..13).prop_flat_map(|n| (Just(n), proptest::collection::vec(-5.0f64..5.0, n * n)))) {
            let m = DMatrix::from_row_slice(n, n, &entries);
            let want = eigenvalues(&m).unwrap();
            let got = fast(&m);
            prop_assert!(distance(&got, &want) < AGREE_TOL * (1.0 + m.amax()), "{got:?} vs {want:?}");
        }

        /// Badly scaled matrices `D M D⁻¹` (entries spanning 1e-12..1e12) are
        /// what the balancing is for: their spectrum is that of the well
        /// scaled `M`.
        #[test]
        fn badly_scaled(n in 2usize..8, entries in proptest::collection::vec(-1.0f64..1.0, 64), exps in proptest::collection::vec(-6i32..6, 8)) {
            let well = DMatrix::from_fn(n, n, |i, j| entries[i * 8 + j]);
            let scaled = DMatrix::from_fn(n, n, |i, j| well[(i, j)] * 10f64.powi(exps[i] - exps[j]));
            let want = eigenvalues(&well).unwrap();
            let got = fast(&scaled);
            prop_assert!(distance(&got, &want) < AGREE_TOL, "{got:?} vs {want:?}");
        }
    }
}
