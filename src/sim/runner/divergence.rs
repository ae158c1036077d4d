//! When a run counts as diverged: a non-finite state, an attitude or the
//! airspeed beyond the limits. Checked on the true state every frame.

use super::record::StopReason;
use crate::sim::fields::link;
use crate::units::PhysUnit;

/// When the run counts as diverged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DivergenceLimits {
    pub max_attitude_rad: f64,
    pub max_speed_mps: f64,
}

/// The divergence check on the true state.
pub(super) struct Divergence {
    attitude: Vec<(usize, f64)>,
    limits: DivergenceLimits,
}

impl Divergence {
    pub(super) fn new(limits: DivergenceLimits, fields: &[String]) -> Self {
        let attitude = ["theta", "phi"]
            .iter()
            .filter_map(|n| link("state", n, PhysUnit::Radians, fields).ok())
            .map(|l| (l.field, l.to_model))
            .collect();
        Divergence { attitude, limits }
    }

    /// Why the run diverged at `state`, or `None`.
    pub(super) fn check(
        &self,
        state: &[f64],
        fields: &[String],
        airspeed_mps: Option<f64>,
    ) -> Option<StopReason> {
        if let Some(i) = state.iter().position(|v| !v.is_finite()) {
            return Some(StopReason::NonFinite {
                field: fields[i].clone(),
            });
        }
        for &(i, to_rad) in &self.attitude {
            let value_rad = state[i] * to_rad;
            if value_rad.abs() > self.limits.max_attitude_rad {
                return Some(StopReason::Attitude {
                    field: fields[i].clone(),
                    value_rad,
                    limit_rad: self.limits.max_attitude_rad,
                });
            }
        }
        match airspeed_mps {
            Some(v) if v > self.limits.max_speed_mps => Some(StopReason::Speed {
                airspeed_mps: v,
                limit_mps: self.limits.max_speed_mps,
            }),
            _ => None,
        }
    }
}
