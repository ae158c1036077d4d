//! One operating point of the JSBSim plant: trim at a speed, linearize about
//! the trim, and turn the reply into the full and the longitudinal linear
//! models (and, on the realistic plant, the longitudinal model with its
//! servos) — what `heli trim` writes and `heli study` designs on.

use super::linear::{
    self, Provenance, LONGITUDINAL_INPUTS, LONGITUDINAL_STATES, SERVO_MODEL_STATES,
};
use super::{BlockingSession, HostTrim, LinkError, Profile, TrimRequest};
use crate::model::{LinearModel, ModelError, OperatingPoint};
use crate::units::{Speed, SpeedUnit};
use std::time::Instant;
use thiserror::Error;

/// How the `source` of a model this module writes begins: what tells a
/// JSBSim linearization from another model (`design::defaults`).
pub const JSBSIM_SOURCE_PREFIX: &str = "JSBSim ";
/// What the `source` of a realistic-profile linearization says of its plant.
pub const REALISTIC_SOURCE_MARK: &str = "realistic profile";

#[derive(Debug, Error)]
pub enum OperatingPointError {
    #[error(transparent)]
    Link(#[from] LinkError),
    #[error("the host's linearization at {speed} is not a valid model: {source}")]
    Model { speed: Speed, source: ModelError },
}

/// The models of one operating point.
#[derive(Debug, Clone)]
pub struct OperatingModels {
    /// File stem, e.g. `jsbsim-10mph` or `jsbsim-realistic-10mph` (the
    /// longitudinal model; the full one is `<stem>-full`, the servo one
    /// `<stem>-servo`).
    pub stem: String,
    pub speed: Speed,
    pub trim: HostTrim,
    /// Every state and input the host linearizes.
    pub full: LinearModel,
    /// The paper's `[u w q theta a1] x [delta_coll delta_lon]` (on the
    /// realistic plant with the servo positions as the inputs).
    pub lon: LinearModel,
    /// Realistic plant: `[u w q theta a1 servo_coll servo_lon] x
    /// [delta_coll delta_lon]`, the servo commands as inputs.
    pub servo: Option<LinearModel>,
    /// Wall time of trim plus linearization seen from the client.
    pub seconds: f64,
    /// The host's own timing of the linearization.
    pub linearize_seconds: f64,
}

/// The unit as it appears in a file name (no `/`).
pub fn file_tag(unit: SpeedUnit) -> &'static str {
    match unit {
        SpeedUnit::MetresPerSecond => "m_per_s",
        SpeedUnit::MilesPerHour => "mph",
        SpeedUnit::Knots => "kt",
        SpeedUnit::KilometresPerHour => "km_per_h",
        SpeedUnit::FeetPerSecond => "ft_per_s",
    }
}

/// The file stem of the models at `speed` on `profile`: `jsbsim-10mph`
/// (ideal, the names the files had before profiles), `jsbsim-realistic-10mph`.
pub fn model_stem(speed: Speed, profile: Profile) -> String {
    let tag = match profile {
        Profile::Ideal => "",
        Profile::Realistic => "realistic-",
    };
    format!("jsbsim-{tag}{}{}", speed.value, file_tag(speed.unit))
}

/// Trims level flight at `speed` and `altitude_m` (to the residual `tol`,
/// the host's default when None), linearizes, and builds both models with
/// their provenance.
pub fn trim_and_linearize(
    session: &mut BlockingSession,
    speed: Speed,
    altitude_m: f64,
    tol: Option<f64>,
) -> Result<OperatingModels, OperatingPointError> {
    let t0 = Instant::now();
    let request = TrimRequest {
        altitude_m: Some(altitude_m),
        tol,
        ..TrimRequest::at(speed.mps())
    };
    let trim = session.trim(&request)?;
    let lin = session.linearize()?;
    let seconds = t0.elapsed().as_secs_f64();

    let info = session.info();
    let stem = model_stem(speed, info.profile);
    let plant = match info.profile {
        // The ideal files' text as it was before profiles existed.
        Profile::Ideal => format!("dt {} s", info.integration_dt_s),
        Profile::Realistic => format!(
            "{REALISTIC_SOURCE_MARK}, JSBSim dt {} s",
            info.integration_dt_s
        ),
    };
    let provenance = Provenance {
        name: format!("{stem}-full"),
        source: format!(
            "{JSBSIM_SOURCE_PREFIX}{} via the heli-link host: aircraft {}, {plant}, level trim at {} ({} m/s) and {} m altitude, \
             central-difference linearization about the trim",
            info.jsbsim, info.aircraft, speed, speed.mps(), altitude_m
        ),
        operating_point: OperatingPoint {
            speed: speed.value,
            unit: speed.unit,
            altitude_m: Some(altitude_m),
        },
        notes: Some(
            "Continuous-time A, B about the trim. JSBSim applies a command one frame late \
             against a zero-order-hold model (the host's protocol doc gives the frame)."
                .to_string(),
        ),
    };
    let bad_model = |source| OperatingPointError::Model { speed, source };
    let full = linear::full_model(&lin, &provenance).map_err(bad_model)?;
    let with_servos = linear::has_servo_states(&full);
    let (mut lon, servo) = if with_servos {
        let mut lon = linear::servo_positions_as_inputs(
            &full,
            &stem,
            &LONGITUDINAL_STATES,
            &LONGITUDINAL_INPUTS,
        )
        .map_err(bad_model)?;
        lon.notes = Some(format!(
            "The longitudinal states of {stem}-full.json with the collective and longitudinal servo \
             positions as the inputs (the servos taken as ideal), picked out by name. {}",
            provenance.notes.as_deref().unwrap_or_default()
        ));
        let mut servo = linear::select(
            &full,
            &format!("{stem}-servo"),
            &SERVO_MODEL_STATES,
            &LONGITUDINAL_INPUTS,
        )
        .map_err(bad_model)?;
        servo.notes = Some(format!(
            "The longitudinal states and the two longitudinal servo positions of {stem}-full.json, \
             driven by the servo commands, picked out by name. {}",
            provenance.notes.as_deref().unwrap_or_default()
        ));
        lon.name = stem.clone();
        (lon, Some(servo))
    } else {
        let lon = linear::select(&full, &stem, &LONGITUDINAL_STATES, &LONGITUDINAL_INPUTS)
            .map_err(bad_model)?;
        (lon, None)
    };
    if !with_servos {
        lon.notes = Some(format!(
            "The longitudinal states and inputs of {stem}-full.json, picked out by name. {}",
            provenance.notes.as_deref().unwrap_or_default()
        ));
    }
    Ok(OperatingModels {
        stem,
        speed,
        trim,
        full,
        lon,
        servo,
        seconds,
        linearize_seconds: lin.seconds,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_tags_have_no_path_separators() {
        for u in [
            SpeedUnit::MetresPerSecond,
            SpeedUnit::MilesPerHour,
            SpeedUnit::Knots,
            SpeedUnit::KilometresPerHour,
            SpeedUnit::FeetPerSecond,
        ] {
            assert!(!file_tag(u).contains('/'));
        }
        assert_eq!(
            model_stem("10 mph".parse().unwrap(), Profile::Ideal),
            "jsbsim-10mph"
        );
        assert_eq!(
            model_stem("10 mph".parse().unwrap(), Profile::Realistic),
            "jsbsim-realistic-10mph"
        );
    }
}
