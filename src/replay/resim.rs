//! Re-simulating a linear model from a run log: the model started from the
//! logged initial offset and driven by the logged commands, exactly as the
//! runner drives its own prediction (`src/sim/runner/predictor.rs`):
//!
//! - the input is the command the plant actually received (`/actuators`,
//!   absolute and after saturation), read through the model's own input map
//!   (by name and unit, [`FieldMap`]), minus the run's trim inputs
//!   (`heli.run` `trim.u`, the law's commands at zero error);
//! - the state starts at `initial_offsets` (a state without one starts at
//!   0) and is a deviation from the run's operating point, in the units of
//!   the logged `x_err`;
//! - the input acts `delay_frames` frames late (JSBSim applies a control
//!   one frame after it is sent).
//!
//! Model states and inputs are matched to the log's by name and unit
//! dimension, converting units, so a model in degrees replays a log in
//! radians. A model may have more states and inputs than the log's model
//! (a full linearization, `jsbsim-10mph-full.json`, on a run flown with the
//! longitudinal one): the extra states start at 0, since a run starts at
//! the trim plus offsets on the logged model's states only, and are
//! simulated but not compared; an extra input's trim is the model's own
//! (`trim.u`), the command the plant received minus it driving the model. Not replayed: wind. The logged prediction feels the scenario's
//! gusts; the log does not carry the wind per frame, so a re-simulation of
//! a gust run differs from the logged prediction by the gust's response.

use super::error::ReplayError;
use crate::log::{LogStart, RunMetadata};
use crate::model::LinearModel;
use crate::model::Signal;
use crate::sim::fields::{field_name, parse_field, FieldError, FieldLink, FieldMap};
use crate::sim::linear::{LinearError, LinearPlant};
use nalgebra::DVector;
use std::collections::BTreeMap;

/// A model being re-simulated as the log's `/actuators` frames stream by:
/// its state at frame 0 (the initial offset), then one step per frame of
/// commands, through the frame after the last frame with finite commands.
pub struct Resim {
    model: String,
    plant: LinearPlant,
    commands: FieldMap,
    u_trim: DVector<f64>,
    /// The compared states: (model index, link) of those the log has.
    shown: Vec<(usize, FieldLink)>,
    names: Vec<String>,
    /// The shown state, in the log's units.
    state: Vec<f64>,
    /// A non-finite command (the final record) ended the re-simulation.
    ended: bool,
}

impl Resim {
    /// `model` at frame 0 of the run `start` describes, its input acting
    /// `delay_frames` frames late.
    pub fn new(
        start: &LogStart<'_>,
        model: &LinearModel,
        delay_frames: usize,
    ) -> Result<Self, ReplayError> {
        let setup = start.setup;
        let mismatch = |source| ReplayError::Mismatch {
            model: model.name.clone(),
            source,
        };
        let design = logged_design_model(setup, start.models);
        let state_fields = as_fields(&setup.model_states, design.as_ref().map(|m| &m.states[..]));
        let input_fields = as_fields(&setup.model_inputs, design.as_ref().map(|m| &m.inputs[..]));
        let states = partial_links("state", &model.states, &state_fields).map_err(mismatch)?;
        let commands =
            FieldMap::new("input", &model.inputs, &setup.command_fields).map_err(mismatch)?;
        let trim_inputs = partial_links("input", &model.inputs, &input_fields).map_err(mismatch)?;
        let trim_u = trim_inputs
            .iter()
            .enumerate()
            .map(|(i, link)| match link {
                Some(l) => {
                    let name = &setup.model_inputs[l.field];
                    setup
                        .trim
                        .u
                        .get(name)
                        .map(|v| v * l.to_model)
                        .ok_or_else(|| ReplayError::MissingTrim {
                            input: name.clone(),
                        })
                }
                None => model
                    .trim
                    .as_ref()
                    .and_then(|t| t.u.get(i).copied())
                    .ok_or_else(|| ReplayError::MissingTrim {
                        input: model.inputs[i].name.clone(),
                    }),
            })
            .collect::<Result<Vec<f64>, _>>()?;
        let x0: Vec<f64> = states
            .iter()
            .map(|link| {
                link.map_or(0.0, |l| {
                    let name = &setup.model_states[l.field];
                    setup.initial_offsets.get(name).copied().unwrap_or(0.0) * l.to_model
                })
            })
            .collect();
        let linear = |source| ReplayError::Linear {
            model: model.name.clone(),
            source,
        };
        let mut plant =
            LinearPlant::new(&model.a, &model.b, setup.dt_s, delay_frames).map_err(linear)?;
        plant.reset(DVector::from_vec(x0)).map_err(linear)?;
        let shown: Vec<(usize, FieldLink)> = states
            .iter()
            .enumerate()
            .filter_map(|(i, l)| l.map(|l| (i, l)))
            .collect();
        let names = shown
            .iter()
            .map(|(_, l)| setup.model_states[l.field].clone())
            .collect();
        let mut resim = Resim {
            model: model.name.clone(),
            plant,
            commands,
            u_trim: DVector::from_vec(trim_u),
            shown,
            names,
            state: Vec::new(),
            ended: false,
        };
        resim.show();
        Ok(resim)
    }

    /// The log's model states the re-simulation has, the order of
    /// [`Resim::state`].
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The state after the last step, in the log's units.
    pub fn state(&self) -> &[f64] {
        &self.state
    }

    fn show(&mut self) {
        let x = self.plant.x();
        self.state.clear();
        self.state
            .extend(self.shown.iter().map(|(i, link)| x[*i] / link.to_model));
    }

    /// Steps with frame `k`'s commands (the `/actuators` values, in
    /// `command_fields` order) to the state at frame `k + 1`. Ok(false) when
    /// there is no next state: a non-finite command (the final record of a
    /// diverged run) ends the re-simulation, and every later frame too.
    pub fn step(&mut self, k: u64, commands: &[f64]) -> Result<bool, ReplayError> {
        if self.ended {
            return Ok(false);
        }
        let u = DVector::from_vec(self.commands.to_model(commands)) - &self.u_trim;
        if u.iter().any(|v| !v.is_finite()) {
            self.ended = true;
            return Ok(false);
        }
        self.plant.step(&u).map_err(|e| match e {
            LinearError::NonFiniteState { .. } => ReplayError::Diverged {
                model: self.model.clone(),
                k: k + 1,
            },
            other => ReplayError::Linear {
                model: self.model.clone(),
                source: other,
            },
        })?;
        self.show();
        Ok(true)
    }
}

/// Each signal's link into `fields`, None for a signal `fields` lacks; an
/// error when a signal matches wrongly (a bad unit, several fields) or when
/// none matches at all (then the model has nothing in common with the log).
fn partial_links(
    kind: &'static str,
    signals: &[Signal],
    fields: &[String],
) -> Result<Vec<Option<FieldLink>>, FieldError> {
    let links = signals
        .iter()
        .map(
            |s| match FieldMap::new(kind, std::slice::from_ref(s), fields) {
                Ok(map) => Ok(map.links.first().copied()),
                Err(FieldError::Missing { .. }) => Ok(None),
                Err(e) => Err(e),
            },
        )
        .collect::<Result<Vec<_>, _>>()?;
    if !signals.is_empty() && links.iter().all(Option::is_none) {
        // The full map's error names what is missing and what is there.
        FieldMap::new(kind, signals, fields)?;
    }
    Ok(links)
}

/// The design model recorded in the log (`heli.models`) whose states are the
/// log's model states, if there is one.
pub(crate) fn logged_design_model(
    setup: &RunMetadata,
    models: &BTreeMap<String, String>,
) -> Option<LinearModel> {
    models
        .values()
        .filter_map(|text| LinearModel::from_json_str(text).ok())
        .find(|m| {
            m.states
                .iter()
                .map(|s| &s.name)
                .eq(setup.model_states.iter())
                && m.inputs
                    .iter()
                    .map(|s| &s.name)
                    .eq(setup.model_inputs.iter())
        })
}

/// The log's model signals as `<name>_<unit>` field names, which is how
/// [`FieldMap`] matches names and converts units: as logged when a name
/// carries its unit already, else with the unit the logged design model
/// gives it (a name with neither stays as it is and fails to match, with
/// the mismatch error naming it).
fn as_fields(names: &[String], design: Option<&[Signal]>) -> Vec<String> {
    names
        .iter()
        .map(|name| {
            if parse_field(name).is_some() {
                return name.clone();
            }
            design
                .and_then(|signals| signals.iter().find(|s| &s.name == name))
                .map(|s| s.unit)
                .map_or_else(|| name.clone(), |unit| field_name(name, unit))
        })
        .collect()
}
