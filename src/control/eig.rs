//! Eigenvalues of real square matrices with a capped iteration.
//!
//! nalgebra's plain `complex_eigenvalues` runs its QR iteration with no cap
//! and can loop forever on hard inputs; every eigenvalue here goes through
//! `Schur::try_new(m, eps, max_iter)`, whose `None` becomes a
//! [`ControlError::NoConvergence`]. The eigenvalues are read off the real
//! quasi-triangular Schur form (1x1 blocks are real eigenvalues, 2x2 blocks
//! complex-conjugate pairs).
//!
//! [`eigenvalues`] takes a dynamic matrix; [`eigenvalues_fixed`] is the same
//! computation on a statically sized matrix (no heap allocation), for the
//! hot loops of the design search.

use super::error::{check_finite, ControlError};
use nalgebra::allocator::Allocator;
use nalgebra::{DMatrix, DefaultAllocator, Dim, DimDiff, DimSub, OMatrix, Schur, U1};
use num_complex::Complex64;

/// QR sweeps allowed per row of the matrix. LAPACK's `dhseqr` allows 30 per
/// eigenvalue; nalgebra's shifts are plainer (no exceptional shifts), so
/// twice that is allowed before the matrix is declared hopeless.
pub const SCHUR_SWEEPS_PER_ROW: usize = 60;

/// The iteration cap handed to `Schur::try_new` for an `n x n` matrix.
pub(crate) fn schur_cap(n: usize) -> usize {
    SCHUR_SWEEPS_PER_ROW * n.max(1)
}

/// Eigenvalues of a real square matrix, in the order of the Schur form
/// (complex pairs adjacent, positive imaginary part first).
pub fn eigenvalues(m: &DMatrix<f64>) -> Result<Vec<Complex64>, ControlError> {
    if !m.is_square() {
        return Err(ControlError::Shape {
            what: "matrix",
            rows: m.nrows(),
            cols: m.ncols(),
            expected: "square".into(),
        });
    }
    if m.nrows() == 0 {
        return Ok(Vec::new());
    }
    Ok(eigenvalues_fixed(m.clone())?.iter().copied().collect())
}

/// [`eigenvalues`] for any nalgebra dimension, static or dynamic; with a
/// static `D` nothing is allocated on the heap.
pub fn eigenvalues_fixed<D>(
    m: OMatrix<f64, D, D>,
) -> Result<nalgebra::OVector<Complex64, D>, ControlError>
where
    D: Dim + DimSub<U1>,
    DefaultAllocator:
        Allocator<D, DimDiff<D, U1>> + Allocator<DimDiff<D, U1>> + Allocator<D, D> + Allocator<D>,
{
    check_finite("matrix", &m)?;
    let n = m.nrows();
    let schur =
        Schur::try_new(m, f64::EPSILON, schur_cap(n)).ok_or(ControlError::NoConvergence {
            what: "real Schur (QR) iteration",
            iterations: schur_cap(n),
            size: n,
        })?;
    Ok(schur.complex_eigenvalues())
}

/// Largest real part of a set of eigenvalues (`-inf` for none).
pub fn spectral_abscissa(poles: &[Complex64]) -> f64 {
    poles.iter().map(|p| p.re).fold(f64::NEG_INFINITY, f64::max)
}

/// Largest distance from an eigenvalue in `a` to its nearest one in `b` and
/// back (test helper shared by the eigenvalue solvers' tests).
#[cfg(test)]
pub(crate) fn spectrum_distance(a: &[Complex64], b: &[Complex64]) -> f64 {
    let one_way = |x: &[Complex64], y: &[Complex64]| {
        x.iter()
            .map(|p| {
                y.iter()
                    .map(|q| (p - q).norm())
                    .fold(f64::INFINITY, f64::min)
            })
            .fold(0.0, f64::max)
    };
    one_way(a, b).max(one_way(b, a))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix5;
    use proptest::prelude::*;

    /// Eigenvalues of a well-conditioned matrix of order ≤ 8 with entries of
    /// order 1 are accurate to a few hundred ulps of its norm.
    const EIG_TOL: f64 = 1e-9;

    #[test]
    fn known_spectrum_of_a_companion_matrix() {
        // (s + 1)(s + 2)(s² + 2s + 5): roots -1, -2, -1 ± 2j.
        // Expanded: s⁴ + 5s³ + 13s² + 19s + 10.
        let m = DMatrix::from_row_slice(
            4,
            4,
            &[
                -5.0, -13.0, -19.0, -10.0, //
                1.0, 0.0, 0.0, 0.0, //
                0.0, 1.0, 0.0, 0.0, //
                0.0, 0.0, 1.0, 0.0,
            ],
        );
        let got = eigenvalues(&m).unwrap();
        let want = [
            Complex64::new(-1.0, 0.0),
            Complex64::new(-2.0, 0.0),
            Complex64::new(-1.0, 2.0),
            Complex64::new(-1.0, -2.0),
        ];
        assert!(spectrum_distance(&got, &want) < EIG_TOL, "{got:?}");
    }

    #[test]
    fn failures_are_values() {
        let mut m = DMatrix::<f64>::identity(3, 3);
        m[(1, 2)] = f64::NAN;
        assert!(matches!(
            eigenvalues(&m),
            Err(ControlError::NonFinite { row: 1, col: 2, .. })
        ));
        assert!(matches!(
            eigenvalues(&DMatrix::zeros(2, 3)),
            Err(ControlError::Shape { .. })
        ));
        assert!(eigenvalues(&DMatrix::zeros(0, 0)).unwrap().is_empty());
    }

    proptest! {
        /// Trace and determinant identities, and agreement of the static path.
        #[test]
        fn trace_and_determinant(entries in proptest::collection::vec(-3.0f64..3.0, 25)) {
            let m = Matrix5::from_row_slice(&entries);
            let ev = eigenvalues_fixed(m).unwrap();
            let tr: Complex64 = ev.iter().sum();
            let det: Complex64 = ev.iter().product();
            prop_assert!((tr.re - m.trace()).abs() < EIG_TOL * 10.0);
            prop_assert!(tr.im.abs() < EIG_TOL * 10.0);
            prop_assert!((det.re - m.determinant()).abs() < EIG_TOL * 100.0 * (1.0 + m.determinant().abs()));
            let dynamic = eigenvalues(&DMatrix::from_row_slice(5, 5, &entries)).unwrap();
            prop_assert!(spectrum_distance(&dynamic, ev.as_slice()) < EIG_TOL);
        }
    }
}
