//! The gain of the perturbation channel at one frequency:
//! `σ_max(G(jω))` with `G(s) = H (sI − A)⁻¹ E`.
//!
//! [`FrequencyGain`] holds a checked copy of `(A, E, H)` and every buffer the
//! evaluation needs, so that repeated evaluations (the H∞ iteration, the
//! design search's early rejection) allocate nothing. `σ_max` is computed as
//! `√λ_max` of the smaller of `GᴴG` and `GGᴴ`.

use super::error::{check_finite, check_shape, ControlError};
use super::hermitian::largest_eigenvalue_in_place;
use super::scalar::Entry;
use nalgebra::DMatrix;
use num_complex::Complex64;

/// A system `(A, E, H)` loaded for fast gain evaluations.
#[derive(Debug, Clone, Default)]
pub struct FrequencyGain {
    sys: System,
    /// Buffers of the complex evaluation (any ω) and of the real one (ω = 0,
    /// where `G(0) = −H A⁻¹ E` is real: a quarter of the flops).
    complex: Buffers<Complex64>,
    real: Buffers<f64>,
    /// The gain at ω = 0 of the loaded system once computed: the design
    /// search asks for it twice per trial (early rejection, then the level
    /// set's start).
    zero_gain: Option<f64>,
}

/// The loaded `(A, E, H)`: `A` n×n, `E` n×p, `H` q×n, row-major copies.
#[derive(Debug, Clone, Default)]
struct System {
    n: usize,
    p: usize,
    q: usize,
    a: Vec<f64>,
    e: Vec<f64>,
    h: Vec<f64>,
    e_identity: bool,
    h_identity: bool,
}

/// The work buffers of one evaluation: the LU factors of `jωI − A`,
/// `X = (jωI − A)⁻¹E`, `G = H X`, `W = GᴴG` or `GGᴴ`, and the scratch of
/// the λ_max kernel.
#[derive(Debug, Clone, Default)]
struct Buffers<T> {
    lu: Vec<T>,
    x: Vec<T>,
    g: Vec<T>,
    w: Vec<T>,
    scratch: Vec<T>,
    reals: Vec<f64>,
}

impl<T: Entry> Buffers<T> {
    fn resize(&mut self, n: usize, p: usize, q: usize) {
        let k = p.min(q);
        resize(&mut self.lu, n * n, T::ZERO);
        resize(&mut self.x, n * p, T::ZERO);
        resize(&mut self.g, q * p, T::ZERO);
        resize(&mut self.w, k * k, T::ZERO);
        resize(&mut self.scratch, 2 * k, T::ZERO);
        resize(&mut self.reals, 2 * k, 0.0);
    }

    /// `σ_max(H (jωI − A)⁻¹ E)` in entries of type `T` (real only at ω = 0).
    fn sigma_max(&mut self, sys: &System, w_radps: f64) -> f64 {
        let (n, p, q) = (sys.n, sys.p, sys.q);
        // M = jωI − A, factored in place with partial pivoting; X = M⁻¹E.
        for i in 0..n {
            for j in 0..n {
                self.lu[i * n + j] =
                    T::from_parts(-sys.a[i * n + j], if i == j { w_radps } else { 0.0 });
            }
        }
        for i in 0..n {
            for j in 0..p {
                self.x[i * p + j] = if sys.e_identity {
                    if i == j {
                        T::ONE
                    } else {
                        T::ZERO
                    }
                } else {
                    T::from_parts(sys.e[i * p + j], 0.0)
                };
            }
        }
        if !lu_solve_in_place(&mut self.lu, n, &mut self.x, p) {
            return f64::INFINITY;
        }
        // G = H X (q×p); with H = I it is X itself.
        let g: &[T] = if sys.h_identity {
            &self.x
        } else {
            for i in 0..q {
                for j in 0..p {
                    let mut acc = T::ZERO;
                    for l in 0..n {
                        acc += self.x[l * p + j] * sys.h[i * n + l];
                    }
                    self.g[i * p + j] = acc;
                }
            }
            &self.g
        };
        // W = GᴴG (p×p) or GGᴴ (q×q), lower triangle only.
        let k = p.min(q);
        for i in 0..k {
            for j in 0..=i {
                let mut acc = T::ZERO;
                if p <= q {
                    for l in 0..q {
                        acc += g[l * p + i] * g[l * p + j].conj();
                    }
                } else {
                    for l in 0..p {
                        acc += g[i * p + l] * g[j * p + l].conj();
                    }
                }
                self.w[i * k + j] = acc;
            }
        }
        let lambda =
            largest_eigenvalue_in_place(&mut self.w, k, &mut self.scratch, &mut self.reals);
        lambda.max(0.0).sqrt()
    }
}

impl FrequencyGain {
    /// An empty workspace; [`FrequencyGain::load`] fills it.
    pub fn new() -> Self {
        Self::default()
    }

    /// Checks `A` (n×n), `E` (n×p), `H` (q×n) — non-empty, finite — and
    /// copies them in, reusing the buffers.
    pub fn load(
        &mut self,
        a: &DMatrix<f64>,
        e: &DMatrix<f64>,
        h: &DMatrix<f64>,
    ) -> Result<(), ControlError> {
        self.load_reporting(a, e, h).map(|_| ())
    }

    /// [`FrequencyGain::load`], returning whether `E` or `H` differ from the
    /// loaded ones. Reloading the same `E` and `H` (the design search: one
    /// plant, thousands of gains) copies only `A`: their checks, copies and
    /// identity tests were a third of the cost of a rejected trial.
    pub(crate) fn load_reporting(
        &mut self,
        a: &DMatrix<f64>,
        e: &DMatrix<f64>,
        h: &DMatrix<f64>,
    ) -> Result<bool, ControlError> {
        let n = a.nrows();
        if n == 0 {
            return Err(ControlError::Shape {
                what: "A",
                rows: 0,
                cols: a.ncols(),
                expected: "non-empty square".into(),
            });
        }
        check_shape("A", a, n, n)?;
        if e.ncols() == 0 {
            return Err(ControlError::Shape {
                what: "E",
                rows: e.nrows(),
                cols: 0,
                expected: format!("{n}xp with p ≥ 1"),
            });
        }
        check_shape("E", e, n, e.ncols())?;
        if h.nrows() == 0 {
            return Err(ControlError::Shape {
                what: "H",
                rows: 0,
                cols: h.ncols(),
                expected: format!("qx{n} with q ≥ 1"),
            });
        }
        check_shape("H", h, h.nrows(), n)?;
        check_finite("A", a)?;
        let (p, q) = (e.ncols(), h.nrows());
        let sys = &mut self.sys;
        if (sys.n, sys.p, sys.q) == (n, p, q) && same_entries(&sys.e, e) && same_entries(&sys.h, h)
        {
            fill_row_major(&mut sys.a, a);
            self.zero_gain = None;
            return Ok(false);
        }
        check_finite("E", e)?;
        check_finite("H", h)?;
        sys.n = n;
        sys.p = p;
        sys.q = q;
        fill_row_major(&mut sys.a, a);
        fill_row_major(&mut sys.e, e);
        fill_row_major(&mut sys.h, h);
        sys.e_identity = is_identity(e);
        sys.h_identity = is_identity(h);
        self.complex.resize(n, p, q);
        self.real.resize(n, p, q);
        self.zero_gain = None;
        Ok(true)
    }

    /// Number of states of the loaded system.
    pub fn n(&self) -> usize {
        self.sys.n
    }

    /// The loaded `A`, row-major.
    pub(crate) fn a(&self) -> &[f64] {
        &self.sys.a
    }

    /// `σ_max(H (jωI − A)⁻¹ E)`; `+inf` when `jω` is an eigenvalue of `A`
    /// (the resolvent does not exist there).
    pub fn gain(&mut self, w_radps: f64) -> f64 {
        if w_radps == 0.0 {
            *self
                .zero_gain
                .get_or_insert_with(|| self.real.sigma_max(&self.sys, 0.0))
        } else {
            self.complex.sigma_max(&self.sys, w_radps)
        }
    }
}

/// `σ_max(H (jωI − A)⁻¹ E)` at one frequency, checked inputs (see
/// [`FrequencyGain`] for repeated evaluations without allocation).
pub fn gain_at(
    a: &DMatrix<f64>,
    e: &DMatrix<f64>,
    h: &DMatrix<f64>,
    w_radps: f64,
) -> Result<f64, ControlError> {
    if !w_radps.is_finite() {
        return Err(ControlError::NonFinite {
            what: "w_radps",
            row: 0,
            col: 0,
            value: w_radps,
        });
    }
    let mut fg = FrequencyGain::new();
    fg.load(a, e, h)?;
    Ok(fg.gain(w_radps))
}

/// Solves `M X = B` in place (`M` n×n row-major, overwritten by its LU
/// factors; `B` n×p row-major, overwritten by `X`). Returns false when a
/// pivot is exactly zero (singular `M`).
fn lu_solve_in_place<T: Entry>(m: &mut [T], n: usize, b: &mut [T], p: usize) -> bool {
    for c in 0..n {
        // A plain scan: this search is a tenth of the gain's time when
        // written as `max_by` over `total_cmp` (norms recomputed per compare).
        let (mut piv, mut largest) = (c, m[c * n + c].norm_sqr());
        for i in (c + 1)..n {
            let size = m[i * n + c].norm_sqr();
            if size > largest {
                (piv, largest) = (i, size);
            }
        }
        // NaN entries leave `largest` NaN: singular as far as we can tell.
        if largest.is_nan() || largest <= 0.0 {
            return false;
        }
        if piv != c {
            for j in 0..n {
                m.swap(piv * n + j, c * n + j);
            }
            for j in 0..p {
                b.swap(piv * p + j, c * p + j);
            }
        }
        let inv = m[c * n + c].recip();
        for i in (c + 1)..n {
            let f = m[i * n + c] * inv;
            if f == T::ZERO {
                continue;
            }
            for j in (c + 1)..n {
                let t = m[c * n + j];
                m[i * n + j] -= f * t;
            }
            for j in 0..p {
                let t = b[c * p + j];
                b[i * p + j] -= f * t;
            }
        }
    }
    for c in (0..n).rev() {
        let inv = m[c * n + c].recip();
        for j in 0..p {
            let mut acc = b[c * p + j];
            for l in (c + 1)..n {
                acc -= m[c * n + l] * b[l * p + j];
            }
            b[c * p + j] = acc * inv;
        }
    }
    true
}

fn fill_row_major(buf: &mut Vec<f64>, m: &DMatrix<f64>) {
    buf.clear();
    buf.extend((0..m.nrows()).flat_map(|i| (0..m.ncols()).map(move |j| m[(i, j)])));
}

/// Whether the row-major `buf` holds exactly the entries of `m` (same
/// shape assumed).
fn same_entries(buf: &[f64], m: &DMatrix<f64>) -> bool {
    let cols = m.ncols();
    buf.len() == m.len()
        && buf
            .iter()
            .enumerate()
            .all(|(k, &v)| v == m[(k / cols, k % cols)])
}

fn resize<T: Clone>(buf: &mut Vec<T>, len: usize, value: T) {
    buf.clear();
    buf.resize(len, value);
}

fn is_identity(m: &DMatrix<f64>) -> bool {
    m.is_square()
        && (0..m.nrows())
            .all(|i| (0..m.ncols()).all(|j| m[(i, j)] == if i == j { 1.0 } else { 0.0 }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// σ_max is perfectly conditioned in G; G(jω) itself is computed by a
    /// backward-stable solve, so the agreement is limited by cond(jωI − A)·ε.
    const GAIN_TOL: f64 = 1e-10;

    /// The reference: dense complex inverse and nalgebra's SVD.
    fn reference(a: &DMatrix<f64>, e: &DMatrix<f64>, h: &DMatrix<f64>, w: f64) -> f64 {
        let n = a.nrows();
        let m = DMatrix::from_fn(n, n, |i, j| {
            Complex64::new(-a[(i, j)], if i == j { w } else { 0.0 })
        });
        let g = h.map(|x| Complex64::new(x, 0.0))
            * m.try_inverse().unwrap()
            * e.map(|x| Complex64::new(x, 0.0));
        g.singular_values().max()
    }

    #[test]
    fn first_order_closed_form() {
        // 1/(jω + 2): |G| = 1/√(ω² + 4).
        let a = DMatrix::from_element(1, 1, -2.0);
        let one = DMatrix::from_element(1, 1, 1.0);
        assert!((gain_at(&a, &one, &one, 0.0).unwrap() - 0.5).abs() < 1e-15);
        assert!((gain_at(&a, &one, &one, 3.0).unwrap() - 1.0 / 13f64.sqrt()).abs() < 1e-15);
        // A pole on the axis: the resolvent does not exist there.
        let integ = DMatrix::from_element(1, 1, 0.0);
        assert_eq!(gain_at(&integ, &one, &one, 0.0).unwrap(), f64::INFINITY);
    }

    #[test]
    fn failures_are_values() {
        let a = DMatrix::<f64>::identity(2, 2);
        assert!(matches!(
            gain_at(&a, &DMatrix::zeros(3, 1), &DMatrix::zeros(1, 2), 1.0),
            Err(ControlError::Shape { what: "E", .. })
        ));
        assert!(matches!(
            gain_at(&a, &DMatrix::zeros(2, 1), &DMatrix::zeros(1, 3), 1.0),
            Err(ControlError::Shape { what: "H", .. })
        ));
        let mut bad = a.clone();
        bad[(1, 1)] = f64::NAN;
        assert!(matches!(
            gain_at(&bad, &a, &a, 1.0),
            Err(ControlError::NonFinite { what: "A", .. })
        ));
        assert!(gain_at(&a, &a, &a, f64::NAN).is_err());
    }

    proptest! {
        #[test]
        fn agrees_with_dense_svd(
            (n, p, q) in (1usize..8, 1usize..5, 1usize..5),
            vals in proptest::collection::vec(-2.0f64..2.0, 64 + 32 + 32),
            w in 0.0f64..20.0,
        ) {
            let a = DMatrix::from_fn(n, n, |i, j| vals[i * 8 + j] - if i == j { 3.0 } else { 0.0 });
            let e = DMatrix::from_fn(n, p, |i, j| vals[64 + i * 4 + j]);
            let h = DMatrix::from_fn(q, n, |i, j| vals[96 + i * 8 + j]);
            // ω = 0 takes the real path.
            for w in [w, 0.0] {
                let got = gain_at(&a, &e, &h, w).unwrap();
                let want = reference(&a, &e, &h, w);
                prop_assert!((got - want).abs() <= GAIN_TOL * want.max(1e-3), "ω = {w}: {got} vs {want}");
            }
            let eye = DMatrix::identity(n, n);
            let got_i = gain_at(&a, &eye, &eye, w).unwrap();
            let want_i = reference(&a, &eye, &eye, w);
            prop_assert!((got_i - want_i).abs() <= GAIN_TOL * want_i, "{got_i} vs {want_i}");
        }
    }
}
