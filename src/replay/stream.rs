//! The replay of one log in a single streaming pass ([`replay_log`]): the
//! log's frames go to a [`FrameSink`] that pairs the plant's error states
//! (`/controller` `x_err`) with the logged predictions (open loop, and closed
//! loop when the log has it) and, with a model, with its re-simulation
//! stepped on each `/actuators` frame, accumulating
//! the errors as frames pair. Nothing is kept per frame: memory is the
//! reader's (one chunk, see `crate::log::reader`) plus at most
//! [`MAX_LEAD_FRAMES`](super::MAX_LEAD_FRAMES) unpaired frames per
//! comparison, whatever the log's length.

use super::compare::StateError;
use super::error::ReplayError;
use super::paired::{Compared, Pairing};
use super::resim::{logged_design_model, Resim};
use super::{default_delay_frames, Against, Comparison};
use crate::log::{stream_run, Frame, FrameChannel, FrameSink, LogStart, RunInfo};
use crate::model::LinearModel;
use crate::sim::fields::parse_field;
use crate::units::PhysUnit;
use std::path::Path;

/// A replayed log: what it holds but its frames, and the comparisons.
#[derive(Debug, Clone)]
pub struct Replayed {
    pub info: RunInfo,
    /// The logged (open-loop) prediction first, then the model's
    /// re-simulation, then the logged closed-loop prediction when the log
    /// has one (log schema 1.3 on).
    pub comparisons: Vec<Comparison>,
}

/// Replays the log at `path`: its plant error states against the logged
/// prediction and, with `model`, against `model` re-simulated with an input
/// delay of `delay_frames` (default: the run's prediction delay,
/// [`default_delay_frames`]).
pub fn replay_log(
    path: &Path,
    model: Option<&LinearModel>,
    delay_frames: Option<usize>,
) -> Result<Replayed, ReplayError> {
    let mut sink = Replay {
        model,
        delay_frames,
        active: None,
        failure: None,
    };
    let info = stream_run(path, &mut sink)?;
    if let Some(e) = sink.failure {
        return Err(e);
    }
    let Some(active) = sink.active else {
        // A log the reader accepts has started its sink.
        return Err(ReplayError::NoSetup);
    };
    let mut comparisons = vec![active.prediction.finish()?];
    if let Some(m) = active.model {
        comparisons.push(m.comparing.finish()?);
    }
    if let (Some(c), true) = (active.closed_loop, active.closed_loop_seen) {
        comparisons.push(c.finish()?);
    }
    Ok(Replayed { info, comparisons })
}

/// One comparison in progress.
struct Comparing {
    against: Against,
    model: Option<String>,
    delay_frames: Option<usize>,
    pairing: Pairing,
}

impl Comparing {
    fn finish(self) -> Result<Comparison, ReplayError> {
        if self.pairing.lost() {
            return Err(ReplayError::TooFarApart {
                against: self.against.name(),
                lead_frames: super::MAX_LEAD_FRAMES,
            });
        }
        let (frames, states): (usize, Vec<StateError>) = self.pairing.finish();
        Ok(Comparison {
            against: self.against,
            model: self.model,
            delay_frames: self.delay_frames,
            frames,
            states,
        })
    }
}

struct ModelRun {
    resim: Resim,
    comparing: Comparing,
}

struct Active {
    prediction: Comparing,
    model: Option<ModelRun>,
    /// None when the run logs no prediction states.
    closed_loop: Option<Comparing>,
    /// Whether a `/linear/closed_loop` frame was read: a log older than
    /// schema 1.3 has the prediction's states but not the channel.
    closed_loop_seen: bool,
}

struct Replay<'m> {
    model: Option<&'m LinearModel>,
    delay_frames: Option<usize>,
    active: Option<Active>,
    /// The re-simulation failed; later frames are not compared.
    failure: Option<ReplayError>,
}

/// The states of `others` (log model-state names) that the controller's
/// `x_err` has, with their units: a name's own suffix, else the logged
/// design model's unit (the logged model states are plain `u`, `w`, ...).
fn compared(start: &LogStart<'_>, others: &[String]) -> Vec<Compared> {
    let truth = start.fields(FrameChannel::Controller);
    let design = logged_design_model(start.setup, start.models);
    others
        .iter()
        .enumerate()
        .filter_map(|(other, name)| {
            let key = format!("x_err.{name}");
            let truth = truth.iter().position(|f| *f == key)?;
            let unit: Option<PhysUnit> = parse_field(name).map(|(_, u)| u).or_else(|| {
                design
                    .as_ref()?
                    .states
                    .iter()
                    .find(|s| &s.name == name)
                    .map(|s| s.unit)
            });
            Some(Compared {
                name: name.clone(),
                unit,
                truth,
                other,
            })
        })
        .collect()
}

impl FrameSink for Replay<'_> {
    fn start(&mut self, start: &LogStart<'_>) {
        let prediction = Comparing {
            against: Against::Prediction,
            model: None,
            delay_frames: None,
            pairing: Pairing::new(compared(start, start.fields(FrameChannel::Prediction))),
        };
        let model = match self.model {
            None => None,
            Some(model) => {
                let delay = self
                    .delay_frames
                    .unwrap_or_else(|| default_delay_frames(start.setup, start.scenario));
                match Resim::new(start, model, delay) {
                    Ok(resim) => {
                        let mut pairing = Pairing::new(compared(start, resim.names()));
                        pairing.push_other(resim.state());
                        Some(ModelRun {
                            comparing: Comparing {
                                against: Against::Model,
                                model: Some(model.name.clone()),
                                delay_frames: Some(delay),
                                pairing,
                            },
                            resim,
                        })
                    }
                    Err(e) => {
                        self.failure = Some(e);
                        None
                    }
                }
            }
        };
        let closed_loop_fields = start.fields(FrameChannel::ClosedLoop);
        let closed_loop = (!closed_loop_fields.is_empty()).then(|| Comparing {
            against: Against::ClosedLoop,
            model: None,
            delay_frames: None,
            pairing: Pairing::new(compared(start, closed_loop_fields)),
        });
        self.active = Some(Active {
            prediction,
            model,
            closed_loop,
            closed_loop_seen: false,
        });
    }

    fn frame(&mut self, channel: FrameChannel, frame: &Frame<'_>) {
        let Some(active) = self.active.as_mut() else {
            return;
        };
        match channel {
            FrameChannel::Controller => {
                active
                    .prediction
                    .pairing
                    .push_truth(frame.t_s, frame.values);
                if let Some(m) = active.model.as_mut() {
                    m.comparing.pairing.push_truth(frame.t_s, frame.values);
                }
                if let Some(c) = active.closed_loop.as_mut() {
                    c.pairing.push_truth(frame.t_s, frame.values);
                }
            }
            FrameChannel::Prediction => active.prediction.pairing.push_other(frame.values),
            FrameChannel::ClosedLoop => {
                active.closed_loop_seen = true;
                if let Some(c) = active.closed_loop.as_mut() {
                    c.pairing.push_other(frame.values);
                }
            }
            FrameChannel::Actuators => {
                if self.failure.is_some() {
                    return;
                }
                if let Some(m) = active.model.as_mut() {
                    match m.resim.step(frame.k, frame.values) {
                        Ok(true) => m.comparing.pairing.push_other(m.resim.state()),
                        Ok(false) => {}
                        Err(e) => self.failure = Some(e),
                    }
                }
            }
            FrameChannel::Plant | FrameChannel::Measured => {}
        }
    }

    fn wants(&self, channel: FrameChannel, field: &str) -> bool {
        match channel {
            // Of the controller's view only the error states are compared.
            FrameChannel::Controller => field.starts_with("x_err."),
            FrameChannel::Prediction | FrameChannel::ClosedLoop => true,
            FrameChannel::Actuators => self.model.is_some(),
            FrameChannel::Plant | FrameChannel::Measured => false,
        }
    }
}
