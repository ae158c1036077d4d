//! The error type of the control numerics: every failure of a solver in
//! [`crate::control`] is a [`ControlError`] value carrying the numbers that
//! made it fail, never a panic, a NaN or a hang.

use thiserror::Error;

/// Why a control-numerics routine could not return a trustworthy result.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ControlError {
    /// An input matrix holds a NaN or an infinity.
    #[error("{what}[{row}][{col}] = {value} is not finite")]
    NonFinite {
        what: &'static str,
        row: usize,
        col: usize,
        value: f64,
    },
    /// Matrix dimensions do not fit together.
    #[error("{what} is {rows}x{cols}, expected {expected}")]
    Shape {
        what: &'static str,
        rows: usize,
        cols: usize,
        expected: String,
    },
    /// An iterative method hit its iteration cap.
    #[error("{what} did not converge within {iterations} iterations (size {size})")]
    NoConvergence {
        what: &'static str,
        iterations: usize,
        size: usize,
    },
    /// A weight that must be positive definite is not.
    #[error("{what} is not positive definite (smallest eigenvalue {min_eigenvalue:e})")]
    NotPositiveDefinite {
        what: &'static str,
        min_eigenvalue: f64,
    },
    /// A weight that must be symmetric is not.
    #[error("{what} is not symmetric (largest |m - mᵀ| = {asymmetry:e})")]
    NotSymmetric { what: &'static str, asymmetry: f64 },
    /// The Riccati equation has no stabilizing solution (e.g. (A, B) not
    /// stabilizable, or a Hamiltonian eigenvalue on the imaginary axis).
    #[error("no stabilizing Riccati solution: {reason}")]
    NoStabilizingSolution { reason: String },
    /// A quantity defined only for stable systems (the H∞ norm) was asked of
    /// a matrix with an eigenvalue in the closed right half-plane.
    #[error("A is not Hurwitz: an eigenvalue has real part {max_real:e} ≥ 0")]
    NotHurwitz { max_real: f64 },
    /// The discrete counterpart: an eigenvalue on or outside the unit circle.
    #[error("A is not Schur: an eigenvalue has modulus {spectral_radius:e} ≥ 1")]
    NotSchur { spectral_radius: f64 },
    /// A solution was computed but fails its own check.
    #[error("{what} check failed: {quantity} = {value:e} exceeds {tolerance:e}")]
    CheckFailed {
        what: &'static str,
        quantity: &'static str,
        value: f64,
        tolerance: f64,
    },
}

/// Rejects matrices holding a non-finite entry, naming the first one found.
pub(crate) fn check_finite<R: nalgebra::Dim, C: nalgebra::Dim, S>(
    what: &'static str,
    m: &nalgebra::Matrix<f64, R, C, S>,
) -> Result<(), ControlError>
where
    S: nalgebra::RawStorage<f64, R, C>,
{
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            let value = m[(i, j)];
            if !value.is_finite() {
                return Err(ControlError::NonFinite {
                    what,
                    row: i,
                    col: j,
                    value,
                });
            }
        }
    }
    Ok(())
}

/// Rejects a matrix whose shape is not `rows x cols`.
pub(crate) fn check_shape<R: nalgebra::Dim, C: nalgebra::Dim, S>(
    what: &'static str,
    m: &nalgebra::Matrix<f64, R, C, S>,
    rows: usize,
    cols: usize,
) -> Result<(), ControlError>
where
    S: nalgebra::RawStorage<f64, R, C>,
{
    if m.shape() != (rows, cols) {
        return Err(ControlError::Shape {
            what,
            rows: m.nrows(),
            cols: m.ncols(),
            expected: format!("{rows}x{cols}"),
        });
    }
    Ok(())
}
