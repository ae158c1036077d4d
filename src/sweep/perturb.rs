//! Plant parameter perturbations of a sweep case: the axes `plant.<name>`.
//!
//! - `plant.mass_scale`: the aircraft's mass times this (> 0);
//! - `plant.iyy_scale`: its pitch moment of inertia times this (> 0);
//! - `plant.cg_x_m`: its centre of gravity moved forward by this, m;
//! - `plant.servo_lag_scale`: every servo's time constant times this (> 0);
//! - `plant.rotor_rpm_scale`: the main rotor's speed times this (> 0).
//!
//! They reach the JSBSim host at reset. Values are bare numbers (the name
//! carries the unit).

use serde::Serialize;
use thiserror::Error;

/// The perturbation names, as written after `plant.`.
pub const FIELDS: [&str; 5] = [
    "mass_scale",
    "iyy_scale",
    "cg_x_m",
    "servo_lag_scale",
    "rotor_rpm_scale",
];

/// Why a perturbation value is refused.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum PerturbError {
    #[error("`plant.{field}` = {value}: expected a bare number")]
    NotNumber { field: String, value: String },
    #[error("`plant.{field}` = {value}: a scale must be positive and finite")]
    Scale { field: String, value: f64 },
    #[error("`plant.{field}` = {value}: not finite")]
    NotFinite { field: String, value: f64 },
}

/// One case's plant perturbation; [`PlantPerturbation::NOMINAL`] changes nothing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PlantPerturbation {
    pub mass_scale: f64,
    pub iyy_scale: f64,
    pub cg_x_m: f64,
    pub servo_lag_scale: f64,
    pub rotor_rpm_scale: f64,
}

impl PlantPerturbation {
    pub const NOMINAL: PlantPerturbation = PlantPerturbation {
        mass_scale: 1.0,
        iyy_scale: 1.0,
        cg_x_m: 0.0,
        servo_lag_scale: 1.0,
        rotor_rpm_scale: 1.0,
    };

    /// Whether `path` names a perturbation (`plant.<one of FIELDS>`).
    pub fn is_perturbation(path: &str) -> bool {
        path.strip_prefix("plant.")
            .is_some_and(|name| FIELDS.contains(&name))
    }

    pub fn is_nominal(&self) -> bool {
        *self == Self::NOMINAL
    }

    /// Sets the perturbation `path` (`plant.<name>`) to `value`.
    pub fn set(&mut self, path: &str, value: &toml::Value) -> Result<(), PerturbError> {
        let field = path.strip_prefix("plant.").unwrap_or(path).to_string();
        let v = match value {
            toml::Value::Float(f) => *f,
            toml::Value::Integer(i) => *i as f64,
            other => {
                return Err(PerturbError::NotNumber {
                    field,
                    value: other.to_string(),
                })
            }
        };
        let slot = match field.as_str() {
            "mass_scale" => &mut self.mass_scale,
            "iyy_scale" => &mut self.iyy_scale,
            "servo_lag_scale" => &mut self.servo_lag_scale,
            "rotor_rpm_scale" => &mut self.rotor_rpm_scale,
            "cg_x_m" => {
                if !v.is_finite() {
                    return Err(PerturbError::NotFinite { field, value: v });
                }
                self.cg_x_m = v;
                return Ok(());
            }
            _ => {
                return Err(PerturbError::NotNumber {
                    field,
                    value: value.to_string(),
                })
            }
        };
        if !(v.is_finite() && v > 0.0) {
            return Err(PerturbError::Scale { field, value: v });
        }
        *slot = v;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sets_fields_and_refuses_bad_scales() {
        assert!(PlantPerturbation::is_perturbation("plant.mass_scale"));
        assert!(!PlantPerturbation::is_perturbation("plant.kind"));
        let mut p = PlantPerturbation::NOMINAL;
        assert!(p.is_nominal());
        p.set("plant.mass_scale", &toml::Value::Float(1.1)).unwrap();
        p.set("plant.cg_x_m", &toml::Value::Float(-0.01)).unwrap();
        assert_eq!((p.mass_scale, p.cg_x_m), (1.1, -0.01));
        assert!(!p.is_nominal());
        assert!(p.set("plant.iyy_scale", &toml::Value::Float(0.0)).is_err());
        assert!(p
            .set("plant.rotor_rpm_scale", &toml::Value::String("1 m".into()))
            .is_err());
    }
}
