//! Getting a scenario ready to fly: start (or keep and retrim) the plant,
//! resolve the controller against the flown trim, build the law with the
//! commands it does not drive held ([`super::commands`]), check its
//! preflight ([`super::preflight`]), and make the log's header
//! ([`super::header`]). The result, [`Prepared`], is flown by
//! [`Prepared::fly`] ([`super::flight`]) as often as a caller wants, and
//! retargeted or re-tuned between runs by sweeps, validation and benches.
//!
//! Preflight ([`super::preflight`]): once the law is built, before the
//! first frame, its small-signal loop is checked on the plant's full
//! linearization at the run's rate and input delay, as
//! [`FlightOptions::preflight`] says: refused when unstable (`heli run`),
//! recorded in the report (every other caller), or skipped.
//!
//! Reusing a host: a sweep's cases that differ only in what a run sets up
//! at its reset fly on one host ([`differing_host`], [`differing_field`]);
//! a new trim speed or plant perturbation retrims the same host.

use super::commands::{actuator_limits, hold_the_rest, Hold};
use super::flight::{FlightError, FlightOptions, PreflightPolicy};
use super::header::{header, logged_models, Events};
use super::interrupt::Interrupted;
use super::jsbsim::JsbsimPlant;
use super::plant::FlownPlant;
use super::preflight::{Feedback, Preflight, PreflightError, PreflightLoop};
use super::resolve::{resolve_controller, FlownTrim, ResolvedController};
use super::stabilizer::{with_heading_state, StabilizerDesign};
use crate::design::integral::{append, Integral};
use crate::design::point::PointError;
use crate::link::{HostConfig, PlantPerturbation};
use crate::log::schema::{Level, RunHeader};
use crate::model::{LinearModel, OperatingPoint};
use crate::sim::law::{ControlLaw, LawSpec};
use crate::sim::runner::{LinearPlantSim, Plant, RunSetup};
use crate::sim::scenario::{PlantSpec, Scenario};
use crate::units::Quantity;
use serde_json::json;
use std::borrow::Cow;

/// A scenario made ready to fly: the plant started and trimmed, the
/// controller resolved against the flown trim, the law built, and the log's
/// header and set-up events made. [`Prepared::fly`] can fly it more than
/// once on the same plant, since the runner resets the plant to the trim
/// plus the initial offsets at the start of every run (`heli bench run`
/// does, so that its runs with and without the log alternate seconds apart).
/// [`Prepared::fly_variant`] flies another scenario on it, one that differs
/// only in what a run sets up at its reset (offsets, disturbances, noise,
/// duration, divergence limits, prediction), as a sweep's cases do.
pub struct Prepared<'a> {
    /// Borrowed by a run of one scenario; owned by a sweep's worker, which
    /// makes each case's scenario only when it flies it.
    pub(super) scenario: Cow<'a, Scenario>,
    pub(super) plant: FlownPlant,
    pub(super) resolved: ResolvedController,
    pub(super) law: ControlLaw,
    pub(super) setup: RunSetup,
    pub(super) header: RunHeader,
    /// The set-up events of every run (the scenario's warnings are added
    /// per run, from the scenario flown).
    pub(super) events: Events,
    /// The linearization the lateral stabilizer was designed on.
    pub(super) full_model: Option<LinearModel>,
    /// Frames of delay added to the plant's own (a delay-margin trial).
    pub(super) extra_delay_frames: usize,
    /// The law as resolved, before any gain-margin trial scaled it.
    pub(super) nominal: LawSpec,
    pub(super) state_fields: Vec<String>,
    /// The nominal law's preflight check.
    pub(super) preflight: Option<Preflight>,
    /// Why the preflight could not be checked ([`PreflightPolicy::Record`]).
    pub(super) preflight_warning: Option<String>,
}

/// Starts the plant and builds everything a run of `scenario` needs.
pub fn prepare<'a>(
    scenario: &'a Scenario,
    text: &str,
    options: &FlightOptions,
) -> Result<Prepared<'a>, FlightError> {
    prepare_perturbed(
        Cow::Borrowed(scenario),
        text,
        options,
        &PlantPerturbation::NOMINAL,
        None,
    )
}

/// [`prepare`] on the plant with `perturbation` (the JSBSim host is trimmed
/// with it and every reset carries it; a linear plant takes only the
/// nominal one). When `reuse` runs the same host (same plant and frame
/// rate, [`differing_host`]) that host is kept and trimmed anew if the trim
/// speed or the perturbation differ; otherwise it is closed and a new one
/// started.
pub fn prepare_perturbed<'a>(
    owned: Cow<'a, Scenario>,
    text: &str,
    options: &FlightOptions,
    perturbation: &PlantPerturbation,
    reuse: Option<Prepared<'_>>,
) -> Result<Prepared<'a>, FlightError> {
    if super::interrupt::requested() {
        return Err(Interrupted.into());
    }
    let scenario: &Scenario = &owned;
    let kept = match reuse {
        Some(old) if differing_host(&old.scenario, scenario).is_none() => match old.plant {
            FlownPlant::Jsbsim(mut j) => {
                j.retrim(scenario.trim_speed.mps(), perturbation)?;
                Some(FlownPlant::Jsbsim(j))
            }
            FlownPlant::Linear(_) => None,
        },
        Some(old) => {
            // A host that will not say goodbye is killed by the drop.
            let _ = old.close();
            None
        }
        None => None,
    };
    let mut plant = match kept {
        Some(p) => p,
        None => start_plant(scenario, options, perturbation)?,
    };
    let (state_fields, command_fields) = (
        plant.state_fields().to_vec(),
        plant.command_fields().to_vec(),
    );
    let flown = FlownTrim {
        state_fields: &state_fields,
        command_fields: &command_fields,
        state: plant.trim_state(),
        commands: plant.trim_commands(),
    };
    let resolved = resolve_controller(scenario, &flown)?;
    let mut events = Events::new();
    if let FlownPlant::Jsbsim(j) = &plant {
        let t = &j.trim().reply;
        events.push((
            Level::Info,
            "trim",
            format!(
                "JSBSim trimmed at {:.4} m/s: residual {:.2e}, {} iterations, theta {:.3} deg",
                t.speed_mps,
                t.residual,
                t.iterations,
                t.theta_rad.to_degrees()
            ),
            json!({"speed_mps": t.speed_mps, "controls": t.controls, "theta_rad": t.theta_rad,
                   "phi_rad": t.phi_rad, "residual": t.residual, "iterations": t.iterations,
                   "perturbation": j.perturbation(),
                   "state_fields": state_fields, "state": t.state}),
        ));
    }
    let Hold {
        held,
        stabilizer,
        full_model,
        lateral,
    } = hold_the_rest(
        scenario,
        &mut plant,
        &resolved,
        &command_fields,
        &mut events,
    )?;
    let limits = actuator_limits(scenario, &plant, &command_fields)?;
    let nominal = LawSpec {
        states: resolved.states.clone(),
        inputs: resolved.inputs.clone(),
        controller: resolved.controller.clone(),
        held,
        stabilizer,
        limits,
    };
    let law = ControlLaw::new(nominal.clone(), &state_fields, &command_fields)?;
    let checked = match options.preflight {
        PreflightPolicy::Skip => Ok(None),
        _ => preflight(
            scenario,
            &mut plant,
            &resolved,
            full_model.as_ref(),
            lateral.as_ref(),
        )
        .map(Some),
    };
    let (preflight, preflight_warning) = match (options.preflight, checked) {
        (PreflightPolicy::Refuse, Ok(Some(pf))) if !pf.stable => {
            if let FlownPlant::Jsbsim(j) = plant {
                // A host that will not say goodbye is killed by the drop.
                let _ = j.close();
            }
            return Err(FlightError::Unstable {
                controller: resolved.label.clone(),
                speed: scenario.trim_speed.to_string(),
                preflight: Box::new(pf),
            });
        }
        (PreflightPolicy::Record, Err(e)) => (None, Some(format!("preflight not checked: {e}"))),
        // A delay line too long to analyse is no reason not to fly it.
        (
            _,
            Err(FlightError::Preflight(PreflightError::Point(e @ PointError::LoopTooLarge { .. }))),
        ) => (None, Some(format!("preflight not checked: {e}"))),
        (_, checked) => (checked?, None),
    };
    let setup = scenario.run_setup();
    let header = header(
        scenario,
        text,
        &plant,
        &resolved,
        &state_fields,
        &command_fields,
        logged_models(&setup, full_model.as_ref()),
    )?;
    events.push((
        Level::Info,
        "controller",
        resolved.label.clone(),
        json!({"report": resolved.report}),
    ));
    Ok(Prepared {
        scenario: owned,
        plant,
        resolved,
        law,
        setup,
        header,
        events,
        full_model,
        extra_delay_frames: 0,
        nominal,
        state_fields,
        preflight,
        preflight_warning,
    })
}

/// The preflight of the resolved law at the scenario's trim speed (module
/// doc): the controller's gain there and the lateral stabilizer, on the
/// linear plant's model, or on the host's full linearization at the flown
/// trim (the one `full` the stabilizer was designed on, else asked for),
/// with the heading the stabilizer holds.
fn preflight(
    s: &Scenario,
    plant: &mut FlownPlant,
    resolved: &ResolvedController,
    full: Option<&LinearModel>,
    lateral: Option<&StabilizerDesign>,
) -> Result<Preflight, FlightError> {
    let (model, delay_frames, label) = match (plant, &s.plant) {
        (
            FlownPlant::Jsbsim(j),
            PlantSpec::Jsbsim {
                aircraft, profile, ..
            },
        ) => {
            let full = match full {
                Some(f) => f.clone(),
                None => j.linearize_full(OperatingPoint {
                    speed: s.trim_speed.value,
                    unit: s.trim_speed.unit,
                    altitude_m: None,
                })?,
            };
            let model = match lateral {
                Some(_) => with_heading_state(&full),
                None => full,
            };
            let label = format!("the JSBSim {aircraft} ({profile}) linearized at its trim");
            (model, s.prediction_delay_frames, label)
        }
        (
            _,
            PlantSpec::Linear {
                model,
                input_delay_frames,
                ..
            },
        ) => (model.clone(), *input_delay_frames, model.name.clone()),
        // The plant is started from its spec: the kinds agree.
        (FlownPlant::Linear(_), PlantSpec::Jsbsim { .. }) => {
            unreachable!("a linear plant started from a JSBSim spec")
        }
    };
    // The law's own integrators (`int_u`, ...) close on the plant's states.
    let integral = Integral::of_names(resolved.states.iter().map(|s| s.name.as_str()));
    let model = append(&model, &integral).map_err(PreflightError::from)?;
    let speed_mps = s.trim_speed.mps();
    let gain = resolved.controller.at(speed_mps, speed_mps).k;
    let mut feedbacks = vec![Feedback {
        states: &resolved.states,
        inputs: &resolved.inputs,
        k: &gain,
    }];
    if let Some(d) = lateral {
        feedbacks.push(Feedback {
            states: &d.model.states,
            inputs: &d.model.inputs,
            k: &d.k,
        });
    }
    let mut checked = PreflightLoop {
        plant: &model,
        feedbacks,
        rate_hz: s.rate_hz,
        delay_frames,
    }
    .check()?;
    checked.plant = label;
    Ok(checked)
}

/// The scenario tables and fields (dotted paths) from which [`differing_host`]
/// and [`differing_field`] take what they compare: the plant and its
/// perturbation, the frame rate, the trim, the controller and the actuator
/// limits. A variant that differs from a scenario only outside them flies
/// on its prepared plant and law.
pub const PREPARED_FIELDS: [&str; 5] = [
    "plant",
    "run.rate_hz",
    "trim",
    "controller",
    "limits.actuators",
];

/// The first field in which `variant` asks for another plant process than
/// `prepared` (None: its host can be trimmed anew for it, see
/// [`prepare_perturbed`]).
pub fn differing_host(prepared: &Scenario, variant: &Scenario) -> Option<&'static str> {
    if prepared.plant != variant.plant {
        Some("plant")
    } else if prepared.rate_hz != variant.rate_hz {
        Some("run.rate_hz")
    } else {
        None
    }
}

/// The first field in which `variant` asks for another plant, trim or law
/// than `prepared` (None: it can fly on `prepared`'s, see [`Prepared::retarget`]).
pub fn differing_field(prepared: &Scenario, variant: &Scenario) -> Option<&'static str> {
    if let Some(field) = differing_host(prepared, variant) {
        Some(field)
    } else if prepared.trim_speed.mps() != variant.trim_speed.mps() {
        Some("trim.speed")
    } else if prepared.controller != variant.controller {
        Some("controller")
    } else if prepared.actuator_limits != variant.actuator_limits {
        Some("limits.actuators")
    } else {
        None
    }
}

impl<'a> Prepared<'a> {
    /// Makes `variant` (whose file text is `text`) the scenario the next
    /// runs fly, on this plant with this law; `Err` when it needs another
    /// plant, trim, frame rate, controller, actuator limits or plant
    /// perturbation.
    pub fn retarget(
        &mut self,
        variant: Cow<'a, Scenario>,
        text: &str,
        perturbation: &PlantPerturbation,
    ) -> Result<(), FlightError> {
        let field = differing_field(&self.scenario, &variant)
            .or((self.perturbation() != perturbation).then_some("plant perturbation"));
        if let Some(field) = field {
            return Err(FlightError::NotAVariant {
                variant: variant.name.clone(),
                prepared: self.scenario.name.clone(),
                field,
            });
        }
        let setup = variant.run_setup();
        let (state_fields, command_fields) = (
            self.plant.state_fields().to_vec(),
            self.plant.command_fields().to_vec(),
        );
        self.header = header(
            &variant,
            text,
            &self.plant,
            &self.resolved,
            &state_fields,
            &command_fields,
            logged_models(&setup, self.full_model.as_ref()),
        )?;
        self.setup = setup;
        self.scenario = variant;
        Ok(())
    }
}

impl Prepared<'_> {
    /// The plant perturbation the runs fly (nominal on a linear plant).
    pub fn perturbation(&self) -> &PlantPerturbation {
        match &self.plant {
            FlownPlant::Jsbsim(j) => j.perturbation(),
            FlownPlant::Linear(_) => &PlantPerturbation::NOMINAL,
        }
    }

    /// What the controller is (its label).
    pub fn label(&self) -> &str {
        &self.resolved.label
    }

    /// The law the runs fly.
    pub fn law(&self) -> &ControlLaw {
        &self.law
    }

    /// The run set-up (offsets, prediction, frames).
    pub fn setup(&self) -> &RunSetup {
        &self.setup
    }

    /// The JSBSim host's full linearization about the prepared trim (None
    /// on a linear plant).
    pub fn linearize_full(
        &mut self,
        operating_point: OperatingPoint,
    ) -> Result<Option<LinearModel>, FlightError> {
        match &mut self.plant {
            FlownPlant::Jsbsim(j) => Ok(Some(j.linearize_full(operating_point)?)),
            FlownPlant::Linear(_) => Ok(None),
        }
    }

    /// The next runs predict with `model` (open and closed loop), at the
    /// run's prediction timing ([`Scenario::prediction`]).
    pub fn set_prediction_model(&mut self, model: LinearModel) {
        self.setup.prediction = Some(self.scenario.prediction(model));
        self.header.models = logged_models(&self.setup, self.full_model.as_ref());
    }

    /// The next runs start from these offsets (per state name).
    pub fn set_offsets(&mut self, offsets: Vec<(String, Quantity)>) {
        self.setup.offsets = offsets;
    }

    /// The next runs fly the nominal law with input loop `input`'s gain
    /// scaled by `g` (1: nominal) and `extra_delay_frames` more frames of
    /// delay on the controller's commands to the plant (the held and
    /// stabilizer commands are not delayed, [`DelayedPlant`]).
    pub fn set_trial(
        &mut self,
        input: usize,
        g: f64,
        extra_delay_frames: usize,
    ) -> Result<(), FlightError> {
        let controller = self
            .nominal
            .controller
            .with_loop_gain(input, g)
            .ok_or(FlightError::Trial { input, g })?;
        let spec = LawSpec {
            controller,
            ..self.nominal.clone()
        };
        self.law = ControlLaw::new(spec, &self.state_fields, &self.header.setup.command_fields)?;
        self.extra_delay_frames = extra_delay_frames;
        Ok(())
    }
}

fn start_plant(
    s: &Scenario,
    options: &FlightOptions,
    perturbation: &PlantPerturbation,
) -> Result<FlownPlant, FlightError> {
    match &s.plant {
        PlantSpec::Linear { .. } if !perturbation.is_nominal() => {
            Err(FlightError::PerturbedLinear {
                scenario: s.name.clone(),
            })
        }
        PlantSpec::Linear {
            model,
            input_delay_frames,
            ..
        } => Ok(FlownPlant::Linear(LinearPlantSim::new(
            model,
            s.dt_s(),
            *input_delay_frames,
        )?)),
        PlantSpec::Jsbsim {
            aircraft,
            profile,
            stepping,
        } => {
            let mut config = HostConfig::from_project()?;
            config.aircraft = aircraft.clone();
            config.set_plant(*profile, *stepping);
            config.fault = options.fault;
            config.spin = options.spin;
            let plant =
                JsbsimPlant::start(&config, options.timeouts, s.trim_speed.mps(), perturbation)?;
            Ok(FlownPlant::Jsbsim(plant))
        }
    }
}
