//! Measurement noise: what the law sees is the true state plus white
//! Gaussian noise per state field (Box–Muller on a seeded ChaCha8, so a run
//! is reproducible).

use super::lockstep::RunError;
use super::setup::bind;
use crate::sim::quantity::Quantity;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Measurement noise: white Gaussian, standard deviation per state.
#[derive(Debug, Clone, PartialEq)]
pub struct NoiseSpec {
    pub seed: u64,
    pub std: Vec<(String, Quantity)>,
}

/// Gaussian measurement noise per state field (Box–Muller on ChaCha8).
pub(super) struct Noise {
    rng: ChaCha8Rng,
    std: Vec<(usize, f64)>,
}

impl Noise {
    pub(super) fn new(spec: &NoiseSpec, fields: &[String]) -> Result<Self, RunError> {
        let std = spec
            .std
            .iter()
            .map(|(name, q)| bind("noise state", name, q, fields))
            .collect::<Result<_, _>>()?;
        Ok(Noise {
            rng: ChaCha8Rng::seed_from_u64(spec.seed),
            std,
        })
    }

    /// Adds one draw of the noise to `state`.
    pub(super) fn apply(&mut self, state: &mut [f64]) {
        for &(i, s) in &self.std {
            // 1 − U ∈ (0, 1], so the log is finite.
            let u1: f64 = 1.0 - self.rng.random::<f64>();
            let u2: f64 = self.rng.random::<f64>();
            let z = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
            state[i] += s * z;
        }
    }
}
