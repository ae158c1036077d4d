//! One scenario flown end to end: start the plant (the JSBSim host trimmed
//! at the scenario's speed, or the linear model), resolve the controller
//! against the flown trim, add the lateral stabilizer and the actuator
//! limits, open the MCAP log with its metadata and set-up events, step in
//! lockstep, and close the log with the reason the run ended.
//!
//! A failure *before* the first frame is a [`FlightError`] (no log, or a
//! log closed with reason `error`). Once frames fly, every ending is a
//! [`FlightReport`] whose `stop` says why: `completed`, `diverged` (the
//! runner's NaN/attitude/speed check), `host_exited`, `timeout`, `error`
//! (a malformed packet, a log failure) or `interrupted` (Ctrl-C). The log
//! always ends with that `stop` event. A run that flew to its end but kept
//! a limit cycle ([`super::watch`]) ends `limit_cycle`.
//!
//! Preflight ([`super::preflight`]): once the law is built, before the
//! first frame, its small-signal loop is checked on the plant's full
//! linearization at the run's rate and input delay, as
//! [`FlightOptions::preflight`] says: refused when unstable (`heli run`),
//! recorded in the report (every other caller), or skipped.
//!
//! Actuator limits: the scenario's, intersected with the JSBSim host's own
//! `command_limits` (the host refuses a command outside them rather than
//! clamp, so the law must clip first and log the saturation).

use super::interrupt::Interrupted;
use super::jsbsim::JsbsimPlant;
use super::log_name::log_path;
use super::plant::FlownPlant;
use super::preflight::{Feedback, Preflight, PreflightError, PreflightLoop};
use super::recorder::LogRecorder;
use super::resolve::{
    initial_offsets, resolve_controller, FlownTrim, ResolveError, ResolvedController,
};
use super::stabilizer::{lateral_lqr, with_heading_state, StabilizerDesign, StabilizerError};
use super::watch::Watch;
use crate::design::integral::{append, Integral};
use crate::link::{Fault, HostConfig, LinkError, PlantPerturbation, Timeouts};
use crate::log::schema::{
    Level, PlantKind, RunHeader, RunMetadata, ScenarioText, StopKind, TrimPoint, Versions,
};
use crate::log::{LogCompression, LogError, LogOptions, RunLogWriter};
use crate::model::{LinearModel, OperatingPoint};
use crate::sim::closed_loop::StateNrmse;
use crate::sim::delayed::DelayedPlant;
use crate::sim::fields::FieldMap;
use crate::sim::law::{
    ActuatorLimit, ControlLaw, HeldCommand, LateralStabilizer, LawError, LawSpec,
};
use crate::sim::limit_cycle::LimitCycle;
use crate::sim::metrics::Metrics;
use crate::sim::runner::{
    run, LinearPlantSim, Plant, PlantError, PredictionError, RunError, RunSetup,
};
use crate::sim::scenario::{PlantSpec, Scenario};
use crate::units::PhysUnit;
use crate::units::Quantity;
use serde_json::json;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;
use thiserror::Error;

/// A failure before the run's first frame, or a bad setup the runner found.
#[derive(Debug, Error)]
pub enum FlightError {
    #[error(transparent)]
    Resolve(#[from] ResolveError),
    #[error("control law: {0}")]
    Law(#[from] LawError),
    #[error(transparent)]
    Stabilizer(#[from] StabilizerError),
    #[error("JSBSim host: {0}")]
    Link(#[from] LinkError),
    #[error("plant: {0}")]
    Plant(#[from] PlantError),
    #[error("log: {0}")]
    Log(#[from] LogError),
    #[error("log directory {0}: no free file name")]
    NoLogName(PathBuf),
    #[error("run set-up: {source}{}", log.as_ref().map(|p| format!(" (log {})", p.display())).unwrap_or_default())]
    Run {
        source: RunError,
        log: Option<PathBuf>,
    },
    #[error("{0}")]
    Interrupted(#[from] Interrupted),
    #[error(
        "scenario {variant} cannot fly on the plant prepared for {prepared}: its `{field}` differs"
    )]
    NotAVariant {
        variant: String,
        prepared: String,
        field: &'static str,
    },
    #[error(
        "scenario {scenario}: a plant perturbation needs the JSBSim plant, its plant is linear"
    )]
    PerturbedLinear { scenario: String },
    #[error("margin trial: no input loop {input} to scale by {g}")]
    Trial { input: usize, g: f64 },
    #[error(
        "preflight: the closed loop of {controller} at {speed} on {} {} is unstable: {}; fly anyway with --no-preflight",
        preflight.plant, preflight.timing_text(), preflight.worst_pole_text()
    )]
    Unstable {
        controller: String,
        speed: String,
        preflight: Box<Preflight>,
    },
    #[error("preflight: {0}")]
    Preflight(#[from] PreflightError),
}

impl FlightError {
    /// Whether the user's input is at fault (exit 2), not the run (exit 3).
    pub fn is_input(&self) -> bool {
        match self {
            FlightError::Law(_)
            | FlightError::PerturbedLinear { .. }
            | FlightError::Unstable { .. } => true,
            FlightError::Preflight(e) => e.is_input(),
            // A linear model that cannot be stepped is the scenario's; a
            // host failing to linearize is not.
            FlightError::Plant(e) => !matches!(e, PlantError::Host(_)),
            FlightError::Resolve(e) => !matches!(e, ResolveError::Design { .. }),
            FlightError::Link(e) => e.is_bad_input(),
            FlightError::Run { source, .. } => matches!(
                source,
                RunError::UnknownField { .. }
                    | RunError::UnknownSensorState { .. }
                    | RunError::DoubletInput { .. }
                    | RunError::PredictionMap(_)
                    | RunError::ClosedLoop(_)
                    | RunError::BadRun { .. }
            ),
            _ => false,
        }
    }
}

/// How to fly: where logs go, how the host is started.
#[derive(Debug, Clone)]
pub struct FlightOptions {
    /// None: no log (benchmarks).
    pub log_dir: Option<PathBuf>,
    pub timeouts: Timeouts,
    /// Test-only fault injection in the host (see [`crate::run`]).
    pub fault: Option<Fault>,
    /// Poll the link instead of sleeping between frames (see
    /// [`HostConfig::spin`]); `fly_all` turns it off for concurrent runs.
    pub spin: bool,
    /// The logs' chunk compression; None: the plant's default (see
    /// [`crate::log::writer`]).
    pub log_compression: Option<LogCompression>,
    /// What the preflight check does before the first frame.
    pub preflight: PreflightPolicy,
}

/// What a flight does with its preflight check ([`super::preflight`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PreflightPolicy {
    /// Refuse to fly an unstable law ([`FlightError::Unstable`]): `heli run`.
    Refuse,
    /// Check and report ([`FlightReport::preflight`]), fly whatever it
    /// says; a law the check cannot bind is a warning, not an error. The
    /// default: sweeps, validations and the study fly unstable laws on
    /// purpose (margin trials, the paper's designs on JSBSim).
    Record,
    /// No check (`heli run --no-preflight`).
    Skip,
}

impl Default for FlightOptions {
    fn default() -> Self {
        FlightOptions {
            log_dir: Some(PathBuf::from("logs")),
            timeouts: Timeouts::default(),
            fault: None,
            spin: true,
            log_compression: None,
            preflight: PreflightPolicy::Record,
        }
    }
}

/// How a flown run ended, and what it measured.
#[derive(Debug, Clone)]
pub struct FlightReport {
    pub scenario: String,
    pub file: PathBuf,
    pub controller: String,
    /// The controller's states with their units (metrics are in these).
    pub state_units: Vec<(String, PhysUnit)>,
    pub log: Option<PathBuf>,
    pub stop: StopKind,
    pub message: String,
    /// Frames recorded (stepped frames plus the final state).
    pub frames: u64,
    pub sim_s: f64,
    /// Wall time of the lockstep loop (reset to the last frame).
    pub loop_s: f64,
    /// Wall time of opening the log (creating the file, writing its
    /// metadata and set-up events).
    pub log_open_s: f64,
    /// Wall time of closing the log (flushing the writer thread).
    pub log_close_s: f64,
    /// None when the run did not finish its loop (host failure, Ctrl-C).
    pub metrics: Option<Metrics>,
    pub prediction_error: Vec<PredictionError>,
    /// The sustained limit cycle the run ended with (its stop is then
    /// `limit_cycle`, unless it also diverged).
    pub limit_cycle: Option<LimitCycle>,
    /// The closed-loop prediction's error per prediction-model state (empty
    /// without a prediction model, or when the run did not finish its loop).
    pub closed_loop: Vec<StateNrmse>,
    pub trim_speed_mps: f64,
    /// The JSBSim trim's residual (max |body acceleration|), when trimmed there.
    pub trim_residual: Option<f64>,
    /// The trim commands per command field (the law's trim, the plant's on JSBSim).
    pub trim_controls: BTreeMap<String, f64>,
    /// The JSBSim plant's perturbation (None on a linear plant).
    pub perturbation: Option<PlantPerturbation>,
    /// The preflight check at the run's trim (None: skipped, or it could
    /// not bind the law, with a warning).
    pub preflight: Option<Preflight>,
    pub warnings: Vec<String>,
}

impl FlightReport {
    pub fn frames_per_s(&self) -> f64 {
        if self.loop_s > 0.0 {
            self.frames as f64 / self.loop_s
        } else {
            f64::NAN
        }
    }
}

/// Flies `scenario` (whose file text is `text`) once, as `options` say.
pub fn fly(
    scenario: &Scenario,
    text: &str,
    options: &FlightOptions,
) -> Result<FlightReport, FlightError> {
    let mut prepared = prepare(scenario, text, options)?;
    let mut report = prepared.fly(options.log_dir.as_deref(), options.log_compression)?;
    // A host that already failed is killed by the drop instead. One that
    // fails only on the way out (no exit after `bye`) is killed too, but the
    // run was flown and its log is complete: its stop and exit code stand,
    // with a warning (`crate::run`, "Exit codes").
    if matches!(report.stop, StopKind::Completed | StopKind::Diverged) {
        if let Err(e) = prepared.close() {
            report
                .warnings
                .push(format!("the host was killed after the run: {e}"));
        }
    }
    Ok(report)
}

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
    scenario: &'a Scenario,
    plant: FlownPlant,
    resolved: ResolvedController,
    law: ControlLaw,
    setup: RunSetup,
    header: RunHeader,
    /// The set-up events of every run (the scenario's warnings are added
    /// per run, from the scenario flown).
    events: Events,
    /// The linearization the lateral stabilizer was designed on.
    full_model: Option<LinearModel>,
    /// Frames of delay added to the plant's own (a delay-margin trial).
    extra_delay_frames: usize,
    /// The law as resolved, before any gain-margin trial scaled it.
    nominal: LawSpec,
    state_fields: Vec<String>,
    /// The nominal law's preflight check.
    preflight: Option<Preflight>,
    /// Why the preflight could not be checked ([`PreflightPolicy::Record`]).
    preflight_warning: Option<String>,
}

/// Starts the plant and builds everything a run of `scenario` needs.
pub fn prepare<'a>(
    scenario: &'a Scenario,
    text: &str,
    options: &FlightOptions,
) -> Result<Prepared<'a>, FlightError> {
    prepare_perturbed(scenario, text, options, &PlantPerturbation::NOMINAL, None)
}

/// [`prepare`] on the plant with `perturbation` (the JSBSim host is trimmed
/// with it and every reset carries it; a linear plant takes only the
/// nominal one). When `reuse` runs the same host (same plant and frame
/// rate, [`differing_host`]) that host is kept and trimmed anew if the trim
/// speed or the perturbation differ; otherwise it is closed and a new one
/// started.
pub fn prepare_perturbed<'a>(
    scenario: &'a Scenario,
    text: &str,
    options: &FlightOptions,
    perturbation: &PlantPerturbation,
    reuse: Option<Prepared<'_>>,
) -> Result<Prepared<'a>, FlightError> {
    if super::interrupt::requested() {
        return Err(Interrupted.into());
    }
    let kept = match reuse {
        Some(old) if differing_host(old.scenario, scenario).is_none() => match old.plant {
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
        scenario,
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

/// The linear models a run's log carries: the prediction's and the
/// stabilizer's linearization.
fn logged_models(setup: &RunSetup, full_model: Option<&LinearModel>) -> BTreeMap<String, String> {
    let mut models = BTreeMap::new();
    if let Some(p) = &setup.prediction {
        models.insert(p.model.name.clone(), p.model.to_json_string());
    }
    if let Some(m) = full_model {
        models.insert(m.name.clone(), m.to_json_string());
    }
    models
}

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
        variant: &'a Scenario,
        text: &str,
        perturbation: &PlantPerturbation,
    ) -> Result<(), FlightError> {
        let field = differing_field(self.scenario, variant)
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
            variant,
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
    /// run's prediction delay.
    pub fn set_prediction_model(&mut self, model: LinearModel) {
        let delay_frames = self.scenario.prediction_delay_frames;
        self.setup.prediction = Some(crate::sim::runner::Prediction {
            model,
            delay_frames,
        });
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

    /// Flies one run: a log in `log_dir` (none when None), compressed as
    /// `compression` says (None: the plant's default).
    pub fn fly(
        &mut self,
        log_dir: Option<&Path>,
        compression: Option<LogCompression>,
    ) -> Result<FlightReport, FlightError> {
        if super::interrupt::requested() {
            return Err(Interrupted.into());
        }
        let scenario = self.scenario;
        let opening = Instant::now();
        let log = match log_dir {
            Some(dir) => {
                let path = log_path(dir, &scenario.name)
                    .ok_or_else(|| FlightError::NoLogName(dir.to_path_buf()))?;
                // A JSBSim frame waits on the host: the log is written in that wait.
                let mut log_options = match &self.plant {
                    FlownPlant::Jsbsim(_) => LogOptions::lockstep(),
                    FlownPlant::Linear(_) => LogOptions::default(),
                };
                if let Some(c) = compression {
                    log_options.compression = c;
                }
                Some(RunLogWriter::create_with(&path, &self.header, log_options)?)
            }
            None => None,
        };
        let log_file = log.as_ref().map(|w| w.path().to_path_buf());
        let mut recorder = LogRecorder::new(log, &self.law, self.setup.dt_s);
        for (level, kind, message, data) in &self.events {
            recorder.note(*level, kind, message, data.clone())?;
        }
        for w in &scenario.warnings {
            recorder.note(Level::Warning, "warning", w, json!({}))?;
        }
        let log_open_s = opening.elapsed().as_secs_f64();

        let command_fields = self.header.setup.command_fields.clone();
        let law = self.law.clone();
        let mut watch = Watch::new(&mut recorder, &law, &command_fields, self.setup.dt_s);
        let started = Instant::now();
        let result = match self.extra_delay_frames {
            0 => run(&mut self.plant, &self.law, &self.setup, &mut watch),
            extra => {
                // The predictions fly the loop that is flown: with the
                // trial's delay too.
                let mut setup = self.setup.clone();
                if let Some(p) = setup.prediction.as_mut() {
                    p.delay_frames += extra;
                }
                let trim = self.law.trim_commands(self.setup.trim_speed_mps);
                // The controller's commands only (the margin's loop).
                let inputs = &self.nominal.inputs;
                let mask = command_fields
                    .iter()
                    .map(|f| {
                        crate::sim::fields::parse_field(f)
                            .is_some_and(|(base, _)| inputs.iter().any(|s| s.name == base))
                    })
                    .collect();
                let mut delayed = DelayedPlant::new(&mut self.plant, extra, trim, mask);
                run(&mut delayed, &self.law, &setup, &mut watch)
            }
        };
        let loop_s = started.elapsed().as_secs_f64();
        let limit_cycle = watch.limit_cycle();
        let mut warnings = scenario.warnings.clone();
        warnings.extend(self.preflight_warning.clone());
        let frames = recorder.frames();
        let (stop, message, metrics, prediction_error, closed_loop) = match result {
            Ok(summary) => {
                let (stop, message) = match (&summary.stop, &limit_cycle) {
                    (s, _) if s.diverged() => (StopKind::Diverged, s.to_string()),
                    (_, Some(lc)) => (StopKind::LimitCycle, lc.to_string()),
                    _ => (
                        StopKind::Completed,
                        format!(
                            "flew all {:.3} s: no divergence, no limit cycle",
                            summary.sim_s
                        ),
                    ),
                };
                (
                    stop,
                    message,
                    Some(summary.metrics),
                    summary.prediction_error,
                    summary.closed_loop,
                )
            }
            Err(RunError::Plant(PlantError::Host(e))) => {
                let stop = classify(e.as_ref());
                (
                    stop,
                    format!("stopped at frame {}: {e}", frames.saturating_sub(1)),
                    None,
                    vec![],
                    vec![],
                )
            }
            Err(RunError::Recorder(e)) => (
                StopKind::Error,
                format!("log failed: {e}"),
                None,
                vec![],
                vec![],
            ),
            Err(source) if frames == 0 => {
                let message = source.to_string();
                if let Some(Err(e)) = recorder.finish(StopKind::Error, &message) {
                    return Err(e.into());
                }
                return Err(FlightError::Run {
                    source,
                    log: log_file,
                });
            }
            Err(e) => (StopKind::Error, e.to_string(), None, vec![], vec![]),
        };
        let (trim_residual, perturbation) = match &self.plant {
            FlownPlant::Jsbsim(j) => (Some(j.trim().reply.residual), Some(*j.perturbation())),
            FlownPlant::Linear(_) => (None, None),
        };
        let trim_controls = command_fields
            .iter()
            .cloned()
            .zip(self.plant.trim_commands().iter().copied())
            .collect();
        let closing = Instant::now();
        let closed = recorder.finish(stop, &message);
        let log_close_s = closing.elapsed().as_secs_f64();
        // A log that failed to close is reported, the run's own stop kept.
        let (stop, message) = match closed {
            Some(Err(e)) if matches!(stop, StopKind::Completed | StopKind::LimitCycle) => {
                (StopKind::Error, format!("log failed: {e}"))
            }
            _ => (stop, message),
        };
        Ok(FlightReport {
            scenario: scenario.name.clone(),
            file: scenario.path.clone(),
            controller: self.resolved.label.clone(),
            state_units: self
                .resolved
                .states
                .iter()
                .map(|s| (s.name.clone(), s.unit))
                .collect(),
            log: log_file,
            stop,
            message,
            frames,
            sim_s: frames.saturating_sub(1) as f64 * self.setup.dt_s,
            loop_s,
            log_open_s,
            log_close_s,
            metrics,
            prediction_error,
            limit_cycle,
            closed_loop,
            trim_speed_mps: scenario.trim_speed.mps(),
            trim_residual,
            trim_controls,
            perturbation,
            preflight: self.preflight.clone(),
            warnings,
        })
    }

    /// Shuts the plant down: a JSBSim host is asked to exit and waited for.
    pub fn close(self) -> Result<(), FlightError> {
        if let FlownPlant::Jsbsim(j) = self.plant {
            j.close()?;
        }
        Ok(())
    }
}

/// The log's stop reason for a plant failure.
fn classify(e: &(dyn std::error::Error + Send + Sync + 'static)) -> StopKind {
    if e.downcast_ref::<Interrupted>().is_some() {
        return StopKind::Interrupted;
    }
    match e.downcast_ref::<LinkError>() {
        Some(LinkError::HostExited { .. } | LinkError::Disconnected { .. }) => StopKind::HostExited,
        Some(LinkError::Timeout { .. }) => StopKind::Timeout,
        _ => StopKind::Error,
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

/// Set-up events noted at the start of every run's log.
type Events = Vec<(Level, &'static str, String, serde_json::Value)>;

/// How the commands the controller does not drive are held.
struct Hold {
    held: Vec<HeldCommand>,
    stabilizer: Option<LateralStabilizer>,
    /// The linearization the stabilizer was designed on.
    full_model: Option<LinearModel>,
    /// The stabilizer's design, in model units.
    lateral: Option<StabilizerDesign>,
}

/// Held commands for the plant commands the controller does not drive: on
/// JSBSim with exactly the lateral inputs left, the lateral LQR on the
/// host's linearization at the flown trim; otherwise held at trim.
fn hold_the_rest(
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
    let full = j.linearize_full(OperatingPoint {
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
            "lateral/directional LQR on [v p r phi b1 psi] -> [delta_lat delta_ped] of the host's linearization at {} (heading held)",
            s.trim_speed
        ),
        design.to_json(),
    ));
    Ok(Hold {
        held,
        stabilizer: Some(stabilizer),
        full_model: Some(full),
        lateral: Some(design),
    })
}

/// The scenario's limits, intersected with the host's command limits.
fn actuator_limits(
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

/// The log header: set-up and metadata records.
fn header(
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
