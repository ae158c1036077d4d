//! The matrix exponential `e^X` by scaled [6/6] Padé and squaring: the
//! input is checked finite, the number of squarings is capped, and the
//! result is checked finite, so a bad matrix is an `Err`, not a NaN or a
//! panic inside a library solver.

use nalgebra::DMatrix;
use thiserror::Error;

/// Why `e^X` could not be computed.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ExpmError {
    #[error("matrix exponential: the argument is {rows}×{cols}, not square")]
    NotSquare { rows: usize, cols: usize },
    #[error("matrix exponential: input has a non-finite entry at ({row}, {col})")]
    NonFiniteInput { row: usize, col: usize },
    #[error("matrix exponential: 1-norm {norm:e} of A·dt is too large (more than {MAX_SQUARINGS} squarings)")]
    TooLarge { norm: f64 },
    #[error("matrix exponential: the Padé denominator is singular")]
    Singular,
    #[error("matrix exponential: result is not finite (A·dt 1-norm {norm:e})")]
    NonFiniteResult { norm: f64 },
}

/// Cap on squarings in the exponential: 2^64 times the Padé radius is far
/// beyond any `A dt` that can have a finite exponential in f64.
pub const MAX_SQUARINGS: u32 = 64;

/// Norm below which the [6/6] Padé approximant is used unscaled: for
/// `‖X‖₁ ≤ 1/2` its relative error is below 3.4e-16 (Golub & Van Loan,
/// Matrix Computations, 3rd ed., §11.3.1, bound with p = q = 6).
const PADE_RADIUS: f64 = 0.5;

/// [6/6] Padé coefficients `c_k = (12-k)! 6! / (12! k! (6-k)!)`.
const PADE6: [f64; 7] = [
    1.0,
    0.5,
    5.0 / 44.0,
    1.0 / 66.0,
    1.0 / 792.0,
    1.0 / 15840.0,
    1.0 / 665280.0,
];

/// `e^X` for a square matrix by scaled [6/6] Padé and squaring.
pub fn expm(x: &DMatrix<f64>) -> Result<DMatrix<f64>, ExpmError> {
    let n = x.nrows();
    if x.ncols() != n {
        return Err(ExpmError::NotSquare {
            rows: n,
            cols: x.ncols(),
        });
    }
    if let Some(idx) = x.iter().position(|v| !v.is_finite()) {
        // Column-major storage.
        return Err(ExpmError::NonFiniteInput {
            row: idx % n,
            col: idx / n,
        });
    }
    let norm = norm1(x);
    let squarings = if norm > PADE_RADIUS {
        (norm / PADE_RADIUS).log2().ceil() as u32
    } else {
        0
    };
    if squarings > MAX_SQUARINGS {
        return Err(ExpmError::TooLarge { norm });
    }
    let xs = x / 2f64.powi(squarings as i32);
    // Even and odd parts of the numerator; the denominator is N(-X).
    let eye = DMatrix::<f64>::identity(n, n);
    let mut power = eye.clone();
    let mut even = eye.clone() * PADE6[0];
    let mut odd = DMatrix::<f64>::zeros(n, n);
    for (k, c) in PADE6.iter().enumerate().skip(1) {
        power = &power * &xs;
        if k % 2 == 0 {
            even += &power * *c;
        } else {
            odd += &power * *c;
        }
    }
    let num = &even + &odd;
    let den = &even - &odd;
    let mut result = den.lu().solve(&num).ok_or(ExpmError::Singular)?;
    for _ in 0..squarings {
        result = &result * &result;
    }
    if result.iter().any(|v| !v.is_finite()) {
        return Err(ExpmError::NonFiniteResult { norm });
    }
    Ok(result)
}

fn norm1(x: &DMatrix<f64>) -> f64 {
    x.column_iter()
        .map(|c| c.iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_generator_gives_cos_and_sin_with_squarings() {
        // ‖X‖₁ = 20 forces 6 squarings; e^{[[0, w], [-w, 0]]} is a rotation.
        let w = 20.0;
        let e = expm(&DMatrix::from_row_slice(2, 2, &[0.0, w, -w, 0.0])).unwrap();
        let r = DMatrix::from_row_slice(2, 2, &[w.cos(), w.sin(), -w.sin(), w.cos()]);
        assert!((&e - &r).abs().max() < 1e-11, "{e}");
    }

    #[test]
    fn bad_input_is_an_error_not_a_nan() {
        assert!(matches!(
            expm(&DMatrix::from_element(1, 1, f64::NAN)),
            Err(ExpmError::NonFiniteInput { row: 0, col: 0 })
        ));
        assert!(matches!(
            expm(&DMatrix::from_element(1, 1, 1e300)),
            Err(ExpmError::TooLarge { .. }) | Err(ExpmError::NonFiniteResult { .. })
        ));
        assert!(matches!(
            expm(&DMatrix::zeros(2, 3)),
            Err(ExpmError::NotSquare { rows: 2, cols: 3 })
        ));
    }
}
