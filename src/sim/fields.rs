//! Plant field names and the one place where model signals are mapped to
//! them.
//!
//! A plant (the JSBSim host over the link, or [`LinearPlantSim`] here)
//! exposes its state and command values as named fields whose name ends in
//! its unit: `u_mps`, `q_radps`, `theta_rad`, `delta_lon_rad`. A linear
//! model names its signals without the unit (`u` with unit `m/s`). The
//! model signal `name` with unit `U` maps to the plant field
//! `<name>_<suffix>` for any suffix of the same dimension as `U`, and the
//! value is converted between the two units.
//!
//! Signs: the map never flips a sign. The JSBSim linearization is taken
//! about the host's own command fields (`delta_lon_rad` is the FGRotor
//! `longitudinal-ctrl-rad` command), so a positive model input is a
//! positive host command by construction; a model whose inputs follow
//! another sign convention must say so in its own `B` matrix.
//!
//! [`LinearPlantSim`]: crate::sim::runner::plant::LinearPlantSim

use crate::model::Signal;
use crate::units::conversion_factor;
use crate::units::PhysUnit;
use thiserror::Error;

/// Errors from mapping model signals onto plant fields.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum FieldError {
    #[error("model {kind} `{name}` ({unit}) has no plant field (looked for `{name}_<unit>` among: {available})")]
    Missing {
        kind: &'static str,
        name: String,
        unit: PhysUnit,
        available: String,
    },
    #[error("model {kind} `{name}` ({unit}) matches several plant fields: {matches}")]
    Ambiguous {
        kind: &'static str,
        name: String,
        unit: PhysUnit,
        matches: String,
    },
}

/// Field-name suffixes and the units they stand for.
const SUFFIXES: &[(&str, PhysUnit)] = &[
    ("mps", PhysUnit::MetresPerSecond),
    ("fps", PhysUnit::FeetPerSecond),
    ("mph", PhysUnit::MilesPerHour),
    ("kt", PhysUnit::Knots),
    ("kmph", PhysUnit::KilometresPerHour),
    ("radps", PhysUnit::RadiansPerSecond),
    ("degps", PhysUnit::DegreesPerSecond),
    ("rad", PhysUnit::Radians),
    ("deg", PhysUnit::Degrees),
    ("m", PhysUnit::Metres),
    ("ft", PhysUnit::Feet),
    ("nd", PhysUnit::One),
];

/// The plant field name for a signal `name` in `unit` (`u`, m/s → `u_mps`).
pub fn field_name(name: &str, unit: PhysUnit) -> String {
    let suffix = SUFFIXES
        .iter()
        .find(|(_, u)| *u == unit)
        .map(|(s, _)| *s)
        .expect("every PhysUnit has a suffix");
    format!("{name}_{suffix}")
}

/// Splits a field name into its signal name and unit, when it ends in a
/// known unit suffix.
pub fn parse_field(field: &str) -> Option<(&str, PhysUnit)> {
    let (name, suffix) = field.rsplit_once('_')?;
    SUFFIXES
        .iter()
        .find(|(s, _)| *s == suffix)
        .map(|(_, u)| (name, *u))
}

/// Suffixes of plant fields that no model signal takes (a model's units are
/// [`PhysUnit`]s), with the unit symbol a log states for them.
const LOG_ONLY_SUFFIXES: &[(&str, &str)] = &[("rpm", "rpm"), ("w", "W")];

/// The unit symbol a field name's suffix stands for (`q_radps` → `rad/s`,
/// `power_w` → `W`); `None` when the name ends in no known suffix.
pub fn field_unit_symbol(field: &str) -> Option<&'static str> {
    if let Some((_, unit)) = parse_field(field) {
        return Some(unit.symbol());
    }
    let (_, suffix) = field.rsplit_once('_')?;
    LOG_ONLY_SUFFIXES
        .iter()
        .find(|(s, _)| *s == suffix)
        .map(|(_, symbol)| *symbol)
}

/// One model signal's place among the plant fields.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FieldLink {
    /// Index into the plant's field list.
    pub field: usize,
    /// `model_value = field_value * to_model`.
    pub to_model: f64,
}

/// Maps model signals to plant fields: one [`FieldLink`] per model signal,
/// in model order.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldMap {
    pub links: Vec<FieldLink>,
}

impl FieldMap {
    /// Finds every model signal among `fields`. `kind` ("state" or "input")
    /// only words the error.
    pub fn new(
        kind: &'static str,
        signals: &[Signal],
        fields: &[String],
    ) -> Result<Self, FieldError> {
        let links = signals
            .iter()
            .map(|s| link(kind, &s.name, s.unit, fields))
            .collect::<Result<_, _>>()?;
        Ok(FieldMap { links })
    }

    /// The model vector read from plant field values.
    pub fn to_model(&self, field_values: &[f64]) -> Vec<f64> {
        self.links
            .iter()
            .map(|l| field_values[l.field] * l.to_model)
            .collect()
    }

    /// Writes model values into their plant fields (others untouched).
    pub fn write_fields(&self, model_values: &[f64], field_values: &mut [f64]) {
        for (l, v) in self.links.iter().zip(model_values) {
            field_values[l.field] = v / l.to_model;
        }
    }
}

/// Finds the single field for `name` in `unit` and its conversion factor.
pub fn link(
    kind: &'static str,
    name: &str,
    unit: PhysUnit,
    fields: &[String],
) -> Result<FieldLink, FieldError> {
    let matches: Vec<FieldLink> = fields
        .iter()
        .enumerate()
        .filter_map(|(i, f)| {
            let (base, field_unit) = parse_field(f)?;
            if base != name {
                return None;
            }
            conversion_factor(field_unit, unit).map(|to_model| FieldLink { field: i, to_model })
        })
        .collect();
    match matches.as_slice() {
        [one] => Ok(*one),
        [] => Err(FieldError::Missing {
            kind,
            name: name.to_string(),
            unit,
            available: fields.join(", "),
        }),
        many => Err(FieldError::Ambiguous {
            kind,
            name: name.to_string(),
            unit,
            matches: many
                .iter()
                .map(|l| fields[l.field].as_str())
                .collect::<Vec<_>>()
                .join(", "),
        }),
    }
}

/// Field names that carry the measured airspeed directly, in preference
/// order.
const AIRSPEED_FIELDS: &[&str] = &["vt_mps", "airspeed_mps"];

/// How the schedule variable (measured airspeed, m/s) is read from plant
/// fields: an airspeed field when the plant has one, otherwise the magnitude
/// of the body velocities `u`, `v`, `w` present (in still air the same
/// thing; in a gust the plant's own airspeed field is the right one).
#[derive(Debug, Clone, PartialEq)]
pub enum AirspeedSource {
    Field(usize),
    BodyVelocity(Vec<FieldLink>),
}

impl AirspeedSource {
    /// Picks the source from the plant's state fields; `None` when the plant
    /// has neither an airspeed field nor any body velocity.
    pub fn find(fields: &[String]) -> Option<Self> {
        if let Some(i) = AIRSPEED_FIELDS
            .iter()
            .find_map(|name| fields.iter().position(|f| f == name))
        {
            return Some(AirspeedSource::Field(i));
        }
        let velocities: Vec<FieldLink> = ["u", "v", "w"]
            .iter()
            .filter_map(|n| link("state", n, PhysUnit::MetresPerSecond, fields).ok())
            .collect();
        (!velocities.is_empty()).then_some(AirspeedSource::BodyVelocity(velocities))
    }

    /// The measured airspeed in m/s.
    pub fn airspeed_mps(&self, field_values: &[f64]) -> f64 {
        match self {
            AirspeedSource::Field(i) => field_values[*i],
            AirspeedSource::BodyVelocity(links) => links
                .iter()
                .map(|l| (field_values[l.field] * l.to_model).powi(2))
                .sum::<f64>()
                .sqrt(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::sig;
    use crate::units::MPS_PER_FPS;

    fn names(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn maps_by_name_and_converts_units() {
        let fields = names(&["u_fps", "q_radps", "theta_deg", "a1_rad"]);
        let map = FieldMap::new(
            "state",
            &[sig("theta", "rad"), sig("u", "m/s"), sig("q", "rad/s")],
            &fields,
        )
        .unwrap();
        let x = map.to_model(&[10.0, 0.5, 180.0, 0.0]);
        // 10 ft/s = 3.048 m/s exactly; 180 deg = π rad.
        assert!((x[0] - std::f64::consts::PI).abs() < 1e-12);
        assert!((x[1] - 10.0 * MPS_PER_FPS).abs() < 1e-12);
        assert_eq!(x[2], 0.5);
        let mut back = vec![0.0; 4];
        map.write_fields(&x, &mut back);
        assert!((back[0] - 10.0).abs() < 1e-12 && (back[2] - 180.0).abs() < 1e-9);
    }

    #[test]
    fn missing_or_wrong_dimension_fields_are_named() {
        let fields = names(&["u_mps", "theta_rad"]);
        let e = FieldMap::new("input", &[sig("delta_lon", "rad")], &fields).unwrap_err();
        assert!(
            e.to_string().contains("delta_lon_<unit>") && e.to_string().contains("u_mps"),
            "{e}"
        );
        // theta in m/s is not an angle: no match.
        assert!(FieldMap::new("state", &[sig("theta", "m/s")], &fields).is_err());
        let twice = names(&["u_mps", "u_fps"]);
        assert!(matches!(
            FieldMap::new("state", &[sig("u", "m/s")], &twice),
            Err(FieldError::Ambiguous { .. })
        ));
    }

    #[test]
    fn airspeed_prefers_the_plant_field_and_falls_back_to_body_velocity() {
        let with_vt = names(&["u_mps", "vt_mps"]);
        let src = AirspeedSource::find(&with_vt).unwrap();
        assert_eq!(src.airspeed_mps(&[3.0, 7.0]), 7.0);
        let body = names(&["u_mps", "w_fps", "q_radps"]);
        let src = AirspeedSource::find(&body).unwrap();
        let w_mps = 4.0;
        let v = src.airspeed_mps(&[3.0, w_mps / MPS_PER_FPS, 1.0]);
        assert!((v - 5.0).abs() < 1e-12);
        assert_eq!(AirspeedSource::find(&names(&["q_radps"])), None);
        assert_eq!(field_name("q", PhysUnit::RadiansPerSecond), "q_radps");
        assert_eq!(
            parse_field("delta_coll_rad"),
            Some(("delta_coll", PhysUnit::Radians))
        );
        for unit in PhysUnit::ALL {
            assert_eq!(parse_field(&field_name("x", unit)), Some(("x", unit)));
        }
    }
}
