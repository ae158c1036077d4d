//! The H∞ norm of `G(s) = H (sI − A)⁻¹ E` and the complex stability radius
//! `r_c(A, E, H) = 1 / ‖G‖∞`.
//!
//! Method: the level-set iteration of Boyd–Balakrishnan / Bruinsma–Steinbuch.
//! For a level `γ`, the frequencies where `σ_max(G(jω)) = γ` are the
//! imaginary-axis eigenvalues `jω` of the Hamiltonian
//! `[[A, EEᵀ/γ], [−HᵀH/γ, −Aᵀ]]`. Starting from the gain at `ω = 0`,
//! each step tests the level
//! `γ_lb·(1 + 2·HINF_REL_TOL)`: no crossing proves `‖G‖∞` is below it and
//! ends the iteration; otherwise the gain is evaluated directly at the
//! midpoints of consecutive crossings and the best becomes the new `γ_lb`,
//! improved by one parabolic step inside its interval (a skewed peak is not
//! at the midpoint; the step saves Hamiltonian solves).
//! The Hamiltonian only *locates* frequencies: the returned norm is always
//! a gain evaluated at a frequency, so it is a true lower bound, within
//! `2·HINF_REL_TOL` relative of the norm.
//!
//! Conventions: `A` must be Hurwitz for the norm to be finite; otherwise
//! [`HinfWorkspace::hinf_norm`] returns [`ControlError::NotHurwitz`] and
//! [`HinfWorkspace::stability_radius`] returns 0 (the unperturbed system is
//! already unstable, so the smallest destabilizing perturbation is zero).
//! When `G ≡ 0` (e.g. `E = 0`) the norm is 0 and the radius `+inf`: no
//! perturbation entering through `E` and seen through `H` can destabilize.

use super::error::ControlError;
use super::gain::FrequencyGain;
use super::hqr::{eigenvalues_in_place, Balancing};
use nalgebra::DMatrix;
use num_complex::Complex64;

/// Relative tolerance of the level-set iteration: the returned norm `γ`
/// satisfies `γ ≤ ‖G‖∞ < γ·(1 + 2·HINF_REL_TOL)`.
pub const HINF_REL_TOL: f64 = 5e-13;

/// Level-set steps allowed. Convergence is quadratic and a good start is
/// usually within a few percent, so 3–5 steps are typical; 50 means failure.
pub const HINF_MAX_STEPS: usize = 50;

/// `|Re λ| ≤ AXIS_TOL · ρ(Ham)` counts a Hamiltonian eigenvalue as on the
/// imaginary axis. Rounding can push a genuine crossing off the axis by
/// about `ε‖Ham‖ / separation`; 1e-8 keeps crossings down to separations of
/// ~1e-8 relative, and a spurious candidate only costs one extra gain
/// evaluation (it can never lower the bound).
const AXIS_TOL: f64 = 1e-8;

/// The H∞ norm and where it is attained.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HinfNorm {
    /// `max_ω σ_max(G(jω))` (≥ 0).
    pub norm: f64,
    /// A frequency (rad/s, ≥ 0) at which the gain equals `norm`.
    pub peak_radps: f64,
    /// Hamiltonian eigenvalue problems solved.
    pub hamiltonian_solves: usize,
}

/// Reusable buffers for H∞ norms and stability radii: after the first call
/// on a given size, evaluations allocate nothing.
#[derive(Debug, Clone, Default)]
pub struct HinfWorkspace {
    gain: FrequencyGain,
    eet: Vec<f64>,
    hth: Vec<f64>,
    ham: Vec<f64>,
    eigs: Vec<Complex64>,
    poles: Vec<Complex64>,
    freqs: Vec<f64>,
}

impl HinfWorkspace {
    pub fn new() -> Self {
        Self::default()
    }

    /// `‖H (sI − A)⁻¹ E‖∞`; `A` n×n Hurwitz, `E` n×p, `H` q×n.
    pub fn hinf_norm(
        &mut self,
        a: &DMatrix<f64>,
        e: &DMatrix<f64>,
        h: &DMatrix<f64>,
    ) -> Result<HinfNorm, ControlError> {
        self.load(a, e, h)?;
        self.loaded_norm()
    }

    /// [`HinfWorkspace::hinf_norm`] of the loaded system (its poles
    /// computed here).
    pub fn loaded_norm(&mut self) -> Result<HinfNorm, ControlError> {
        let n = self.gain.n();
        self.poles.clear();
        self.poles.resize(n, Complex64::new(0.0, 0.0));
        self.ham.clear();
        self.ham.extend_from_slice(self.gain.a());
        eigenvalues_in_place(&mut self.ham, n, &mut self.poles, Balancing::On)?;
        self.level_set()
    }

    /// [`HinfWorkspace::stability_radius`] of the loaded system.
    pub fn loaded_stability_radius(&mut self) -> Result<f64, ControlError> {
        radius_of(self.loaded_norm())
    }

    /// [`HinfWorkspace::hinf_norm`] when the eigenvalues of `A` are already
    /// known (the design search computes them for the pole-region
    /// constraint): saves one eigenvalue problem. `poles` must be the
    /// eigenvalues of `A`; they decide the Hurwitz test.
    pub fn hinf_norm_with_poles(
        &mut self,
        a: &DMatrix<f64>,
        e: &DMatrix<f64>,
        h: &DMatrix<f64>,
        poles: &[Complex64],
    ) -> Result<HinfNorm, ControlError> {
        self.load(a, e, h)?;
        self.loaded_norm_with_poles(poles)
    }

    /// Checks and loads `(A, E, H)` for [`HinfWorkspace::gain`] and
    /// [`HinfWorkspace::loaded_norm_with_poles`].
    pub fn load(
        &mut self,
        a: &DMatrix<f64>,
        e: &DMatrix<f64>,
        h: &DMatrix<f64>,
    ) -> Result<(), ControlError> {
        if self.gain.load_reporting(a, e, h)? {
            gram(&mut self.eet, e, false);
            gram(&mut self.hth, h, true);
        }
        Ok(())
    }

    /// `σ_max(G(jω))` of the loaded system: a lower bound on its H∞ norm at
    /// the price of one gain evaluation (see [`FrequencyGain::gain`]).
    pub fn gain(&mut self, w_radps: f64) -> f64 {
        self.gain.gain(w_radps)
    }

    /// [`HinfWorkspace::hinf_norm_with_poles`] of the loaded system.
    pub fn loaded_norm_with_poles(
        &mut self,
        poles: &[Complex64],
    ) -> Result<HinfNorm, ControlError> {
        if poles.len() != self.gain.n() {
            return Err(ControlError::Shape {
                what: "poles",
                rows: poles.len(),
                cols: 1,
                expected: format!("{}x1 (one per state)", self.gain.n()),
            });
        }
        self.poles.clear();
        self.poles.extend_from_slice(poles);
        self.level_set()
    }

    /// The level-set iteration on the loaded system, given its poles.
    fn level_set(&mut self) -> Result<HinfNorm, ControlError> {
        let n = self.gain.n();
        let max_real = super::eig::spectral_abscissa(&self.poles);
        if max_real >= 0.0 {
            return Err(ControlError::NotHurwitz { max_real });
        }
        // Start from ω = 0 alone: the gain there is real (cheap), and the
        // well-damped loops of the design search mostly peak there, when the
        // first Hamiltonian solve settles the norm. A peak elsewhere is
        // found by the iteration itself (one more solve, typically), which
        // costs less than complex gains at every pole frequency of every
        // evaluation.
        let (mut best, mut peak) = (self.gain.gain(0.0), 0.0);
        if best == 0.0 {
            (best, peak) = self.zero_gain_fallback();
            if best == 0.0 {
                return Ok(HinfNorm {
                    norm: 0.0,
                    peak_radps: 0.0,
                    hamiltonian_solves: 0,
                });
            }
        }
        for step in 0..HINF_MAX_STEPS {
            let level = best * (1.0 + 2.0 * HINF_REL_TOL);
            self.crossings(level)?;
            let mut improved = false;
            let mut bracket = (0.0, 0.0);
            for i in 1..self.freqs.len() {
                let (lo, hi) = (self.freqs[i - 1], self.freqs[i]);
                let w = 0.5 * (lo + hi);
                let g = self.gain.gain(w);
                if g > best {
                    (best, peak, bracket) = (g, w, (lo, hi));
                    improved |= g > level;
                }
            }
            if !improved {
                return Ok(HinfNorm {
                    norm: best,
                    peak_radps: peak,
                    hamiltonian_solves: step + 1,
                });
            }
            (best, peak) = self.parabolic_step(best, peak, bracket);
        }
        Err(ControlError::NoConvergence {
            what: "H∞ level-set iteration",
            iterations: HINF_MAX_STEPS,
            size: n,
        })
    }

    /// Complex stability radius `1 / ‖H (sI − A)⁻¹ E‖∞`: 0 when `A` is not
    /// Hurwitz, `+inf` when the transfer function is identically zero.
    pub fn stability_radius(
        &mut self,
        a: &DMatrix<f64>,
        e: &DMatrix<f64>,
        h: &DMatrix<f64>,
    ) -> Result<f64, ControlError> {
        radius_of(self.hinf_norm(a, e, h))
    }

    /// [`HinfWorkspace::stability_radius`] with the eigenvalues of `A`
    /// given (see [`HinfWorkspace::hinf_norm_with_poles`]).
    pub fn stability_radius_with_poles(
        &mut self,
        a: &DMatrix<f64>,
        e: &DMatrix<f64>,
        h: &DMatrix<f64>,
        poles: &[Complex64],
    ) -> Result<f64, ControlError> {
        radius_of(self.hinf_norm_with_poles(a, e, h, poles))
    }

    /// The midpoint of two crossings is the peak only if the peak is
    /// symmetric; three more gains in the bracket and the vertex of their
    /// parabola correct for the skew, which saves Hamiltonian solves (each
    /// costs several gain evaluations). Returns the best (gain, frequency).
    fn parabolic_step(&mut self, best: f64, peak: f64, (lo, hi): (f64, f64)) -> (f64, f64) {
        let h = 0.25 * (hi - lo);
        let (gl, gr) = (self.gain.gain(peak - h), self.gain.gain(peak + h));
        let mut result = (best, peak);
        for (g, w) in [(gl, peak - h), (gr, peak + h)] {
            if g > result.0 {
                result = (g, w);
            }
        }
        let curvature = gl - 2.0 * best + gr;
        if curvature < 0.0 {
            let w = (peak + 0.5 * h * (gl - gr) / curvature).clamp(lo, hi);
            let g = self.gain.gain(w);
            if g > result.0 {
                result = (g, w);
            }
        }
        result
    }

    /// Sorted frequencies `ω ≥ 0` where the Hamiltonian at `level` has an
    /// eigenvalue on the imaginary axis, into `self.freqs`.
    fn crossings(&mut self, level: f64) -> Result<(), ControlError> {
        let n = self.gain.n();
        let m = 2 * n;
        self.ham.clear();
        self.ham.resize(m * m, 0.0);
        self.eigs.clear();
        self.eigs.resize(m, Complex64::new(0.0, 0.0));
        let inv = 1.0 / level;
        let a = self.gain.a();
        for i in 0..n {
            for j in 0..n {
                self.ham[i * m + j] = a[i * n + j];
                self.ham[i * m + n + j] = self.eet[i * n + j] * inv;
                self.ham[(n + i) * m + j] = -self.hth[i * n + j] * inv;
                self.ham[(n + i) * m + n + j] = -a[j * n + i];
            }
        }
        // Unbalanced: only the eigenvalues near the axis matter and each
        // is only a candidate frequency, checked by a direct gain evaluation.
        eigenvalues_in_place(&mut self.ham, m, &mut self.eigs, Balancing::Off)?;
        let radius = self.eigs.iter().map(|z| z.norm()).fold(0.0, f64::max);
        self.freqs.clear();
        for z in &self.eigs {
            if z.im >= 0.0 && z.re.abs() <= AXIS_TOL * radius {
                self.freqs.push(z.im);
            }
        }
        self.freqs.sort_by(f64::total_cmp);
        Ok(())
    }

    /// When the gain is exactly 0 at every starting frequency: a nonzero
    /// `G` has entries of degree < n over a common denominator, so it can
    /// vanish at no more than n − 1 frequencies; n + 1 more distinct ones
    /// settle whether `G ≡ 0`. Returns the best (gain, frequency) found.
    fn zero_gain_fallback(&mut self) -> (f64, f64) {
        let n = self.gain.n();
        let scale = self.poles.iter().map(|z| z.norm()).fold(1.0, f64::max);
        let mut best = (0.0, 0.0);
        for i in 0..=n {
            let w = scale * 10f64.powf(i as f64 / n as f64 - 0.5);
            let g = self.gain.gain(w);
            if g > best.0 {
                best = (g, w);
            }
        }
        best
    }
}

/// The radius conventions of the module doc applied to a norm result.
fn radius_of(norm: Result<HinfNorm, ControlError>) -> Result<f64, ControlError> {
    match norm {
        Ok(HinfNorm { norm: 0.0, .. }) => Ok(f64::INFINITY),
        Ok(HinfNorm { norm, .. }) => Ok(1.0 / norm),
        Err(ControlError::NotHurwitz { .. }) => Ok(0.0),
        Err(other) => Err(other),
    }
}

/// `M Mᵀ` (or `MᵀM` with `transpose_first`) as a row-major n×n buffer.
fn gram(out: &mut Vec<f64>, m: &DMatrix<f64>, transpose_first: bool) {
    let (n, k) = if transpose_first {
        (m.ncols(), m.nrows())
    } else {
        (m.nrows(), m.ncols())
    };
    out.clear();
    out.resize(n * n, 0.0);
    for i in 0..n {
        for j in 0..n {
            out[i * n + j] = (0..k)
                .map(|l| {
                    if transpose_first {
                        m[(l, i)] * m[(l, j)]
                    } else {
                        m[(i, l)] * m[(j, l)]
                    }
                })
                .sum();
        }
    }
}

/// [`HinfWorkspace::hinf_norm`] with a fresh workspace.
pub fn hinf_norm(
    a: &DMatrix<f64>,
    e: &DMatrix<f64>,
    h: &DMatrix<f64>,
) -> Result<HinfNorm, ControlError> {
    HinfWorkspace::new().hinf_norm(a, e, h)
}

/// [`HinfWorkspace::stability_radius`] with a fresh workspace.
pub fn stability_radius(
    a: &DMatrix<f64>,
    e: &DMatrix<f64>,
    h: &DMatrix<f64>,
) -> Result<f64, ControlError> {
    HinfWorkspace::new().stability_radius(a, e, h)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::paper_data::paper_model;
    use crate::control::{eigenvalues, gain_at, lqr, Wedge};
    use crate::design::paper::{
        DEFC_K as DEFC_PRINTED, LQR1_K as LQR1_PRINTED, LQR2_K as LQR2_PRINTED,
    };
    use crate::model::LinearModel;
    use proptest::prelude::*;

    /// The level-set result against the grid-plus-refinement reference (the
    /// brief's accuracy goal; the iteration itself targets 1e-12).
    const REFERENCE_TOL: f64 = 1e-9;

    /// The paper's r_c values are quoted to 4 decimals.
    const RC_TOL: f64 = 1e-4;

    /// Reference H∞ norm: a log grid over a band far wider than the poles,
    /// then golden-section refinement around the best local maxima.
    fn reference_norm(a: &DMatrix<f64>, e: &DMatrix<f64>, h: &DMatrix<f64>) -> f64 {
        let mut fg = FrequencyGain::new();
        fg.load(a, e, h).unwrap();
        let mags: Vec<f64> = eigenvalues(a).unwrap().iter().map(|z| z.norm()).collect();
        let lo = mags.iter().cloned().fold(f64::INFINITY, f64::min).max(1e-6) * 1e-4;
        let hi = mags.iter().cloned().fold(0.0, f64::max) * 1e4;
        const POINTS: usize = 4000;
        let mut w: Vec<f64> = vec![0.0];
        w.extend((0..POINTS).map(|i| lo * (hi / lo).powf(i as f64 / (POINTS - 1) as f64)));
        let g: Vec<f64> = w.iter().map(|&x| fg.gain(x)).collect();
        let mut peaks: Vec<usize> = (0..w.len())
            .filter(|&i| (i == 0 || g[i] >= g[i - 1]) && (i + 1 == w.len() || g[i] >= g[i + 1]))
            .collect();
        peaks.sort_by(|&i, &j| g[j].total_cmp(&g[i]));
        let mut best = g.iter().cloned().fold(0.0, f64::max);
        for &i in peaks.iter().take(8) {
            let (mut x0, mut x1) = (w[i.saturating_sub(1)], w[(i + 1).min(w.len() - 1)]);
            let phi = (5f64.sqrt() - 1.0) / 2.0;
            for _ in 0..200 {
                let (c, d) = (x1 - phi * (x1 - x0), x0 + phi * (x1 - x0));
                if fg.gain(c) > fg.gain(d) {
                    x1 = d;
                } else {
                    x0 = c;
                }
            }
            best = best.max(fg.gain(0.5 * (x0 + x1)));
        }
        best
    }

    fn closed_loop(m: &LinearModel, k: &[[f64; 5]; 2]) -> DMatrix<f64> {
        let k = DMatrix::from_fn(2, 5, |i, j| k[i][j]);
        &m.a - &m.b * k
    }

    #[test]
    fn paper_stability_radii() {
        let m = paper_model();
        let eye = DMatrix::identity(5, 5);
        // Table III gains; r_c with E = H = I (the paper prints neither; this
        // choice reproduces its ordering), as tests/design_paper.rs checks.
        let defc = closed_loop(&m, &DEFC_PRINTED);
        let lqr1 = closed_loop(&m, &LQR1_PRINTED);
        let lqr2 = closed_loop(&m, &LQR2_PRINTED);
        let mut ws = HinfWorkspace::new();
        for (name, acl, want) in [
            ("DEFC", &defc, 1.0005),
            ("LQR1", &lqr1, 0.7195),
            ("LQR2", &lqr2, 0.3078),
        ] {
            let rc = stability_radius(acl, &eye, &eye).unwrap();
            assert!(
                (rc - want).abs() < RC_TOL,
                "{name}: r_c = {rc}, paper {want}"
            );
            // Known poles change the work, not the answer.
            let poles = eigenvalues(acl).unwrap();
            assert_eq!(
                ws.stability_radius_with_poles(acl, &eye, &eye, &poles)
                    .unwrap(),
                rc
            );
        }
        assert!(matches!(
            ws.stability_radius_with_poles(&defc, &eye, &eye, &[Complex64::new(-1.0, 0.0)]),
            Err(ControlError::Shape { what: "poles", .. })
        ));
        // DEFC's poles (numpy.linalg.eigvals(A − B K_DEFC)): −627, −155,
        // −13.6, −26.8 ± 22.5j, inside the wedge.
        let poles = eigenvalues(&defc).unwrap();
        for want in [
            Complex64::new(-627.0, 0.0),
            Complex64::new(-155.0, 0.0),
            Complex64::new(-13.6, 0.0),
            Complex64::new(-26.8, 22.5),
        ] {
            let nearest = poles
                .iter()
                .map(|p| (p - want).norm() / want.norm())
                .fold(f64::INFINITY, f64::min);
            assert!(nearest < 0.01, "{want} not among {poles:?}");
        }
        assert!(Wedge::PAPER.check(&poles).inside);
        // The LQR gains solved from Q/R (not the printed ones).
        let q2 = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![
            1000.0, 1000.0, 100.0, 100.0, 100.0,
        ]));
        for (name, q, r, want) in [
            (
                "LQR1",
                DMatrix::identity(5, 5) * 10.0,
                DMatrix::identity(2, 2),
                0.7201,
            ),
            ("LQR2", q2, DMatrix::identity(2, 2) * 10.0, 0.3074),
        ] {
            let d = lqr(&m.a, &m.b, &q, &r).unwrap();
            let rc = stability_radius(&(&m.a - &m.b * &d.k), &eye, &eye).unwrap();
            assert!(
                (rc - want).abs() < RC_TOL,
                "{name} (solved): r_c = {rc}, expected {want}"
            );
            let inside = Wedge::PAPER.check(&d.poles).inside;
            assert_eq!(inside, name == "LQR1", "{name} wedge membership");
        }
    }

    #[test]
    fn closed_forms() {
        // 1/(s + a): ‖G‖∞ = 1/a at ω = 0.
        for a in [0.01, 1.0, 250.0] {
            let one = DMatrix::from_element(1, 1, 1.0);
            let r = hinf_norm(&DMatrix::from_element(1, 1, -a), &one, &one).unwrap();
            assert!(
                (r.norm - 1.0 / a).abs() <= 1e-12 / a && r.peak_radps == 0.0,
                "{r:?}"
            );
        }
        // ωn²/(s² + 2ζωn s + ωn²): peak 1/(2ζ√(1−ζ²)) at ωn√(1−2ζ²).
        for (zeta, wn) in [(0.05, 3.0), (0.3, 0.2), (0.001, 40.0)] {
            let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -wn * wn, -2.0 * zeta * wn]);
            let e = DMatrix::from_row_slice(2, 1, &[0.0, wn * wn]);
            let h = DMatrix::from_row_slice(1, 2, &[1.0, 0.0]);
            let r = hinf_norm(&a, &e, &h).unwrap();
            let want = 1.0 / (2.0 * zeta * (1.0 - zeta * zeta).sqrt());
            assert!(
                (r.norm - want).abs() <= 1e-11 * want,
                "ζ = {zeta}: {r:?} vs {want}"
            );
            let w_peak = wn * (1.0 - 2.0 * zeta * zeta).sqrt();
            assert!(
                (r.peak_radps - w_peak).abs() <= 1e-4 * w_peak,
                "{r:?} vs ω = {w_peak}"
            );
        }
    }

    #[test]
    fn failures_and_conventions() {
        let eye = DMatrix::<f64>::identity(2, 2);
        let unstable = DMatrix::from_row_slice(2, 2, &[0.5, 1.0, 0.0, -1.0]);
        assert_eq!(stability_radius(&unstable, &eye, &eye).unwrap(), 0.0);
        assert!(
            matches!(hinf_norm(&unstable, &eye, &eye), Err(ControlError::NotHurwitz { max_real }) if max_real == 0.5)
        );
        // A pole on the axis is not Hurwitz either.
        let oscillator = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -1.0, 0.0]);
        assert_eq!(stability_radius(&oscillator, &eye, &eye).unwrap(), 0.0);
        let stable = DMatrix::from_row_slice(2, 2, &[-1.0, 3.0, 0.0, -2.0]);
        assert_eq!(
            stability_radius(&stable, &DMatrix::zeros(2, 1), &eye).unwrap(),
            f64::INFINITY
        );
        let mut nan = stable.clone();
        nan[(0, 1)] = f64::NAN;
        assert!(matches!(
            stability_radius(&nan, &eye, &eye),
            Err(ControlError::NonFinite { what: "A", .. })
        ));
        assert!(matches!(
            stability_radius(&stable, &DMatrix::identity(3, 3), &eye),
            Err(ControlError::Shape { what: "E", .. })
        ));
        assert!(matches!(
            stability_radius(&DMatrix::zeros(2, 3), &eye, &eye),
            Err(ControlError::Shape { what: "A", .. })
        ));
    }

    fn stable_system() -> impl Strategy<Value = (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>)> {
        (1usize..9, 1usize..5, 1usize..5, 0.05f64..2.0).prop_flat_map(|(n, p, q, margin)| {
            (
                proptest::collection::vec(-2.0f64..2.0, n * n),
                proptest::collection::vec(-2.0f64..2.0, n * p),
                proptest::collection::vec(-2.0f64..2.0, q * n),
            )
                .prop_map(move |(a, e, h)| {
                    let mut a = DMatrix::from_vec(n, n, a);
                    // Shift the spectrum so that the rightmost pole sits at −margin.
                    let shift =
                        crate::control::spectral_abscissa(&eigenvalues(&a).unwrap()) + margin;
                    for i in 0..n {
                        a[(i, i)] -= shift;
                    }
                    (a, DMatrix::from_vec(n, p, e), DMatrix::from_vec(q, n, h))
                })
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]
        #[test]
        fn matches_grid_reference((a, e, h) in stable_system()) {
            let got = hinf_norm(&a, &e, &h).unwrap();
            let want = reference_norm(&a, &e, &h);
            prop_assert!((got.norm - want).abs() <= REFERENCE_TOL * want, "{got:?} vs reference {want}");
            // The reported peak is where the reported gain is attained.
            let at_peak = gain_at(&a, &e, &h, got.peak_radps).unwrap();
            prop_assert!((at_peak - got.norm).abs() <= 1e-14 * got.norm);
        }
    }
}
