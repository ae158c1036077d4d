//! The plant commands the controller does not drive, and the limits on all
//! of them: on JSBSim with exactly the lateral inputs left, the lateral
//! LQR ([`super::stabilizer`]) on the host's linearization at the flown
//! trim (of the unperturbed plant at the same speed when the plant is
//! perturbed); otherwise held at trim. Every command is clipped to the
//! scenario's limits intersected with the host's own `command_limits` (the
//! host refuses a command outside them rather than clamp, so the law must
//! clip first and log the saturation).

use super::flight::FlightError;
use super::header::Events;
use super::plant::FlownPlant;
use super::resolve::ResolvedController;
use super::stabilizer::{lateral_lqr, StabilizerDesign};
use crate::log::schema::Level;
use crate::model::{LinearModel, OperatingPoint};
use crate::sim::fields::FieldMap;
use crate::sim::law::{ActuatorLimit, HeldCommand, LateralStabilizer, LawError};
use crate::sim::runner::Plant;
use crate::sim::scenario::Scenario;

/// How the commands the controller does not drive are held.
pub(super) struct Hold {
    pub held: Vec<HeldCommand>,
    pub stabilizer: Option<LateralStabilizer>,
    /// The linearization the stabilizer was designed on, when it is the
    /// flown plant's (not on a perturbed plant).
    pub full_model: Option<LinearModel>,
    /// The stabilizer's design, in model units.
    pub lateral: Option<StabilizerDesign>,
}

/// Held commands for the plant commands the controller does not drive: on
/// JSBSim with exactly the lateral inputs left, the lateral LQR on the
/// host's linearization at the flown trim; otherwise held at trim.
pub(super) fn hold_the_rest(
    s: &Scenario,
    plant: &mut FlownPlant,
    resolved: &ResolvedController,
    command_fields: &[String],
    events: &mut Events,
) -> Result<Hold, FlightError> {
    let driven =
        FieldMap::new("input", &resolved.inputs, command_fields).map_err(LawError::from)?;
    let undriven: Vec<usize> = (0..command_fields.len())
        .filter(|i| !driven.links.iter().any(|l| l.field == *i))
        .collect();
    let trim_commands = plant.trim_commands().to_vec();
    let trim_state = plant.trim_state().to_vec();
    let at_trim = |fields: &[usize]| {
        fields
            .iter()
            .map(|&i| HeldCommand {
                field: command_fields[i].clone(),
                trim: trim_commands[i],
            })
            .collect::<Vec<_>>()
    };
    let lateral: Vec<&str> = undriven
        .iter()
        .filter_map(|&i| crate::sim::fields::parse_field(&command_fields[i]).map(|(b, _)| b))
        .collect();
    let FlownPlant::Jsbsim(j) = plant else {
        return Ok(Hold {
            held: at_trim(&undriven),
            stabilizer: None,
            full_model: None,
            lateral: None,
        });
    };
    if lateral != super::stabilizer::LATERAL_INPUTS {
        return Ok(Hold {
            held: at_trim(&undriven),
            stabilizer: None,
            full_model: None,
            lateral: None,
        });
    }
    // A perturbed plant flies the stabilizer of the unperturbed one (module
    // `super::jsbsim`); that model is not the flown plant's, so neither the
    // preflight nor the log takes it as such (`full_model`).
    let perturbed = !j.perturbation().is_nominal();
    let full = j.nominal_linearize_full(OperatingPoint {
        speed: s.trim_speed.value,
        unit: s.trim_speed.unit,
        altitude_m: None,
    })?;
    let design = lateral_lqr(&full)?;
    let state_fields = j.state_fields().to_vec();
    let (held, stabilizer) =
        design.bind(&state_fields, command_fields, &trim_state, &trim_commands)?;
    events.push((
        Level::Info,
        "stabilizer",
        format!(
            "lateral/directional LQR on [v p r phi b1 psi] -> [delta_lat delta_ped] of the host's linearization at {}{} (heading held)",
            s.trim_speed,
            if perturbed { " of the unperturbed plant" } else { "" }
        ),
        design.to_json(),
    ));
    Ok(Hold {
        held,
        stabilizer: Some(stabilizer),
        full_model: (!perturbed).then_some(full),
        lateral: Some(design),
    })
}

/// The scenario's limits, intersected with the host's command limits.
pub(super) fn actuator_limits(
    s: &Scenario,
    plant: &FlownPlant,
    command_fields: &[String],
) -> Result<Vec<ActuatorLimit>, FlightError> {
    let mut bounds: Vec<Option<(f64, f64)>> = vec![None; command_fields.len()];
    if let FlownPlant::Jsbsim(j) = plant {
        for (b, [lo, hi]) in bounds.iter_mut().zip(&j.info().command_limits) {
            *b = Some((*lo, *hi));
        }
    }
    for text in &s.actuator_limits {
        let l = text.bind(command_fields)?;
        if let Some(i) = command_fields.iter().position(|f| *f == l.field) {
            bounds[i] = Some(match bounds[i] {
                Some((lo, hi)) => (l.lo.max(lo), l.hi.min(hi)),
                None => (l.lo, l.hi),
            });
        }
    }
    Ok(command_fields
        .iter()
        .zip(bounds)
        .filter_map(|(f, b)| {
            b.map(|(lo, hi)| ActuatorLimit {
                field: f.clone(),
                lo,
                hi,
            })
        })
        .collect())
}
