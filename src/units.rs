//! Units and quantities: the one grammar for a number with its unit, on the
//! command line and in every file.
//!
//! The paper mixes "10 mps" and "10 mph" for the same operating point, so a
//! bare number for a physical quantity is never accepted from outside: every
//! speed in a flag, a scenario or a sweep, and every unit of a model's state
//! or input, is read here, by [`PhysUnit::from_str`] (the one table of
//! spellings) and [`Quantity::parse`] (the one reader of "number unit").
//! Code converts to SI at the edge (`speed_mps`).
//!
//! Grammar: a decimal number, optional spaces, a unit: `10mph`, `10 mph`,
//! `-2.5 deg`. Units are case-insensitive (`MPH`, `Deg`) and have a few
//! aliases (`kts`, `knots`, `kph`, `fps`); `mps` is refused as ambiguous (the
//! paper uses it for both m/s and mph). Every error lists the units accepted
//! where it happened. A bare number is an error that gives an example with a
//! unit of the dimension expected.
//!
//! Why our own types rather than the `uom` crate: `uom` checks dimensions at
//! compile time, but ours arrive at run time (a model file says its state
//! `u` is in `ft/s`, a scenario offset for `u` may be written in mph and is
//! converted to whatever unit that model uses), so a run-time unit with its
//! dimension is needed either way; `uom` would add that on top, and it has
//! no reader for the spellings above. The conversions are twelve exact
//! constants.

use serde::{Deserialize, Deserializer, Serialize, Serializer};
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

/// Errors from reading a unit or a quantity; each message carries the text
/// and the units accepted there.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum UnitError {
    #[error("cannot read a quantity from {text:?}: expected a number and a unit, e.g. \"10 mph\" or \"2 deg\" (accepted units: {accepted})", accepted = PhysUnit::accepted())]
    Malformed { text: String },
    #[error("{text:?} has no unit: write it with one, e.g. \"{text} {example}\" ({expected} units: {accepted})", example = expected.example(), accepted = expected.accepted())]
    MissingUnit { text: String, expected: Dimension },
    #[error("unknown unit {unit:?} (accepted: {accepted})", accepted = PhysUnit::accepted())]
    Unknown { unit: String },
    #[error(
        "ambiguous unit \"mps\": the paper uses it for both m/s and mph; write \"m/s\" or \"mph\" (accepted: {accepted})",
        accepted = PhysUnit::accepted()
    )]
    AmbiguousMps,
    #[error("{text:?} is {found}, expected {expected} ({expected} units: {accepted})", accepted = expected.accepted())]
    WrongDimension {
        text: String,
        found: Dimension,
        expected: Dimension,
    },
    #[error("{text:?}: value is not finite")]
    NotFinite { text: String },
}

/// What a unit measures; conversion is allowed only within one dimension.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Dimension {
    Speed,
    AngularRate,
    Angle,
    Length,
    Dimensionless,
}

impl Dimension {
    /// The unit an error's example uses.
    fn example(self) -> PhysUnit {
        match self {
            Dimension::Speed => PhysUnit::MilesPerHour,
            Dimension::AngularRate => PhysUnit::DegreesPerSecond,
            Dimension::Angle => PhysUnit::Degrees,
            Dimension::Length => PhysUnit::Metres,
            Dimension::Dimensionless => PhysUnit::One,
        }
    }

    /// The canonical spellings of this dimension's units, for messages.
    pub fn accepted(self) -> String {
        PhysUnit::ALL
            .iter()
            .filter(|u| u.dimension() == self)
            .map(|u| u.symbol())
            .collect::<Vec<_>>()
            .join(", ")
    }
}

impl fmt::Display for Dimension {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Dimension::Speed => "speed",
            Dimension::AngularRate => "angular rate",
            Dimension::Angle => "angle",
            Dimension::Length => "length",
            Dimension::Dimensionless => "dimensionless",
        })
    }
}

/// A physical unit: of a model's state or input, a log field, a quantity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PhysUnit {
    MetresPerSecond,
    FeetPerSecond,
    MilesPerHour,
    Knots,
    KilometresPerHour,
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
    /// Every unit, in the order messages list them.
    pub const ALL: [PhysUnit; 12] = [
        PhysUnit::MetresPerSecond,
        PhysUnit::MilesPerHour,
        PhysUnit::Knots,
        PhysUnit::KilometresPerHour,
        PhysUnit::FeetPerSecond,
        PhysUnit::RadiansPerSecond,
        PhysUnit::DegreesPerSecond,
        PhysUnit::Radians,
        PhysUnit::Degrees,
        PhysUnit::Metres,
        PhysUnit::Feet,
        PhysUnit::One,
    ];

    /// The canonical spelling, as files and logs write it.
    pub fn symbol(self) -> &'static str {
        match self {
            PhysUnit::MetresPerSecond => "m/s",
            PhysUnit::FeetPerSecond => "ft/s",
            PhysUnit::MilesPerHour => "mph",
            PhysUnit::Knots => "kt",
            PhysUnit::KilometresPerHour => "km/h",
            PhysUnit::RadiansPerSecond => "rad/s",
            PhysUnit::DegreesPerSecond => "deg/s",
            PhysUnit::Radians => "rad",
            PhysUnit::Degrees => "deg",
            PhysUnit::Metres => "m",
            PhysUnit::Feet => "ft",
            PhysUnit::One => "1",
        }
    }

    /// Every canonical spelling, for messages.
    pub fn accepted() -> String {
        Self::ALL.map(|u| u.symbol()).join(", ")
    }

    /// What this unit measures.
    pub fn dimension(self) -> Dimension {
        si_factor(self).0
    }
}

/// The dimension of a physical unit and the factor that takes one of it to
/// the SI unit of that dimension (m/s, rad/s, rad, m, 1).
pub fn si_factor(unit: PhysUnit) -> (Dimension, f64) {
    let deg = std::f64::consts::PI / 180.0;
    match unit {
        PhysUnit::MetresPerSecond => (Dimension::Speed, 1.0),
        PhysUnit::FeetPerSecond => (Dimension::Speed, MPS_PER_FPS),
        PhysUnit::MilesPerHour => (Dimension::Speed, MPS_PER_MPH),
        PhysUnit::Knots => (Dimension::Speed, MPS_PER_KNOT),
        PhysUnit::KilometresPerHour => (Dimension::Speed, MPS_PER_KMH),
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

impl FromStr for PhysUnit {
    type Err = UnitError;
    /// The one table of unit spellings (module doc), case-insensitive.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Ok(match s.trim().to_ascii_lowercase().as_str() {
            "m/s" => PhysUnit::MetresPerSecond,
            "ft/s" | "fps" => PhysUnit::FeetPerSecond,
            "mph" | "mi/h" => PhysUnit::MilesPerHour,
            "kt" | "kts" | "kn" | "knot" | "knots" => PhysUnit::Knots,
            "km/h" | "kph" | "kmh" => PhysUnit::KilometresPerHour,
            "rad/s" => PhysUnit::RadiansPerSecond,
            "deg/s" => PhysUnit::DegreesPerSecond,
            "rad" => PhysUnit::Radians,
            "deg" => PhysUnit::Degrees,
            "m" => PhysUnit::Metres,
            "ft" => PhysUnit::Feet,
            "1" | "-" => PhysUnit::One,
            "mps" => return Err(UnitError::AmbiguousMps),
            _ => {
                return Err(UnitError::Unknown {
                    unit: s.trim().to_string(),
                })
            }
        })
    }
}

impl fmt::Display for PhysUnit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.symbol())
    }
}

impl Serialize for PhysUnit {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.symbol())
    }
}

impl<'de> Deserialize<'de> for PhysUnit {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = String::deserialize(d)?;
        text.parse().map_err(serde::de::Error::custom)
    }
}

/// A unit of speed: the [`PhysUnit`]s of [`Dimension::Speed`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SpeedUnit {
    MetresPerSecond,
    MilesPerHour,
    Knots,
    KilometresPerHour,
    FeetPerSecond,
}

impl SpeedUnit {
    /// This unit as a physical unit.
    pub fn unit(self) -> PhysUnit {
        match self {
            SpeedUnit::MetresPerSecond => PhysUnit::MetresPerSecond,
            SpeedUnit::MilesPerHour => PhysUnit::MilesPerHour,
            SpeedUnit::Knots => PhysUnit::Knots,
            SpeedUnit::KilometresPerHour => PhysUnit::KilometresPerHour,
            SpeedUnit::FeetPerSecond => PhysUnit::FeetPerSecond,
        }
    }

    /// Metres per second in one of this unit.
    pub fn to_mps_factor(self) -> f64 {
        si_factor(self.unit()).1
    }

    /// The canonical spelling, as written in files.
    pub fn symbol(self) -> &'static str {
        self.unit().symbol()
    }
}

impl TryFrom<PhysUnit> for SpeedUnit {
    type Error = PhysUnit;
    /// `Err` gives back a unit that is not a speed.
    fn try_from(u: PhysUnit) -> Result<Self, PhysUnit> {
        Ok(match u {
            PhysUnit::MetresPerSecond => SpeedUnit::MetresPerSecond,
            PhysUnit::MilesPerHour => SpeedUnit::MilesPerHour,
            PhysUnit::Knots => SpeedUnit::Knots,
            PhysUnit::KilometresPerHour => SpeedUnit::KilometresPerHour,
            PhysUnit::FeetPerSecond => SpeedUnit::FeetPerSecond,
            other => return Err(other),
        })
    }
}

impl FromStr for SpeedUnit {
    type Err = UnitError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let u: PhysUnit = s.parse()?;
        SpeedUnit::try_from(u).map_err(|u| UnitError::WrongDimension {
            text: s.trim().to_string(),
            found: u.dimension(),
            expected: Dimension::Speed,
        })
    }
}

impl fmt::Display for SpeedUnit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.symbol())
    }
}

impl Serialize for SpeedUnit {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.symbol())
    }
}

impl<'de> Deserialize<'de> for SpeedUnit {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = String::deserialize(d)?;
        text.parse().map_err(serde::de::Error::custom)
    }
}

/// `"-5 mph"` → (-5, `"mph"`), `"5"` → (5, `""`): the number and the unit's
/// text, which may be empty.
fn split(text: &str) -> Result<(f64, &str), UnitError> {
    let t = text.trim();
    let at = t
        .find(|c: char| !(c.is_ascii_digit() || matches!(c, '.' | '-' | '+' | 'e' | 'E')))
        .unwrap_or(t.len());
    let (num, unit) = t.split_at(at);
    let value: f64 = num.trim().parse().map_err(|_| UnitError::Malformed {
        text: text.to_string(),
    })?;
    if !value.is_finite() {
        return Err(UnitError::NotFinite {
            text: text.to_string(),
        });
    }
    Ok((value, unit.trim()))
}

/// A number and its unit as written (`"10 mph"`), of any dimension.
pub fn read_quantity(text: &str) -> Result<(f64, PhysUnit), UnitError> {
    // A bare number's example: the commonest quantity in a scenario.
    parse_with_unit(text, Dimension::Speed)
}

/// A number and its unit as written, a bare number's example in `expected`.
fn parse_with_unit(text: &str, expected: Dimension) -> Result<(f64, PhysUnit), UnitError> {
    let (value, unit) = split(text)?;
    if unit.is_empty() {
        return Err(UnitError::MissingUnit {
            text: text.trim().to_string(),
            expected,
        });
    }
    Ok((value, unit.parse()?))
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
            Err(UnitError::NotFinite {
                text: value.to_string(),
            })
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
    /// Reads "10 mph", "10mph", "4.5 m/s" (module doc).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let (value, unit) = parse_with_unit(s, Dimension::Speed)?;
        let unit = SpeedUnit::try_from(unit).map_err(|u| UnitError::WrongDimension {
            text: s.trim().to_string(),
            found: u.dimension(),
            expected: Dimension::Speed,
        })?;
        Ok(Speed { value, unit })
    }
}

/// Parses a comma-separated list of speeds: each item with its own unit
/// (`"10 mph"`), or a bare number in `bare_unit` (`--speeds 4,10,16 --unit mph`).
pub fn parse_speed_list(list: &str, bare_unit: SpeedUnit) -> Result<Vec<Speed>, UnitError> {
    list.split(',')
        .map(|item| match split(item)? {
            (v, "") => Speed::try_new(v, bare_unit),
            _ => item.parse(),
        })
        .collect()
}

/// A parsed quantity: its value in the SI unit of its dimension.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quantity {
    pub value_si: f64,
    pub dimension: Dimension,
}

impl Quantity {
    /// Reads `"<number> <unit>"` of any dimension (module doc).
    pub fn parse(text: &str) -> Result<Self, UnitError> {
        let (value, unit) = read_quantity(text)?;
        let (dimension, f) = si_factor(unit);
        Ok(Quantity {
            value_si: value * f,
            dimension,
        })
    }

    /// The value in `unit`, when `unit` measures this quantity's dimension.
    pub fn in_unit(&self, unit: PhysUnit) -> Option<f64> {
        let (dimension, f) = si_factor(unit);
        (dimension == self.dimension).then(|| self.value_si / f)
    }

    /// Reads `text` and expresses it in `target`, which must measure the same
    /// dimension.
    pub fn parse_in(text: &str, target: PhysUnit) -> Result<f64, UnitError> {
        let expected = target.dimension();
        let (value, unit) = parse_with_unit(text, expected)?;
        conversion_factor(unit, target)
            .map(|f| value * f)
            .ok_or_else(|| UnitError::WrongDimension {
                text: text.trim().to_string(),
                found: unit.dimension(),
                expected,
            })
    }
}

/// A quantity as a file writes it: text (`"10 mph"`), or a bare number kept
/// as its text, so that reading it says the unit is missing and gives an
/// example instead of a serde type error.
#[derive(Debug, Clone, PartialEq)]
pub struct QuantityText(pub String);

impl std::ops::Deref for QuantityText {
    type Target = str;
    fn deref(&self) -> &str {
        &self.0
    }
}

impl fmt::Display for QuantityText {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl<'de> Deserialize<'de> for QuantityText {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visitor;
        impl serde::de::Visitor<'_> for Visitor {
            type Value = QuantityText;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a quantity with its unit, e.g. \"10 mph\"")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<QuantityText, E> {
                Ok(QuantityText(v.to_string()))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<QuantityText, E> {
                Ok(QuantityText(v.to_string()))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<QuantityText, E> {
                Ok(QuantityText(v.to_string()))
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<QuantityText, E> {
                Ok(QuantityText(v.to_string()))
            }
        }
        d.deserialize_any(Visitor)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Unit factors are exact decimal constants; only rounding remains.
    const TOL: f64 = 1e-12;

    #[test]
    fn parses_speeds_with_units() {
        let s: Speed = "10 mph".parse().unwrap();
        // 10 mph = 4.4704 m/s exactly (international mile).
        assert!((s.mps() - 4.4704).abs() < TOL);
        let s: Speed = "4.5m/s".parse().unwrap();
        assert_eq!(s.mps(), 4.5);
        for spelling in ["10mph", "10 mph", "10 MPH", " 10  Mph "] {
            assert_eq!(
                spelling.parse::<Speed>().unwrap().unit,
                SpeedUnit::MilesPerHour
            );
        }
        for spelling in ["10 kt", "10 kts", "10 KNOTS"] {
            assert_eq!(spelling.parse::<Speed>().unwrap().unit, SpeedUnit::Knots);
        }
        assert_eq!("10 mps".parse::<Speed>(), Err(UnitError::AmbiguousMps));
        let e = "10 furlongs".parse::<Speed>().unwrap_err();
        assert!(matches!(e, UnitError::Unknown { .. }), "{e}");
        assert!(e.to_string().contains("km/h"), "{e}");
        let e = "10 deg".parse::<Speed>().unwrap_err();
        assert!(e.to_string().contains("m/s, mph, kt, km/h, ft/s"), "{e}");
        assert!("mph".parse::<Speed>().is_err());
        assert!("nan mph".parse::<Speed>().is_err());
        let e = "13".parse::<Speed>().unwrap_err();
        assert!(e.to_string().contains("e.g. \"13 mph\""), "{e}");
    }

    #[test]
    fn parses_speed_lists() {
        let v = parse_speed_list("4, 10,16", SpeedUnit::MilesPerHour).unwrap();
        assert_eq!(v.len(), 3);
        assert_eq!(v[2].value, 16.0);
        let v = parse_speed_list("10 mph,5 m/s", SpeedUnit::Knots).unwrap();
        assert_eq!(v[0].unit, SpeedUnit::MilesPerHour);
        assert_eq!(v[1].unit, SpeedUnit::MetresPerSecond);
        assert!(parse_speed_list("4,,16", SpeedUnit::MilesPerHour).is_err());
    }

    #[test]
    fn every_unit_reads_back_from_its_symbol() {
        for u in PhysUnit::ALL {
            assert_eq!(u.symbol().parse::<PhysUnit>(), Ok(u));
            assert_eq!(u.symbol().to_uppercase().parse::<PhysUnit>(), Ok(u));
        }
        assert!("m/s/s".parse::<PhysUnit>().is_err());
    }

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
        let e = Quantity::parse_in("5", PhysUnit::Radians).unwrap_err();
        assert!(matches!(e, UnitError::MissingUnit { .. }), "{e}");
        assert!(e.to_string().contains("e.g. \"5 deg\""), "{e}");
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
            Err(UnitError::Malformed { .. })
        ));
        assert!(matches!(
            Quantity::parse("1e999 m"),
            Err(UnitError::NotFinite { .. })
        ));
    }
}
