//! Quantities written as text with their unit (`"5 mph"`, `"0 rad/s"`,
//! `"2 deg"`), as scenario files carry them, and conversion between units of
//! the same dimension.
//!
//! A scenario offset for the state `u` (unit `m/s`) may be written in mph,
//! a doublet on `delta_lon` (unit `rad`) in degrees; this module turns the
//! text into a value in the target signal's unit, and refuses a bare number
//! or a unit of the wrong dimension (`"5 deg"` for a velocity) instead of
//! guessing.

use crate::units::{PhysUnit, SpeedUnit, UnitError};
use std::fmt;
use thiserror::Error;

/// Errors from reading or converting a quantity.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum QuantityError {
    #[error("cannot read a quantity from {0:?}: expected a number and a unit, e.g. \"5 mph\" or \"0 rad/s\"")]
    Malformed(String),
    #[error("{0:?}: a bare number has no unit; write it with one, e.g. \"{0} m/s\"")]
    MissingUnit(String),
    #[error("{text:?}: {source}")]
    Unit { text: String, source: UnitError },
    #[error("{text:?} measures {found}, expected {expected} (unit {target})")]
    WrongDimension {
        text: String,
        found: Dimension,
        expected: Dimension,
        target: PhysUnit,
    },
    #[error("{0:?}: value is not finite")]
    NotFinite(String),
}

/// What a unit measures; conversion is allowed only within one dimension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dimension {
    Speed,
    AngularRate,
    Angle,
    Length,
    Dimensionless,
}

impl fmt::Display for Dimension {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Dimension::Speed => "speed",
            Dimension::AngularRate => "angular rate",
            Dimension::Angle => "angle",
            Dimension::Length => "length",
            Dimension::Dimensionless => "dimensionless number",
        })
    }
}

/// The dimension of a physical unit and the factor that takes one of it to
/// the SI unit of that dimension (m/s, rad/s, rad, m, 1).
pub fn si_factor(unit: PhysUnit) -> (Dimension, f64) {
    use crate::units::MPS_PER_FPS;
    let deg = std::f64::consts::PI / 180.0;
    match unit {
        PhysUnit::MetresPerSecond => (Dimension::Speed, 1.0),
        PhysUnit::FeetPerSecond => (Dimension::Speed, MPS_PER_FPS),
        PhysUnit::RadiansPerSecond => (Dimension::AngularRate, 1.0),
        PhysUnit::DegreesPerSecond => (Dimension::AngularRate, deg),
        PhysUnit::Radians => (Dimension::Angle, 1.0),
        PhysUnit::Degrees => (Dimension::Angle, deg),
        PhysUnit::Metres => (Dimension::Length, 1.0),
        PhysUnit::Feet => (Dimension::Length, MPS_PER_FPS),
        PhysUnit::One => (Dimension::Dimensionless, 1.0),
    }
}

/// The factor `f` with `value_in_to = f * value_in_from`, or `None` when the
/// two units measure different things.
pub fn conversion_factor(from: PhysUnit, to: PhysUnit) -> Option<f64> {
    let (d_from, f_from) = si_factor(from);
    let (d_to, f_to) = si_factor(to);
    (d_from == d_to).then(|| f_from / f_to)
}

/// A parsed quantity: its value in the SI unit of its dimension.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quantity {
    pub value_si: f64,
    pub dimension: Dimension,
}

impl Quantity {
    /// Reads `"<number> <unit>"`. Units are [`PhysUnit`]'s spellings plus the
    /// speed units of [`SpeedUnit`] (`mph`, `kt`, `km/h`; `mps` is refused as
    /// ambiguous).
    pub fn parse(text: &str) -> Result<Self, QuantityError> {
        let t = text.trim();
        let split = t
            .find(|c: char| !(c.is_ascii_digit() || matches!(c, '.' | '-' | '+' | 'e' | 'E')))
            .unwrap_or(t.len());
        let (num, unit) = t.split_at(split);
        let value: f64 = num
            .trim()
            .parse()
            .map_err(|_| QuantityError::Malformed(text.to_string()))?;
        if !value.is_finite() {
            return Err(QuantityError::NotFinite(text.to_string()));
        }
        let unit = unit.trim();
        if unit.is_empty() {
            return Err(QuantityError::MissingUnit(text.to_string()));
        }
        if let Ok(u) = unit.parse::<PhysUnit>() {
            let (dimension, f) = si_factor(u);
            return Ok(Quantity {
                value_si: value * f,
                dimension,
            });
        }
        match unit.parse::<SpeedUnit>() {
            Ok(s) => Ok(Quantity {
                value_si: value * s.to_mps_factor(),
                dimension: Dimension::Speed,
            }),
            // A speed-unit error is the better message only for "mps"; for
            // anything else name the full list of physical units.
            Err(UnitError::AmbiguousMps) => Err(QuantityError::Unit {
                text: text.to_string(),
                source: UnitError::AmbiguousMps,
            }),
            Err(_) => Err(QuantityError::Unit {
                text: text.to_string(),
                source: UnitError::UnknownUnit(unit.to_string()),
            }),
        }
    }

    /// The value in `unit`, when `unit` measures this quantity's dimension.
    pub fn in_unit(&self, unit: PhysUnit) -> Option<f64> {
        let (dimension, f) = si_factor(unit);
        (dimension == self.dimension).then(|| self.value_si / f)
    }

    /// Reads `text` and expresses it in `target`, which must measure the same
    /// dimension.
    pub fn parse_in(text: &str, target: PhysUnit) -> Result<f64, QuantityError> {
        let q = Self::parse(text)?;
        q.in_unit(target)
            .ok_or_else(|| QuantityError::WrongDimension {
                text: text.to_string(),
                found: q.dimension,
                expected: si_factor(target).0,
                target,
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Unit factors are exact decimal constants; only rounding remains.
    const TOL: f64 = 1e-12;

    #[test]
    fn converts_within_a_dimension() {
        // 5 mph = 2.2352 m/s exactly (international mile).
        let v = Quantity::parse_in("5 mph", PhysUnit::MetresPerSecond).unwrap();
        assert!((v - 2.2352).abs() < TOL);
        let v = Quantity::parse_in("180 deg", PhysUnit::Radians).unwrap();
        assert!((v - std::f64::consts::PI).abs() < TOL);
        let v = Quantity::parse_in("1 m/s", PhysUnit::FeetPerSecond).unwrap();
        assert!((v - 1.0 / 0.3048).abs() < TOL);
        assert_eq!(
            Quantity::parse_in("0 rad/s", PhysUnit::RadiansPerSecond),
            Ok(0.0)
        );
        assert_eq!(conversion_factor(PhysUnit::Degrees, PhysUnit::Metres), None);
    }

    #[test]
    fn refuses_bare_numbers_wrong_dimensions_and_unknown_units() {
        assert!(matches!(
            Quantity::parse_in("5", PhysUnit::MetresPerSecond),
            Err(QuantityError::MissingUnit(_))
        ));
        let e = Quantity::parse_in("5 deg", PhysUnit::MetresPerSecond).unwrap_err();
        assert!(
            e.to_string().contains("angle") && e.to_string().contains("speed"),
            "{e}"
        );
        assert!(Quantity::parse("5 furlong")
            .unwrap_err()
            .to_string()
            .contains("furlong"));
        assert!(Quantity::parse("5 mps")
            .unwrap_err()
            .to_string()
            .contains("ambiguous"));
        assert!(matches!(
            Quantity::parse("mph"),
            Err(QuantityError::Malformed(_))
        ));
        assert!(matches!(
            Quantity::parse("1e999 m"),
            Err(QuantityError::NotFinite(_))
        ));
    }
}
