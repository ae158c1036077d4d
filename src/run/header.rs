//! What a run's log starts with: the header records (set-up, versions, the
//! scenario text, the controller, the linear models the run used) and the
//! set-up events noted before the first frame.

use super::plant::FlownPlant;
use super::resolve::{initial_offsets, ResolveError, ResolvedController};
use crate::log::schema::{
    Level, PlantKind, RunHeader, RunMetadata, ScenarioText, TrimPoint, Versions,
};
use crate::model::LinearModel;
use crate::sim::runner::RunSetup;
use crate::sim::scenario::Scenario;
use std::collections::BTreeMap;

/// The log header: set-up and metadata records.
pub(super) fn header(
    s: &Scenario,
    text: &str,
    plant: &FlownPlant,
    resolved: &ResolvedController,
    state_fields: &[String],
    command_fields: &[String],
    models: BTreeMap<String, String>,
) -> Result<RunHeader, ResolveError> {
    let speed_mps = s.trim_speed.mps();
    let g = resolved.controller.at(speed_mps, speed_mps);
    let names = |v: &[crate::model::Signal]| v.iter().map(|s| s.name.clone()).collect::<Vec<_>>();
    let units =
        |v: &[crate::model::Signal]| v.iter().map(|s| s.unit.to_string()).collect::<Vec<_>>();
    let by_name = |v: &[crate::model::Signal], x: &[f64]| {
        v.iter()
            .map(|s| s.name.clone())
            .zip(x.iter().copied())
            .collect::<BTreeMap<_, _>>()
    };
    let initial_offsets = initial_offsets(s, &resolved.states)?;
    let (plant_kind, versions) = match plant {
        FlownPlant::Jsbsim(j) => (
            PlantKind::Jsbsim,
            Versions::current(
                Some(j.info().protocol.to_string()),
                Some(j.info().jsbsim.clone()),
            ),
        ),
        FlownPlant::Linear(_) => (PlantKind::Linear, Versions::current(None, None)),
    };
    Ok(RunHeader {
        setup: RunMetadata {
            plant_kind,
            dt_s: s.dt_s(),
            duration_s: s.duration_s,
            trim: TrimPoint {
                airspeed_mps: speed_mps,
                x: by_name(&resolved.states, g.x_trim.as_slice()),
                u: by_name(&resolved.inputs, g.u_trim.as_slice()),
            },
            initial_offsets,
            state_fields: state_fields.to_vec(),
            command_fields: command_fields.to_vec(),
            model_states: names(&resolved.states),
            model_inputs: names(&resolved.inputs),
            model_state_units: units(&resolved.states),
            model_input_units: units(&resolved.inputs),
        },
        versions,
        scenario: ScenarioText {
            name: s
                .path
                .file_name()
                .map_or_else(|| s.name.clone(), |f| f.to_string_lossy().into_owned()),
            text: text.to_string(),
        },
        controller_json: resolved.json.clone(),
        models,
    })
}

/// The linear models a run's log carries: the prediction's and the
/// stabilizer's linearization.
pub(super) fn logged_models(
    setup: &RunSetup,
    full_model: Option<&LinearModel>,
) -> BTreeMap<String, String> {
    let mut models = BTreeMap::new();
    if let Some(p) = &setup.prediction {
        models.insert(p.model.name.clone(), p.model.to_json_string());
    }
    if let Some(m) = full_model {
        models.insert(m.name.clone(), m.to_json_string());
    }
    models
}

/// Set-up events noted at the start of every run's log.
pub(super) type Events = Vec<(Level, &'static str, String, serde_json::Value)>;
