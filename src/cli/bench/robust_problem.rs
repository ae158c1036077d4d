//! The problem file of the robust preset's scipy twin
//! (`scripts/bench/scipy_robust_de.py`): what `heli bench design --robust`
//! hands the script so that scipy solves the very problem heli's DE-robust
//! solves, from the same numbers.
//!
//! Format `heli-robust-problem-1` (JSON; matrices as arrays of rows):
//!
//! - `points`: per design point (`design::point`) its `name`, frame time
//!   `dt_s`, fed-back states `n_k`, the loop's `a0` and `g` (`A_cl = A₀ −
//!   G K S`), the perturbation channel `e`, `h` (`E_d`, `H_d`), the noise
//!   entry `j` (`DesignPoint::measured_into_state`) and the IMU-class
//!   `sigma` of each fed-back state (`design::noise`);
//! - `wedge` (`zeta`, `rho`, `omega_max_radps`) and `deadbeat_radius`
//!   (`control::region`), `region_rank` (`design::robust`), the gain
//!   `bound` and `max_noise_rate_radps`;
//! - `de`: `np`, `f`, `cr`, `generations`, `seed`.
//!
//! A change to any of this bumps [`FORMAT`] here and in the script.

use crate::control::region::DEADBEAT_RADIUS;
use crate::design::noise::SensorNoise;
use crate::design::point::DesignPoint;
use crate::design::robust::REGION_RANK;
use crate::design::{DeDesign, DesignError};
use nalgebra::DMatrix;
use serde_json::{json, Value};

/// The format tag the script checks.
pub const FORMAT: &str = "heli-robust-problem-1";

fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    m.row_iter().map(|r| r.iter().copied().collect()).collect()
}

/// The problem file of a robust DE design on `points` with `settings`
/// (discrete points, with the noise bound of `settings`).
pub fn problem_file(points: &[DesignPoint], settings: &DeDesign) -> Result<Value, DesignError> {
    let mut out = Vec::with_capacity(points.len());
    for point in points {
        let noise = SensorNoise::imu(point.fed_back_states())?;
        let (e, h) = point.perturbation();
        out.push(json!({
            "name": point.model_name,
            "dt_s": point.timing.dt_s(),
            "n_k": point.n_k(),
            "a0": rows(point.open_loop_matrix()),
            "g": rows(point.input_matrix()),
            "e": rows(e),
            "h": rows(h),
            "j": rows(point.measured_into_state()),
            "sigma": noise.sigma(),
        }));
    }
    Ok(json!({
        "format": FORMAT,
        "points": out,
        "wedge": {
            "zeta": settings.wedge.zeta,
            "rho": settings.wedge.rho,
            "omega_max_radps": settings.wedge.omega_max_radps,
        },
        "deadbeat_radius": DEADBEAT_RADIUS,
        "region_rank": REGION_RANK,
        "bound": settings.bound,
        "max_noise_rate_radps": settings.max_noise_rate_radps,
        "de": {
            "np": settings.np,
            "f": settings.f,
            "cr": settings.cr,
            "generations": settings.generations,
            "seed": settings.seed,
        },
    }))
}
