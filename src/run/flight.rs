//! One run of a prepared scenario ([`Prepared::fly`]): open the MCAP log with the header and the
//! set-up events [`super::prepare`] made, step in lockstep
//! ([`crate::sim::runner`]) with the limit-cycle watch and the recorder,
//! and close the log with the reason the run ended.
//!
//! A failure *before* the first frame is a [`FlightError`] (no log, or a
//! log closed with reason `error`). Once frames fly, every ending is a
//! [`FlightReport`] whose `stop` says why: `completed`, `diverged` (the
//! runner's NaN/attitude/speed check), `host_exited`, `timeout`, `error`
//! (a malformed packet, a log failure) or `interrupted` (Ctrl-C). The log
//! always ends with that `stop` event. A run that flew to its end but kept
//! a limit cycle ([`super::watch`]) ends `limit_cycle`.

use super::interrupt::Interrupted;
use super::log_name::log_path;
use super::plant::FlownPlant;
use super::preflight::{Preflight, PreflightError};
use super::prepare::Prepared;
use super::recorder::LogRecorder;
use super::resolve::ResolveError;
use super::stabilizer::StabilizerError;
use super::watch::Watch;
use crate::link::{Fault, LinkError, PlantPerturbation, Timeouts};
use crate::log::schema::{Level, StopKind};
use crate::log::{LogCompression, LogEncoding, LogError, LogOptions, RunLogWriter};
use crate::sim::closed_loop::StateNrmse;
use crate::sim::delayed::DelayedPlant;
use crate::sim::law::LawError;
use crate::sim::limit_cycle::LimitCycle;
use crate::sim::metrics::Metrics;
use crate::sim::runner::{run, PlantError, PredictionError, RunError, StopReason};
use crate::units::PhysUnit;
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
            // A name the encoding cannot carry is the run's, not the disk's.
            FlightError::Log(e) => matches!(e, LogError::NotCdr { .. }),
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
    /// [`HostConfig::spin`]); `fly_all` and sweeps turn it off for more
    /// concurrent runs than cores ([`crate::link::spin_suits`]).
    pub spin: bool,
    /// How the logs are written.
    pub log_format: LogFormat,
    /// What the preflight check does before the first frame.
    pub preflight: PreflightPolicy,
}

/// How a flight's log is written (see [`crate::log::writer`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LogFormat {
    /// The chunk compression; None: the plant's default.
    pub compression: Option<LogCompression>,
    pub encoding: LogEncoding,
}

/// What a flight does with its preflight check ([`super::preflight`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PreflightPolicy {
    /// Refuse to fly an unstable law ([`FlightError::Unstable`]): `heli run`.
    Refuse,
    /// Check and report ([`FlightReport::preflight`]), fly whatever it
    /// says; a law the check cannot bind is a warning, not an error. The
    /// default: validations and the study fly unstable laws on purpose
    /// (margin trials, the paper's designs on JSBSim). Sweeps skip it,
    /// since their records do not carry it.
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
            log_format: LogFormat::default(),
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
    /// Whether the plant may fly another run after a reset: not after a
    /// host failure or an error, and not after a non-finite state (a
    /// JSBSim that went NaN may hold it in what a reset does not set, and
    /// would pass it to the next run).
    pub plant_reusable: bool,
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

impl Prepared<'_> {
    /// Flies one run: a log in `log_dir` (none when None), written as
    /// `format` says.
    pub fn fly(
        &mut self,
        log_dir: Option<&Path>,
        format: LogFormat,
    ) -> Result<FlightReport, FlightError> {
        if super::interrupt::requested() {
            return Err(Interrupted.into());
        }
        let scenario = &self.scenario;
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
                if let Some(c) = format.compression {
                    log_options.compression = c;
                }
                log_options.encoding = format.encoding;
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
        let plant_reusable =
            matches!(&result, Ok(s) if !matches!(s.stop, StopReason::NonFinite { .. }));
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
            plant_reusable,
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
