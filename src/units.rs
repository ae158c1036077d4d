//! Quantities whose unit travels with the value.
//!
//! The paper mixes "10 mps" and "10 mph" for the same operating point, so a
//! bare number for a speed is never accepted from outside: every speed in a
//! file, a flag or a scenario carries its unit, and code converts to SI at the
//! edge (`speed_mps`). Physical-unit strings for model states and inputs are
//! checked here too, so that a typo in a model file is an error, not a silent
//! factor of 0.3048.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;
use thiserror::Error;

/// Metres per second in one mile per hour (exact: 1609.344 m / 3600 s).
pub const MPS_PER_MPH: f64 = 0.44704;
/// Metres per second in one knot (exact: 1852 m / 3600 s).
pub const MPS_PER_KNOT: f64 = 1852.0 / 3600.0;
/// Metres per second in one foot per second (exact).
pub const MPS_PER_FPS: f64 = 0.3048;
/// Metres per second in one km/h.
pub const MPS_PER_KMH: f64 = 1.0 / 3.6;

/// Errors from parsing a unit or a quantity with a unit.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum UnitError {
    #[error("unknown speed unit {0:?} (use one of: m/s, mph, kt, km/h, ft/s)")]
    UnknownSpeedUnit(String),
    #[error(
        "ambiguous speed unit \"mps\": the paper uses it for both m/s and mph; write \"m/s\" or \"mph\""
    )]
    AmbiguousMps,
    #[error("cannot read a speed from {0:?}: expected a number and a unit, e.g. \"10 mph\"")]
    BadSpeed(String),
    #[error("speed {0} is not finite")]
    NotFinite(f64),
    #[error("unknown physical unit {0:?} (known: {known})", known = PhysUnit::KNOWN.join(", "))]
    UnknownUnit(String),
}

/// A unit of speed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum SpeedUnit {
    #[serde(rename = "m/s")]
    MetresPerSecond,
    #[serde(rename = "mph")]
    MilesPerHour,
    #[serde(rename = "kt")]
    Knots,
    #[serde(rename = "km/h")]
    KilometresPerHour,
    #[serde(rename = "ft/s")]
    FeetPerSecond,
}

impl SpeedUnit {
    /// Metres per second in one of this unit.
    pub fn to_mps_factor(self) -> f64 {
        match self {
            SpeedUnit::MetresPerSecond => 1.0,
            SpeedUnit::MilesPerHour => MPS_PER_MPH,
            SpeedUnit::Knots => MPS_PER_KNOT,
            SpeedUnit::KilometresPerHour => MPS_PER_KMH,
            SpeedUnit::FeetPerSecond => MPS_PER_FPS,
        }
    }

    /// The canonical spelling, as written in files.
    pub fn symbol(self) -> &'static str {
        match self {
            SpeedUnit::MetresPerSecond => "m/s",
            SpeedUnit::MilesPerHour => "mph",
            SpeedUnit::Knots => "kt",
            SpeedUnit::KilometresPerHour => "km/h",
            SpeedUnit::FeetPerSecond => "ft/s",
        }
    }
}

impl FromStr for SpeedUnit {
    type Err = UnitError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim() {
            "m/s" => Ok(SpeedUnit::MetresPerSecond),
            "mph" => Ok(SpeedUnit::MilesPerHour),
            "kt" | "kn" | "knots" => Ok(SpeedUnit::Knots),
            "km/h" | "kph" => Ok(SpeedUnit::KilometresPerHour),
            "ft/s" | "fps" => Ok(SpeedUnit::FeetPerSecond),
            "mps" => Err(UnitError::AmbiguousMps),
            other => Err(UnitError::UnknownSpeedUnit(other.to_string())),
        }
    }
}

impl fmt::Display for SpeedUnit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.symbol())
    }
}

/// A speed with its unit, as the user wrote it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Speed {
    pub value: f64,
    pub unit: SpeedUnit,
}

impl Speed {
    /// A speed; `Err` when `value` is NaN or infinite.
    pub fn try_new(value: f64, unit: SpeedUnit) -> Result<Self, UnitError> {
        if value.is_finite() {
            Ok(Speed { value, unit })
        } else {
            Err(UnitError::NotFinite(value))
        }
    }

    /// The speed in metres per second.
    pub fn mps(&self) -> f64 {
        self.value * self.unit.to_mps_factor()
    }
}

impl fmt::Display for Speed {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} {}", self.value, self.unit)
    }
}

impl FromStr for Speed {
    type Err = UnitError;
    /// Reads "10 mph", "10mph", "4.5 m/s".
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let t = s.trim();
        let split = t
            .find(|c: char| !(c.is_ascii_digit() || matches!(c, '.' | '-' | '+' | 'e' | 'E')))
            .ok_or_else(|| UnitError::BadSpeed(s.to_string()))?;
        let (num, unit) = t.split_at(split);
        let value: f64 = num
            .trim()
            .parse()
            .map_err(|_| UnitError::BadSpeed(s.to_string()))?;
        Speed::try_new(value, unit.trim().parse()?)
    }
}

/// Parses a comma-separated list of bare numbers sharing one unit
/// (`--speeds 4,10,16 --unit mph`).
pub fn parse_speed_list(list: &str, unit: SpeedUnit) -> Result<Vec<Speed>, UnitError> {
    list.split(',')
        .map(|item| {
            let v: f64 = item
                .trim()
                .parse()
                .map_err(|_| UnitError::BadSpeed(item.to_string()))?;
            Speed::try_new(v, unit)
        })
        .collect()
}

/// The physical units a model state or input may carry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PhysUnit {
    MetresPerSecond,
    FeetPerSecond,
    RadiansPerSecond,
    DegreesPerSecond,
    Radians,
    Degrees,
    Metres,
    Feet,
    /// Dimensionless (normalized stick, ratio).
    One,
}

impl PhysUnit {
    /// Every accepted spelling, for error messages and docs.
    pub const KNOWN: &'static [&'static str] = &[
        "m/s", "ft/s", "rad/s", "deg/s", "rad", "deg", "m", "ft", "1",
    ];

    pub fn symbol(self) -> &'static str {
        match self {
            PhysUnit::MetresPerSecond => "m/s",
            PhysUnit::FeetPerSecond => "ft/s",
            PhysUnit::RadiansPerSecond => "rad/s",
            PhysUnit::DegreesPerSecond => "deg/s",
            PhysUnit::Radians => "rad",
            PhysUnit::Degrees => "deg",
            PhysUnit::Metres => "m",
            PhysUnit::Feet => "ft",
            PhysUnit::One => "1",
        }
    }

    /// Converts a speed to this unit, when this unit is a speed.
    pub fn from_speed(self, speed: Speed) -> Option<f64> {
        match self {
            PhysUnit::MetresPerSecond => Some(speed.mps()),
            PhysUnit::FeetPerSecond => Some(speed.mps() / MPS_PER_FPS),
            _ => None,
        }
    }
}

impl FromStr for PhysUnit {
    type Err = UnitError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Ok(match s.trim() {
            "m/s" => PhysUnit::MetresPerSecond,
            "ft/s" => PhysUnit::FeetPerSecond,
            "rad/s" => PhysUnit::RadiansPerSecond,
            "deg/s" => PhysUnit::DegreesPerSecond,
            "rad" => PhysUnit::Radians,
            "deg" => PhysUnit::Degrees,
            "m" => PhysUnit::Metres,
            "ft" => PhysUnit::Feet,
            "1" | "-" => PhysUnit::One,
            other => return Err(UnitError::UnknownUnit(other.to_string())),
        })
    }
}

impl fmt::Display for PhysUnit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.symbol())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_speeds_with_units() {
        let s: Speed = "10 mph".parse().unwrap();
        // 10 mph = 4.4704 m/s exactly (international mile).
        assert!((s.mps() - 4.4704).abs() < 1e-12);
        let s: Speed = "4.5m/s".parse().unwrap();
        assert_eq!(s.mps(), 4.5);
        assert_eq!("10 mps".parse::<Speed>(), Err(UnitError::AmbiguousMps));
        assert!(matches!(
            "10 furlongs".parse::<Speed>(),
            Err(UnitError::UnknownSpeedUnit(_))
        ));
        assert!("mph".parse::<Speed>().is_err());
        assert!("nan mph".parse::<Speed>().is_err());
    }

    #[test]
    fn parses_speed_lists() {
        let v = parse_speed_list("4, 10,16", SpeedUnit::MilesPerHour).unwrap();
        assert_eq!(v.len(), 3);
        assert_eq!(v[2].value, 16.0);
        assert!(parse_speed_list("4,,16", SpeedUnit::MilesPerHour).is_err());
    }

    #[test]
    fn physical_units_round_trip() {
        for s in PhysUnit::KNOWN {
            let u: PhysUnit = s.parse().unwrap();
            assert_eq!(u.symbol(), *s);
        }
        assert!("m/s/s".parse::<PhysUnit>().is_err());
    }
}
