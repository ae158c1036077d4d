//! The entry types of the small dense kernels (`gain`, `hermitian`): real
//! `f64` and `Complex64`.
//!
//! The gain of the perturbation channel is complex in general but real at
//! `ω = 0`, where the design search evaluates it most (the optimal loops
//! peak there). One generic kernel serves both, so the real case costs real
//! arithmetic (about a quarter of the complex flops) without a second copy
//! of the LU solve and the Householder reduction.

use num_complex::Complex64;
use std::iter::Sum;
use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub, SubAssign};

/// A real or complex matrix entry.
pub(crate) trait Entry:
    Copy
    + PartialEq
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + Sum
{
    const ZERO: Self;
    const ONE: Self;
    /// `re + j·im`; only called with `im = 0` for a real type.
    fn from_parts(re: f64, im: f64) -> Self;
    fn conj(self) -> Self;
    fn norm_sqr(self) -> f64;
    fn re(self) -> f64;
    fn recip(self) -> Self;
    fn norm(self) -> f64 {
        self.norm_sqr().sqrt()
    }
}

impl Entry for f64 {
    const ZERO: f64 = 0.0;
    const ONE: f64 = 1.0;
    fn from_parts(re: f64, im: f64) -> f64 {
        debug_assert!(im == 0.0, "a real entry has no imaginary part");
        re
    }
    fn conj(self) -> f64 {
        self
    }
    fn norm_sqr(self) -> f64 {
        self * self
    }
    fn re(self) -> f64 {
        self
    }
    fn recip(self) -> f64 {
        1.0 / self
    }
    fn norm(self) -> f64 {
        self.abs()
    }
}

impl Entry for Complex64 {
    const ZERO: Complex64 = Complex64::new(0.0, 0.0);
    const ONE: Complex64 = Complex64::new(1.0, 0.0);
    fn from_parts(re: f64, im: f64) -> Complex64 {
        Complex64::new(re, im)
    }
    fn conj(self) -> Complex64 {
        Complex64::conj(&self)
    }
    fn norm_sqr(self) -> f64 {
        Complex64::norm_sqr(&self)
    }
    fn re(self) -> f64 {
        self.re
    }
    fn recip(self) -> Complex64 {
        self.inv()
    }
    fn norm(self) -> f64 {
        Complex64::norm(self)
    }
}
