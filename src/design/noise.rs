//! Noise awareness (issue 12 item 5): how strongly sensor noise drives the
//! servo command rate of a discrete design loop, and the bound a robust
//! design puts on it (`heli design --max-noise-rate`).
//!
//! # The measure
//!
//! The law feeds back measured states, `c_k = −K (S ξ_k + Σ w_k)`, where
//! `ξ` is the loop state of [`super::point`] (plant, servos, delay line),
//! `S` picks the fed-back states, `w_k` is a white standard-normal
//! sequence (one independent draw per state and frame, as the sensor model
//! [`crate::sim::runner::sensor`] makes it) and `Σ = diag(σ)` holds each
//! fed-back state's noise σ from that model's IMU-class base (a state the
//! model does not measure — the flapping `a1`, an integrator — has σ 0).
//! The noise enters the next loop state through the delay line (`−G K Σ`)
//! and the law's integrators (`J Σ`, [`DesignPoint::measured_into_state`]):
//!
//! ```text
//! ξ_{k+1} = A_cl ξ_k + B_w w_k,   B_w = (J − G K) Σ
//! ```
//!
//! The measure is the RMS of each command's rate `(c_k − c_{k−1}) / T`
//! (rad/s of servo command): with `P` the stationary covariance of `ξ`
//! (`A_cl P A_clᵀ − P + B_w B_wᵀ = 0`, [`crate::control::dlyap`]) and
//!
//! ```text
//! c_k − c_{k−1} = M ξ_{k−1} + N w_{k−1} − K Σ w_k,
//! M = −K S (A_cl − I),   N = K Σ − K S B_w,
//! ```
//!
//! the three terms are independent, so the rate's covariance is
//! `(M P Mᵀ + N Nᵀ + K Σ Σ Kᵀ) / T²` and each command's RMS is the root of
//! its diagonal entry: the H2 norm of the map from the normalized noise to
//! that command's rate. It is the quantity a chattering servo shows; the
//! direct term `K Σ` (white noise passed through the gain) dominates it for
//! any loop much slower than the frame rate, so it scales with the gain's
//! size on the noisy states.
//!
//! The sensor's bias and latency do not enter: a constant bias moves the
//! trim, not the rate, and 2.8 ms of latency delays the noise without
//! changing its power.
//!
//! # The bound in the design
//!
//! A constraint, not a cost term: `max_i rms_i ≤ X` at every point, with
//! the violation `Σ_points Σ_i max(0, rms_i − X)` (rad/s) judged like the
//! region's (the two are checked in turn: a candidate outside the region
//! carries its region violation and its noise is not computed — its loop
//! may not be stable, and the Lyapunov solve is skipped for it). A bound
//! keeps the design's objective (the smallest robustness) on its own
//! scale and states its promise in the sensor's units; a weighted cost
//! term would trade robustness against noise at a rate nobody chose.

use super::point::{DesignPoint, Timing};
use crate::control::{dlyap, ControlError};
use crate::model::Signal;
use crate::sim::runner::{SensorBase, SensorSpec};
use nalgebra::DMatrix;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum NoiseError {
    #[error(transparent)]
    Control(#[from] ControlError),
    #[error(
        "the noise measure needs a discrete design point (a frame rate): {model:?} is continuous"
    )]
    Continuous { model: String },
    #[error(
        "sensor noise of state `{state}` is in {sensor} units but the model's state is in {unit}"
    )]
    Unit {
        state: String,
        sensor: String,
        unit: String,
    },
    #[error("the noise σ are for {given} fed-back states; the design point {model:?} has {n_k}")]
    Shape {
        given: usize,
        n_k: usize,
        model: String,
    },
    #[error("--max-noise-rate {value} must be positive (rad/s RMS), or inf for no bound")]
    BadBound { value: f64 },
}

impl NoiseError {
    /// Whether the models or settings given are at fault (exit 2), not the
    /// numerics (exit 3).
    pub fn is_input(&self) -> bool {
        !matches!(self, NoiseError::Control(_))
    }
}

/// The measurement noise σ of each fed-back state, in the state's unit.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorNoise {
    sigma: Vec<f64>,
}

impl SensorNoise {
    /// The IMU-class sensor model's σ ([`SensorBase::Imu`], the realistic
    /// plant's) for the fed-back `states`; 0 for a state it does not measure.
    pub fn imu(states: &[Signal]) -> Result<Self, NoiseError> {
        let channels = SensorSpec::new(SensorBase::Imu, None).channels;
        let sigma = states
            .iter()
            .map(|s| match channels.iter().find(|c| c.state == s.name) {
                Some(c) => match c.std {
                    Some(q) => q.in_unit(s.unit).ok_or_else(|| NoiseError::Unit {
                        state: s.name.clone(),
                        sensor: format!("{:?}", q.dimension),
                        unit: s.unit.to_string(),
                    }),
                    None => Ok(0.0),
                },
                None => Ok(0.0),
            })
            .collect::<Result<_, _>>()?;
        Ok(SensorNoise { sigma })
    }

    /// σ per fed-back state (state units).
    pub fn sigma(&self) -> &[f64] {
        &self.sigma
    }
}

/// The RMS command rate per input (rad/s for commands in rad) that the
/// sensor `noise` drives through the closed loop `acl` of gain `k` at the
/// discrete `point` (module doc).
pub fn noise_rate_rms(
    point: &DesignPoint,
    acl: &DMatrix<f64>,
    k: &DMatrix<f64>,
    noise: &SensorNoise,
) -> Result<Vec<f64>, NoiseError> {
    let dt_s = match point.timing {
        Timing::Continuous => {
            return Err(NoiseError::Continuous {
                model: point.model_name.clone(),
            })
        }
        Timing::Discrete { .. } => point.timing.dt_s().unwrap_or(f64::NAN),
    };
    let (n_k, size) = (point.n_k(), point.size());
    if noise.sigma.len() != n_k || k.ncols() != n_k {
        return Err(NoiseError::Shape {
            given: noise.sigma.len(),
            n_k,
            model: point.model_name.clone(),
        });
    }
    let sigma = DMatrix::from_diagonal(&nalgebra::DVector::from_row_slice(&noise.sigma));
    let k_sigma = k * &sigma;
    let b_w = point.measured_into_state() * &sigma - point.input_matrix() * &k_sigma;
    let p = dlyap(acl, &(&b_w * b_w.transpose()))?;
    let mut ks = DMatrix::zeros(k.nrows(), size);
    ks.columns_mut(0, n_k).copy_from(k);
    let m = -(&ks * acl - &ks);
    let n = &k_sigma - &ks * &b_w;
    let cov = &m * p * m.transpose() + &n * n.transpose() + &k_sigma * k_sigma.transpose();
    Ok((0..k.nrows())
        .map(|i| cov[(i, i)].max(0.0).sqrt() / dt_s)
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::integral::{augment, Integral};
    use crate::model::LinearModel;
    use crate::sim::runner::sensor::standard_normal;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn root() -> std::path::PathBuf {
        std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
    }

    /// The preset's 10 mph model with `int_u`, the preset's point, and the
    /// shipped DE-robust gain (aircraft/xcell60/gains/de-robust-int-u.json).
    fn shipped() -> (LinearModel, DesignPoint, DMatrix<f64>) {
        let dir = root().join("aircraft/xcell60");
        let raw = LinearModel::load(dir.join("linear/jsbsim-realistic-10mph-servo.json")).unwrap();
        let model = augment(&raw, &Integral::u()).unwrap();
        let point = DesignPoint::new(&model, crate::design::preset::timing()).unwrap();
        let gains = crate::design::GainsFile::load(dir.join("gains/de-robust-int-u.json")).unwrap();
        (model, point, gains.gain().unwrap())
    }

    #[test]
    fn imu_sigma_come_from_the_sensor_model_in_state_units() {
        let (model, point, _) = shipped();
        let noise = SensorNoise::imu(&model.states[..point.n_k()]).unwrap();
        let deg = std::f64::consts::PI / 180.0;
        // u w q theta a1 int_u: the table of `sim::runner::sensor`.
        let want = [0.05, 0.05, 0.05 * deg, 0.1 * deg, 0.0, 0.0];
        for (got, want) in noise.sigma().iter().zip(want) {
            assert!((got - want).abs() <= 1e-15, "{:?}", noise.sigma());
        }
    }

    /// Statistical tolerance of the simulated estimate: with 400 000
    /// frames the RMS of a nearly white rate has a relative standard error
    /// of about 1/√(2·400 000) ≈ 0.11 %; 1.5 % is over ten of them.
    const SIMULATED_TOL: f64 = 0.015;

    /// The measure against a long simulation of the law on the ZOH plant
    /// with its delay line, noisy measurements and a forward-Euler `int_u`
    /// of the measured `u` (built step by step, not from the loop matrix).
    #[test]
    fn matches_a_simulated_noisy_loop() {
        let (model, point, k) = shipped();
        let n_k = point.n_k();
        let noise = SensorNoise::imu(&model.states[..n_k]).unwrap();
        let acl = point.closed_loop(&k).unwrap();
        let predicted = noise_rate_rms(&point, &acl, &k, &noise).unwrap();
        let dt_s = point.timing.dt_s().unwrap();
        // The plant without the integrator row: int_u is the law's.
        let int_row = model.states.iter().position(|s| s.name == "int_u").unwrap();
        let (ad, bd) = crate::control::zoh(&model.a, &model.b, dt_s).unwrap();
        let n = model.n();
        let mut x = nalgebra::DVector::<f64>::zeros(n);
        let mut pending = nalgebra::DVector::<f64>::zeros(model.m());
        let mut last: Option<nalgebra::DVector<f64>> = None;
        let mut int_u = 0.0;
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let (frames, warmup) = (400_000usize, 2_000usize);
        let mut sum_sq = vec![0.0; model.m()];
        for frame in 0..frames + warmup {
            let mut y = nalgebra::DVector::<f64>::zeros(n_k);
            for j in 0..n_k {
                let z = standard_normal(&mut rng);
                y[j] = x[j] + noise.sigma()[j] * z;
            }
            y[int_row] = int_u;
            let c = -&k * &y;
            int_u += dt_s * model.a[(int_row, 0)] * y[0];
            if let (Some(prev), true) = (&last, frame >= warmup) {
                for (s, (a, b)) in sum_sq.iter_mut().zip(c.iter().zip(prev.iter())) {
                    *s += ((a - b) / dt_s).powi(2);
                }
            }
            // One frame of delay: this frame's command reaches the plant next frame.
            x = &ad * &x + &bd * &pending;
            x[int_row] = 0.0;
            pending = c.clone();
            last = Some(c);
        }
        for (i, (s, want)) in sum_sq.iter().zip(&predicted).enumerate() {
            let simulated = (s / frames as f64).sqrt();
            assert!(
                (simulated - want).abs() <= SIMULATED_TOL * want,
                "input {i}: simulated {simulated:e} vs predicted {want:e} rad/s"
            );
        }
    }

    #[test]
    fn a_continuous_point_has_no_measure() {
        let model = crate::control::paper_data::paper_model();
        let point = DesignPoint::new(&model, Timing::Continuous).unwrap();
        let k = DMatrix::zeros(2, 5);
        let noise = SensorNoise::imu(&model.states).unwrap();
        let err = noise_rate_rms(&point, &model.a, &k, &noise).unwrap_err();
        assert!(err.is_input(), "{err}");
    }
}
