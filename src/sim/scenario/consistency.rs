//! The scenario's consistency rules (module doc of `crate::sim::scenario`,
//! "Consistency rules"): what each field allows depends on the others.

use super::check::Ctx;
use super::design::{PAPER_INPUTS, PAPER_STATES};
use super::{ControllerSpec, PlantSpec, Scenario, ScenarioError};
use crate::model::Signal;
use crate::sim::runner::Disturbance;
use crate::units::{Dimension, Quantity};

/// Tolerance on "the same speed" (m/s): unit conversions of one speed
/// written two ways differ by rounding only.
pub(super) const SPEED_MATCH_TOL_MPS: f64 = 1e-9;

/// Checks one named quantity against the signal of that name.
/// `name_field` is blamed for an unknown name, `value_field` for a value of
/// the wrong dimension.
pub(super) fn check_signal(
    cx: &Ctx,
    name_field: &str,
    value_field: &str,
    name: &str,
    q: &Quantity,
    signals: &[Signal],
) -> Result<(), ScenarioError> {
    let names = || {
        signals
            .iter()
            .map(|s| s.name.as_str())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let s = signals.iter().find(|s| s.name == name).ok_or_else(|| {
        cx.field(
            name_field,
            format!("no signal `{name}` (known: {})", names()),
        )
    })?;
    let unit = s.unit;
    let dim = unit.dimension();
    if dim != q.dimension {
        return Err(cx.field(
            value_field,
            format!(
                "`{name}` is in {unit} ({dim}), the value measures {} ({dim} units: {})",
                q.dimension,
                dim.accepted()
            ),
        ));
    }
    Ok(())
}

pub(super) fn check_consistency(
    s: &Scenario,
    cx: &Ctx,
    warnings: &mut Vec<String>,
) -> Result<(), ScenarioError> {
    if let PlantSpec::Linear { model, .. } = &s.plant {
        let model_mps = model.operating_point.speed().mps();
        if (model_mps - s.trim_speed.mps()).abs() > SPEED_MATCH_TOL_MPS {
            return Err(cx.inconsistent(format!(
                "trim.speed is {} but the linear plant's model `{}` is for {}",
                s.trim_speed,
                model.name,
                model.operating_point.speed()
            )));
        }
        let has_velocity = |n: &str| {
            model
                .states
                .iter()
                .any(|st| st.name == n && st.unit.dimension() == Dimension::Speed)
        };
        if s.disturbances
            .iter()
            .any(|d| matches!(d, Disturbance::Gust { .. }))
            && !(has_velocity("u") && has_velocity("w"))
        {
            return Err(cx.inconsistent(format!(
                "a gust on a linear plant needs velocity states `u` and `w`; model `{}` lacks them",
                model.name
            )));
        }
    }
    if let ControllerSpec::Paper(p) = &s.controller {
        match &s.plant {
            PlantSpec::Jsbsim { .. } => {
                return Err(cx.inconsistent(format!(
                    "the paper's printed {p:?} gains belong to the paper's linear model; use them on a `linear` plant"
                )))
            }
            PlantSpec::Linear { model, .. } => {
                let states: Vec<&str> = model.states.iter().map(|s| s.name.as_str()).collect();
                let inputs: Vec<&str> = model.inputs.iter().map(|s| s.name.as_str()).collect();
                if states != PAPER_STATES || inputs != PAPER_INPUTS {
                    return Err(cx.inconsistent(format!(
                        "the paper's gains need states {PAPER_STATES:?} and inputs {PAPER_INPUTS:?}; model `{}` has {states:?} and {inputs:?}",
                        model.name
                    )));
                }
                if !model.name.starts_with("paper") {
                    warnings.push(format!(
                        "the paper's printed gains were designed on the paper's model, not on `{}`",
                        model.name
                    ));
                }
            }
        }
    }
    if let ControllerSpec::Design { model, .. } = &s.controller {
        warnings.extend(crate::design::defaults::servo_caveat(model));
    }
    for (i, d) in s.disturbances.iter().enumerate() {
        let (what, at_s) = match d {
            Disturbance::Gust { at_s, .. } => ("gust", *at_s),
            Disturbance::Doublet { start_s, .. } => ("doublet", *start_s),
        };
        if at_s >= s.duration_s {
            warnings.push(format!(
                "disturbance[{i}]: the {what} at {at_s} s starts after the run's end ({} s) and never acts",
                s.duration_s
            ));
        }
    }
    if s.transition.is_some() && !matches!(s.controller, ControllerSpec::Schedule { .. }) {
        return Err(cx.inconsistent(
            "a transition needs a `schedule` controller (fixed gains have one trim point)",
        ));
    }
    if let Some((states, inputs)) = s.controller_signals() {
        for (name, q) in &s.initial {
            let field = format!("initial.{name}");
            check_signal(cx, &field, &field, name, q, states)?;
        }
        // A linear plant's states are the model's; a JSBSim plant has more
        // fields than the controller's states, and the run binds those.
        if let (Some(n), PlantSpec::Linear { .. }) = (&s.noise, &s.plant) {
            for (key, values) in [("std", &n.std), ("bias", &n.bias)] {
                for (name, q) in values {
                    let field = format!("noise.{key}.{name}");
                    check_signal(cx, &field, &field, name, q, states)?;
                }
            }
            for (name, _) in &n.latency_s {
                if !states.iter().any(|st| &st.name == name) {
                    return Err(cx.field(
                        format!("noise.latency_s.{name}"),
                        format!("no state `{name}` on this plant"),
                    ));
                }
            }
        }
        for (i, d) in s.disturbances.iter().enumerate() {
            if let Disturbance::Doublet {
                input, amplitude, ..
            } = d
            {
                let (name_field, value_field) = (
                    format!("disturbance[{i}].input"),
                    format!("disturbance[{i}].amplitude"),
                );
                check_signal(cx, &name_field, &value_field, input, amplitude, inputs)?;
            }
        }
    }
    Ok(())
}
