//! Closed-loop pole regions: the wedge of the paper's constraint.
//!
//! A pole `λ` lies in `Wedge { zeta, rho }` when `Re λ ≤ ρ` (transient
//! margin) and `−Re λ / |λ| ≥ ζ` (damping). The paper uses ζ = 0.7, ρ = −1,
//! the region of MATLAB's `TuningGoal.Poles(1, 0.7, Inf)`.
//!
//! The DE constraint needs a continuous measure of how far outside a pole
//! set is. The violation of one pole is
//! `max(0, Re λ − ρ) + max(0, ζ − ζ(λ))·|λ|`, where `ζ(λ) = −Re λ/|λ|`
//! (`ζ(0) = 0`). Both terms are in units of 1/s: the first is the distance
//! to the margin line, the second the damping shortfall scaled by the pole's
//! magnitude, i.e. of the order of the distance to the damping line. The
//! total violation of a set is the sum over its poles; it is zero exactly
//! when every pole is inside, and grows continuously as poles leave.

use num_complex::Complex64;

/// The wedge `{λ : Re λ ≤ ρ, −Re λ/|λ| ≥ ζ}`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wedge {
    /// Minimum damping ratio ζ (dimensionless, 0..1).
    pub zeta: f64,
    /// Transient margin ρ: the largest allowed real part (1/s).
    pub rho: f64,
}

/// How a set of poles sits with respect to a [`Wedge`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RegionCheck {
    /// Every pole is inside (equivalently `violation == 0`).
    pub inside: bool,
    /// Total violation, see the module doc (1/s, ≥ 0).
    pub violation: f64,
    /// Smallest damping ratio over the poles (`ζ(λ) = −Re λ/|λ|`; 1 for none).
    pub min_damping: f64,
    /// Largest real part over the poles (1/s; `-inf` for none).
    pub max_real: f64,
}

impl Wedge {
    /// The paper's region: ζ = 0.7, ρ = −1.
    pub const PAPER: Wedge = Wedge {
        zeta: 0.7,
        rho: -1.0,
    };

    /// Checks a pole set against the wedge.
    pub fn check(&self, poles: &[Complex64]) -> RegionCheck {
        let mut violation = 0.0;
        let mut min_damping = 1.0f64;
        let mut max_real = f64::NEG_INFINITY;
        for p in poles {
            let damping = damping_ratio(*p);
            violation += (p.re - self.rho).max(0.0) + (self.zeta - damping).max(0.0) * p.norm();
            min_damping = min_damping.min(damping);
            max_real = max_real.max(p.re);
        }
        RegionCheck {
            inside: violation == 0.0,
            violation,
            min_damping,
            max_real,
        }
    }
}

/// `−Re λ / |λ|`, with 0 at the origin (a pole at 0 has no damping).
pub fn damping_ratio(p: Complex64) -> f64 {
    let mag = p.norm();
    if mag == 0.0 {
        0.0
    } else {
        -p.re / mag
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn c(re: f64, im: f64) -> Complex64 {
        Complex64::new(re, im)
    }

    #[test]
    fn paper_pole_sets() {
        // DEFC's closed-loop poles (paper, Section V / NOTES.md): all inside.
        let defc = [
            c(-627.0, 0.0),
            c(-155.0, 0.0),
            c(-13.6, 0.0),
            c(-26.8, 22.5),
            c(-26.8, -22.5),
        ];
        let r = Wedge::PAPER.check(&defc);
        assert!(r.inside && r.violation == 0.0, "{r:?}");
        assert!((r.min_damping - 26.8 / (26.8f64.powi(2) + 22.5f64.powi(2)).sqrt()).abs() < 1e-12);
        // LQR2's slow real pole at −0.45 breaks the margin by 0.55 1/s.
        let r = Wedge::PAPER.check(&[c(-0.45, 0.0), c(-20.0, 0.0)]);
        assert!(!r.inside);
        assert!((r.violation - 0.55).abs() < 1e-12);
        assert_eq!(r.max_real, -0.45);
    }

    #[test]
    fn damping_violation_is_continuous_and_zero_on_the_boundary() {
        // On the damping line (ζ = 0.7 exactly) and beyond it.
        let on = c(-7.0, (1.0f64 - 0.49).sqrt() * 10.0);
        assert!(Wedge::PAPER.check(&[on]).violation < 1e-12);
        let out = c(-5.0, 10.0);
        let v = Wedge::PAPER.check(&[out]).violation;
        let expected = (0.7 - 5.0 / 125f64.sqrt()) * 125f64.sqrt();
        assert!((v - expected).abs() < 1e-12);
        // A pole at the origin: margin 1 plus full damping shortfall × 0.
        assert_eq!(Wedge::PAPER.check(&[c(0.0, 0.0)]).violation, 1.0);
        let empty = Wedge::PAPER.check(&[]);
        assert!(empty.inside && empty.min_damping == 1.0);
    }
}
