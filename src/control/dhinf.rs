//! The discrete-time H∞ norm of `G(z) = H (zI − A)⁻¹ E` over the unit
//! circle and the discrete complex stability radius
//! `r_d(A, E, H) = 1 / sup_θ σ_max(G(e^{jθ}))`: the smallest complex `Δ`
//! for which `A + E Δ H` has an eigenvalue on or outside the unit circle
//! (Hinrichsen & Pritchard, "Stability radii of linear systems", Systems &
//! Control Letters 7, 1986, §4, the discrete case).
//!
//! Method: the bilinear map `z = (1 + s)/(1 − s)` takes the unit circle to
//! the imaginary axis (`θ = 2 atan ω`), so the norm over the circle is the
//! continuous H∞ norm of
//! `G(s) = C (sI − A_c)⁻¹ B + D` with `M = (I + A)⁻¹`, `A_c = M (A − I)`,
//! `B = M E`, `C = 2 H M`, `D = −H M E`, Hurwitz exactly when `A` is Schur.
//! (Derivation: `(zI − A)⁻¹ = (1 − s)(sI − A_c)⁻¹ M` and
//! `(1 − s)(sI − A_c)⁻¹ = (I − A_c)(sI − A_c)⁻¹ − I` with `I − A_c = 2M`.)
//! That system has a feedthrough, so the level set uses the Hamiltonian of
//! Bruinsma & Steinbuch, "A fast algorithm to compute the H∞-norm of a
//! transfer function matrix", Systems & Control Letters 14, 1990, eq. (4):
//! for `γ > σ_max(D)`, with `R = DᵀD − γ²I`, `S = DDᵀ − γ²I`,
//! `[[A_c − B R⁻¹DᵀC, −γ B R⁻¹Bᵀ], [γ CᵀS⁻¹C, −A_cᵀ + CᵀD R⁻¹Bᵀ]]`
//! has `jω` as an eigenvalue exactly when `γ` is a singular value of
//! `G(jω)`. As in [`super::hinf`], the Hamiltonian only locates
//! frequencies: every returned value is a gain evaluated on the circle, at
//! `σ_max(G(e^{jθ})) = |1 − jω| σ_max(H (jωI − A_c)⁻¹ M E)`, so it is a
//! lower bound within `2·HINF_REL_TOL` of the norm (within [`D_MARGIN`]
//! when the norm is that close to the gain at `z = −1`).
//!
//! Conventions as in [`super::hinf`]: `A` not Schur gives
//! [`ControlError::NotSchur`] for the norm and radius 0; `G ≡ 0` gives norm
//! 0 and radius `+inf`.

use super::error::{check_finite, check_shape, ControlError};
use super::gain::FrequencyGain;
use super::hinf::{HINF_MAX_STEPS, HINF_REL_TOL};
use super::hqr::{eigenvalues_in_place, Balancing};
use nalgebra::DMatrix;
use num_complex::Complex64;

/// `|Re λ| ≤ AXIS_TOL · ρ(Ham)` counts a Hamiltonian eigenvalue as on the
/// imaginary axis (the reasoning of `hinf`'s tolerance of the same name: a
/// spurious candidate only costs a gain evaluation).
const AXIS_TOL: f64 = 1e-8;

/// The level set never tests a level below `σ_max(D)·(1 + D_MARGIN)`: at
/// `γ → σ_max(D)` the matrix `R` of the Hamiltonian becomes singular and
/// its eigenvalues lose the accuracy the axis test needs (at 1e-12 above,
/// the test missed a peak 0.15 % above `σ_max(D)`). So a norm within
/// `D_MARGIN` relative of `σ_max(D)`, the gain at `z = −1`, may be returned
/// as low as that gain: the returned value is then within `D_MARGIN`
/// (instead of `2·HINF_REL_TOL`) of the norm.
pub const D_MARGIN: f64 = 1e-7;

/// How far below `1/radius` [`DiscreteHinfWorkspace::loaded_radius_proven_above`]
/// tests its level: a peak that rises above `1/radius` crosses that level
/// by at least this relative margin, so its crossings are a split pair of
/// imaginary eigenvalues ~`√(2·margin)` apart in relative frequency, far
/// from the `√ε ≈ 1e-8` by which rounding can push a tangent pair off the
/// axis. The level set's own levels need no such margin: a missed
/// crossing there only ends it early within its tolerance.
pub const PROOF_MARGIN: f64 = 1e-6;

/// The discrete H∞ norm and where it is attained.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiscreteHinfNorm {
    /// `max_θ σ_max(G(e^{jθ}))` (≥ 0).
    pub norm: f64,
    /// A frequency θ ∈ [0, π] (rad/sample) at which the gain equals `norm`.
    pub peak_rad: f64,
}

/// How [`DiscreteHinfWorkspace::loaded_norm_until`] ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NormSearch {
    /// The search completed: the norm.
    Norm(DiscreteHinfNorm),
    /// Abandoned: a gain on the circle above the threshold (a lower bound
    /// on the norm the search would have returned).
    Above(f64),
}

/// How [`DiscreteHinfWorkspace::loaded_stability_radius_above`] ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RadiusSearch {
    /// The search completed: the radius.
    Radius(f64),
    /// Abandoned: an upper bound on the radius, below the floor.
    Below(f64),
}

/// The bilinear image of `(A, E, H)`, loaded for gains and Hamiltonians.
#[derive(Debug, Clone)]
struct Bilinear {
    n: usize,
    ac: DMatrix<f64>,
    b: DMatrix<f64>,
    c: DMatrix<f64>,
    d: DMatrix<f64>,
    /// `σ_max(D)`, the gain at `z = −1`.
    d_gain: f64,
    gain: FrequencyGain,
}

impl Bilinear {
    /// `σ_max(G(e^{jθ}))` at `θ = 2 atan ω`; `ω = ∞` is `z = −1`.
    fn gain(&mut self, w: f64) -> f64 {
        if w.is_infinite() {
            self.d_gain
        } else {
            (1.0 + w * w).sqrt() * self.gain.gain(w)
        }
    }

    /// Sorted `ω ≥ 0` where `level` is a singular value of `G(jω)`.
    fn crossings(&self, level: f64) -> Result<Vec<f64>, ControlError> {
        let (n, p, q) = (self.n, self.b.ncols(), self.c.nrows());
        let g2 = level * level;
        let r = self.d.transpose() * &self.d - DMatrix::identity(p, p) * g2;
        let s = &self.d * self.d.transpose() - DMatrix::identity(q, q) * g2;
        let singular = || ControlError::CheckFailed {
            what: "discrete H∞ level set",
            quantity: "level below σ_max(D)",
            value: level,
            tolerance: self.d_gain,
        };
        let r_inv = r.try_inverse().ok_or_else(singular)?;
        let s_inv = s.try_inverse().ok_or_else(singular)?;
        let br = &self.b * &r_inv;
        let h11 = &self.ac - &br * self.d.transpose() * &self.c;
        let h12 = &br * self.b.transpose() * (-level);
        let h21 = self.c.transpose() * &s_inv * &self.c * level;
        let h22 = -self.ac.transpose() + self.c.transpose() * &self.d * br.transpose();
        let m = 2 * n;
        let mut ham = vec![0.0; m * m];
        for i in 0..n {
            for j in 0..n {
                ham[i * m + j] = h11[(i, j)];
                ham[i * m + n + j] = h12[(i, j)];
                ham[(n + i) * m + j] = h21[(i, j)];
                ham[(n + i) * m + n + j] = h22[(i, j)];
            }
        }
        let mut eigs = vec![Complex64::new(0.0, 0.0); m];
        eigenvalues_in_place(&mut ham, m, &mut eigs, Balancing::Off)?;
        let radius = eigs.iter().map(|z| z.norm()).fold(0.0, f64::max);
        let mut freqs: Vec<f64> = eigs
            .iter()
            .filter(|z| z.im >= 0.0 && z.re.abs() <= AXIS_TOL * radius)
            .map(|z| z.im)
            .collect();
        freqs.sort_by(f64::total_cmp);
        Ok(freqs)
    }
}

/// `σ_max` of a real matrix (0 for an empty one; `+inf`, which no level
/// can pass, if the capped symmetric eigensolver does not converge).
fn sigma_max(m: &DMatrix<f64>) -> f64 {
    if m.is_empty() {
        return 0.0;
    }
    let gram = if m.nrows() <= m.ncols() {
        m * m.transpose()
    } else {
        m.transpose() * m
    };
    let cap = super::eig::schur_cap(gram.nrows());
    nalgebra::linalg::SymmetricEigen::try_new(gram, f64::EPSILON, cap)
        .map_or(f64::INFINITY, |eig| eig.eigenvalues.max().max(0.0).sqrt())
}

/// One `(A, E, H)` loaded for the discrete norm and for gains on the unit
/// circle before it: the design search bounds a trial's norm from below by
/// the gains at `z = ±1` ([`DiscreteHinfWorkspace::start_gain`]) and skips
/// the level set when that bound already proves the trial loses.
#[derive(Debug, Clone)]
pub struct DiscreteHinfWorkspace {
    a: DMatrix<f64>,
    /// The bilinear image, or why it does not exist (`I + A` singular, or
    /// an image the gain cannot load); reported by the norm after the Schur
    /// test, as a norm computed in one go would.
    sys: Result<Bilinear, ControlError>,
    /// The start frequencies of the level set tried so far (its buffer).
    starts: Vec<f64>,
}

impl Default for DiscreteHinfWorkspace {
    fn default() -> Self {
        DiscreteHinfWorkspace {
            a: DMatrix::zeros(0, 0),
            sys: Err(ControlError::NotSchur {
                spectral_radius: f64::NAN,
            }),
            starts: Vec::new(),
        }
    }
}

impl DiscreteHinfWorkspace {
    pub fn new() -> Self {
        Self::default()
    }

    /// Checks `A` (n×n), `E` (n×p), `H` (q×n), all finite, and loads them.
    pub fn load(
        &mut self,
        a: &DMatrix<f64>,
        e: &DMatrix<f64>,
        h: &DMatrix<f64>,
    ) -> Result<(), ControlError> {
        let n = a.nrows();
        check_shape("A", a, n, n)?;
        check_shape("E", e, n, e.ncols())?;
        check_shape("H", h, h.nrows(), n)?;
        check_finite("A", a)?;
        check_finite("E", e)?;
        check_finite("H", h)?;
        self.a.clone_from(a);
        // The gain's buffers are kept across loads (a design search loads
        // thousands of loops of one size).
        let unloaded = Err(ControlError::NotSchur {
            spectral_radius: f64::NAN,
        });
        let gain = match std::mem::replace(&mut self.sys, unloaded) {
            Ok(old) => old.gain,
            Err(_) => FrequencyGain::new(),
        };
        self.sys = bilinear(a, e, h, gain);
        Ok(())
    }

    /// `σ_max(G(e^{jθ}))` of the loaded system at `θ = 2 atan ω` (`ω = ∞`
    /// is `z = −1`): a lower bound on its norm; 0, the trivial bound, when
    /// the bilinear image does not exist (then `A` is not Schur).
    pub fn gain(&mut self, w: f64) -> f64 {
        match &mut self.sys {
            Ok(sys) => sys.gain(w),
            Err(_) => 0.0,
        }
    }

    /// The larger of the gains at `z = 1` and `z = −1`: two of the starts
    /// of [`DiscreteHinfWorkspace::loaded_norm`], computed the same way, so
    /// its norm is never below this (not even by rounding).
    pub fn start_gain(&mut self) -> f64 {
        self.gain(0.0).max(self.gain(f64::INFINITY))
    }

    /// [`discrete_hinf_norm`] of the loaded system.
    pub fn loaded_norm(&mut self) -> Result<DiscreteHinfNorm, ControlError> {
        match self.loaded_norm_until(f64::INFINITY)? {
            NormSearch::Norm(norm) => Ok(norm),
            // No gain exceeds +inf: the search always completes.
            NormSearch::Above(gain) => Err(ControlError::CheckFailed {
                what: "discrete H∞ norm",
                quantity: "gain above +inf",
                value: gain,
                tolerance: f64::INFINITY,
            }),
        }
    }

    /// [`DiscreteHinfWorkspace::loaded_norm`], abandoned as soon as the
    /// best gain found exceeds `stop_above`: the design search only needs
    /// to know that the norm is that large. The search is the same up to
    /// that point, so a completed one returns the very norm `loaded_norm`
    /// does, and an abandoned one a gain it would never have returned less
    /// than.
    pub fn loaded_norm_until(&mut self, stop_above: f64) -> Result<NormSearch, ControlError> {
        let n = self.a.nrows();
        let poles = super::eigenvalues(&self.a)?;
        let spectral_radius = poles.iter().map(|z| z.norm()).fold(0.0, f64::max);
        if spectral_radius >= 1.0 {
            return Err(ControlError::NotSchur { spectral_radius });
        }
        let sys = self.sys.as_mut().map_err(|e| e.clone())?;
        // Start from z = 1, z = −1 and the frequency of every pole, each
        // once (the two poles of a complex pair share theirs): the starts
        // only set the first level, since the level set converges from any
        // level (a level above the norm has no crossings, and both ends of
        // the circle are starts, so a peak at either is never missed).
        // 2n + 1 more starts evenly spaced in θ, tried before, changed no
        // design: `heli design --robust --seed S --json`, S = 1…10, gave
        // the same gains and r_d to the last bit without them, and dropping
        // them and the repeated frequencies took its design search from
        // 12.15 G to 9.24 G instructions (callgrind, `--threads 1`).
        let mut best = (0.0f64, 0.0f64);
        let starts = [0.0, f64::INFINITY]
            .into_iter()
            .chain(poles.iter().map(|z| (0.5 * z.im.atan2(z.re).abs()).tan()));
        self.starts.clear();
        for w in starts {
            if self.starts.contains(&w) {
                continue;
            }
            self.starts.push(w);
            let g = sys.gain(w);
            if g > best.0 {
                best = (g, w);
                if g > stop_above {
                    return Ok(NormSearch::Above(g));
                }
            }
        }
        if best.0 == 0.0 {
            // As in `hinf`: a nonzero G vanishes at fewer than n frequencies.
            for i in 0..=n {
                let w = 10f64.powf(2.0 * i as f64 / n.max(1) as f64 - 1.0);
                let g = sys.gain(w);
                if g > best.0 {
                    best = (g, w);
                }
            }
            if best.0 == 0.0 {
                return Ok(NormSearch::Norm(DiscreteHinfNorm {
                    norm: 0.0,
                    peak_rad: 0.0,
                }));
            }
        }
        let floor = sys.d_gain * (1.0 + D_MARGIN);
        for _ in 0..HINF_MAX_STEPS {
            let level = (best.0 * (1.0 + 2.0 * HINF_REL_TOL)).max(floor);
            let freqs = sys.crossings(level)?;
            let mut improved = false;
            for pair in freqs.windows(2) {
                let w = 0.5 * (pair[0] + pair[1]);
                let g = sys.gain(w);
                if g > best.0 {
                    improved |= g > level;
                    best = (g, w);
                }
            }
            if best.0 > stop_above {
                return Ok(NormSearch::Above(best.0));
            }
            if !improved {
                return Ok(NormSearch::Norm(DiscreteHinfNorm {
                    norm: best.0,
                    peak_rad: 2.0 * best.1.atan(),
                }));
            }
        }
        Err(ControlError::NoConvergence {
            what: "discrete H∞ level-set iteration",
            iterations: HINF_MAX_STEPS,
            size: n,
        })
    }

    /// Whether the loaded system's stability radius is proven above
    /// `radius` (finite and > 0) by one Hamiltonian instead of a level set:
    /// `A` is Schur (`pole_radius`, its spectral radius, comes from the
    /// caller's own poles and must be below 1), and at the level
    /// `γ = (1 − PROOF_MARGIN)/radius` the gains at `z = ±1` are below `γ`
    /// and `γ` is a singular value of `G` at no frequency, so by
    /// continuity every gain on the circle is below `γ`. Then
    /// [`DiscreteHinfWorkspace::loaded_stability_radius`], one over a gain
    /// evaluated on the circle, is above `radius` by the margin, far more
    /// than its rounding. `false` proves nothing: a crossing, a level the
    /// level set would not test (too close to the gain at `z = −1`), a
    /// non-Schur `A` or a failed Hamiltonian.
    pub fn loaded_radius_proven_above(&mut self, radius: f64, pole_radius: f64) -> bool {
        let Ok(sys) = &mut self.sys else {
            return false;
        };
        let level = (1.0 - PROOF_MARGIN) / radius;
        let testable = level.is_finite() && level > sys.d_gain * (1.0 + D_MARGIN);
        testable
            && pole_radius < 1.0
            && sys.gain(0.0) < level
            && sys.crossings(level).is_ok_and(|freqs| freqs.is_empty())
    }

    /// [`discrete_stability_radius`] of the loaded system.
    pub fn loaded_stability_radius(&mut self) -> Result<f64, ControlError> {
        match self.loaded_stability_radius_above(0.0)? {
            RadiusSearch::Radius(r) => Ok(r),
            // Nothing is below 0: the search always completes.
            RadiusSearch::Below(r) => Err(ControlError::CheckFailed {
                what: "discrete stability radius",
                quantity: "radius below 0",
                value: r,
                tolerance: 0.0,
            }),
        }
    }

    /// [`DiscreteHinfWorkspace::loaded_stability_radius`], abandoned once
    /// the radius is proven below `floor` (`floor ≤ 0`: never): the radius
    /// side of [`DiscreteHinfWorkspace::loaded_norm_until`].
    pub fn loaded_stability_radius_above(
        &mut self,
        floor: f64,
    ) -> Result<RadiusSearch, ControlError> {
        let stop_above = if floor > 0.0 {
            1.0 / floor
        } else {
            f64::INFINITY
        };
        match self.loaded_norm_until(stop_above) {
            Ok(NormSearch::Norm(DiscreteHinfNorm { norm: 0.0, .. })) => {
                Ok(RadiusSearch::Radius(f64::INFINITY))
            }
            Ok(NormSearch::Norm(DiscreteHinfNorm { norm, .. })) => {
                Ok(RadiusSearch::Radius(1.0 / norm))
            }
            Ok(NormSearch::Above(gain)) => Ok(RadiusSearch::Below(1.0 / gain)),
            Err(ControlError::NotSchur { .. }) => Ok(RadiusSearch::Radius(0.0)),
            Err(other) => Err(other),
        }
    }
}

/// The bilinear image of checked `(A, E, H)` (module doc).
fn bilinear(
    a: &DMatrix<f64>,
    e: &DMatrix<f64>,
    h: &DMatrix<f64>,
    gain: FrequencyGain,
) -> Result<Bilinear, ControlError> {
    let n = a.nrows();
    let eye = DMatrix::<f64>::identity(n, n);
    // For a Schur A, −1 is no eigenvalue and I + A is invertible.
    let mm = (&eye + a).try_inverse().ok_or(ControlError::NotSchur {
        spectral_radius: 1.0,
    })?;
    let ac = &mm * (a - &eye);
    let b = &mm * e;
    let d = -(h * &b);
    let mut sys = Bilinear {
        n,
        c: h * &mm * 2.0,
        d_gain: sigma_max(&d),
        d,
        gain,
        ac,
        b,
    };
    sys.gain.load(&sys.ac, &sys.b, h)?;
    Ok(sys)
}

/// `‖H (zI − A)⁻¹ E‖∞` over the unit circle; `A` n×n Schur, `E` n×p, `H` q×n.
pub fn discrete_hinf_norm(
    a: &DMatrix<f64>,
    e: &DMatrix<f64>,
    h: &DMatrix<f64>,
) -> Result<DiscreteHinfNorm, ControlError> {
    let mut workspace = DiscreteHinfWorkspace::new();
    workspace.load(a, e, h)?;
    workspace.loaded_norm()
}

/// Discrete complex stability radius `1 / ‖H (zI − A)⁻¹ E‖∞`: 0 when `A`
/// is not Schur, `+inf` when the transfer function is identically zero.
pub fn discrete_stability_radius(
    a: &DMatrix<f64>,
    e: &DMatrix<f64>,
    h: &DMatrix<f64>,
) -> Result<f64, ControlError> {
    let mut workspace = DiscreteHinfWorkspace::new();
    workspace.load(a, e, h)?;
    workspace.loaded_stability_radius()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The grid reference: `σ_max(H (e^{jθ}I − A)⁻¹ E)` straight from a
    /// complex solve and SVD, nothing shared with the level set.
    fn grid_gain(a: &DMatrix<f64>, e: &DMatrix<f64>, h: &DMatrix<f64>, theta: f64) -> f64 {
        let n = a.nrows();
        let z = Complex64::from_polar(1.0, theta);
        let m = DMatrix::<Complex64>::from_fn(n, n, |i, j| {
            let d = if i == j { z } else { Complex64::new(0.0, 0.0) };
            d - a[(i, j)]
        });
        let ec = e.map(|v| Complex64::new(v, 0.0));
        let hc = h.map(|v| Complex64::new(v, 0.0));
        let x = m.lu().solve(&ec).expect("Schur A: e^{jθ} is no eigenvalue");
        let g = hc * x;
        g.singular_values().max()
    }

    /// A dense grid misses a sharp peak by at most its curvature over half
    /// a step; 20,001 points on [0, π] keep that below this for the
    /// moderately damped random systems drawn here.
    const GRID_TOL: f64 = 1e-3;

    /// Random Schur matrix: a random matrix scaled to spectral radius `rho`.
    fn schur(n: usize, seed: &[f64], rho: f64) -> DMatrix<f64> {
        let m = DMatrix::from_fn(n, n, |i, j| seed[i * 6 + j]);
        let r = super::super::eigenvalues(&m)
            .unwrap()
            .iter()
            .map(|z| z.norm())
            .fold(0.0, f64::max);
        if r == 0.0 {
            m
        } else {
            m * (rho / r)
        }
    }

    /// A random Schur `A` (n×n, spectral radius `rho`) with `E` (n×p) and
    /// `H` (q×n), from 72 seeds in [−1, 1] (n ≤ 6, p, q ≤ 3).
    fn random_system(
        n: usize,
        p: usize,
        q: usize,
        seed: &[f64],
        rho: f64,
    ) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
        let a = schur(n, seed, rho);
        let e = DMatrix::from_fn(n, p, |i, j| seed[36 + i * 3 + j]);
        let h = DMatrix::from_fn(q, n, |i, j| seed[54 + i * 3 + j]);
        (a, e, h)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(48))]
        /// The level set agrees with a 20,001-point grid on [0, π]: never
        /// below it by more than D_MARGIN (the grid is a lower bound) and
        /// within GRID_TOL above.
        #[test]
        fn matches_a_frequency_grid(
            n in 1usize..6, p in 1usize..4, q in 1usize..4,
            seed in proptest::collection::vec(-1.0f64..1.0, 36 + 36),
            rho in 0.1f64..0.95,
        ) {
            let (a, e, h) = random_system(n, p, q, &seed, rho);
            let norm = discrete_hinf_norm(&a, &e, &h).unwrap();
            let grid = (0..=20_000)
                .map(|k| grid_gain(&a, &e, &h, std::f64::consts::PI * k as f64 / 20_000.0))
                .fold(0.0, f64::max);
            prop_assert!(norm.norm >= grid * (1.0 - D_MARGIN), "level set {} below grid {grid}", norm.norm);
            prop_assert!(norm.norm <= grid * (1.0 + GRID_TOL) + 1e-12, "level set {} vs grid {grid}", norm.norm);
            // The peak frequency really carries the norm.
            let at_peak = grid_gain(&a, &e, &h, norm.peak_rad);
            prop_assert!((at_peak - norm.norm).abs() <= 1e-9 * (1.0 + norm.norm));
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// The one-Hamiltonian proof agrees with the level set: it never
        /// proves a radius the full search does not exceed, it never
        /// proves one at or above the radius, and it does prove one a
        /// tenth below (no vacuous `false`).
        #[test]
        fn the_proof_agrees_with_the_full_search(
            n in 1usize..7, p in 1usize..4, q in 1usize..4,
            seed in proptest::collection::vec(-1.0f64..1.0, 36 + 36),
            rho in 0.1f64..0.95,
            fraction in 0.5f64..1.5,
        ) {
            let (a, e, h) = random_system(n, p, q, &seed, rho);
            let mut w = DiscreteHinfWorkspace::new();
            w.load(&a, &e, &h).unwrap();
            let radius = w.loaded_stability_radius().unwrap();
            prop_assume!(radius.is_finite());
            let claim = radius * fraction;
            if w.loaded_radius_proven_above(claim, rho) {
                prop_assert!(radius > claim, "proved {claim} above radius {radius}");
            }
            prop_assert!(!w.loaded_radius_proven_above(radius, rho));
            let tenth_below = 0.9 * radius;
            // A level within D_MARGIN of the gain at z = −1 is not tested.
            let testable = (1.0 - PROOF_MARGIN) / tenth_below > w.gain(f64::INFINITY) * (1.0 + D_MARGIN);
            prop_assert!(!testable || w.loaded_radius_proven_above(tenth_below, rho));
            prop_assert!(!w.loaded_radius_proven_above(tenth_below, 1.0), "a non-Schur A proves nothing");
        }
    }

    #[test]
    fn scalar_reference_and_conventions() {
        // G(z) = 1/(z − a): peak 1/(1 − |a|) at z = sign(a).
        for a in [0.5, -0.8, 0.0] {
            let m = DMatrix::from_element(1, 1, a);
            let eye = DMatrix::identity(1, 1);
            let norm = discrete_hinf_norm(&m, &eye, &eye).unwrap().norm;
            let exact = 1.0 / (1.0 - f64::abs(a));
            assert!(
                (norm - exact).abs() < 1e-12 * exact,
                "a = {a}: {norm} vs {exact}"
            );
        }
        let unstable = DMatrix::from_element(1, 1, 1.2);
        let eye = DMatrix::identity(1, 1);
        assert_eq!(discrete_stability_radius(&unstable, &eye, &eye), Ok(0.0));
        let zero = DMatrix::zeros(1, 1);
        assert_eq!(
            discrete_stability_radius(&DMatrix::from_element(1, 1, 0.3), &zero, &eye),
            Ok(f64::INFINITY)
        );
    }

    #[test]
    fn approaches_the_continuous_radius_as_the_step_shrinks() {
        // A = e^{A_c T}, E_d = ∫₀ᵀ e^{A_c s} ds ≈ T·I: r_d → r_c as T → 0.
        let ac = DMatrix::from_row_slice(2, 2, &[-1.0, 2.0, -3.0, -0.5]);
        let eye = DMatrix::identity(2, 2);
        let rc = super::super::stability_radius(&ac, &eye, &eye).unwrap();
        let dt = 1e-4;
        let (ad, gamma) = crate::control::zoh(&ac, &eye, dt).unwrap();
        let rd = discrete_stability_radius(&ad, &gamma, &eye).unwrap();
        assert!((rd - rc).abs() < 1e-3 * rc, "r_d {rd} vs r_c {rc}");
    }
}
