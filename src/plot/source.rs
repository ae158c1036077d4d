//! Where a plotted series' samples come from in a run log.
//!
//! A [`Source`] is resolved once per run and panel from the log's field
//! names ([`signal`]): a field of a frame channel (the error state
//! `x_err.<key>` of `/controller`, the prediction's `x.<key>`), or a command
//! of `/actuators` less its trim. It is then evaluated either on a whole
//! log in memory ([`Source::series`], for [`super::runs::figure`]) or frame
//! by frame ([`super::stream`]); both compute each value with
//! [`Source::value`], so the two paths give the same numbers.

use crate::log::{FrameChannel, RunData, RunMetadata, Series as Columns};
use std::f64::consts::PI;

/// A log's field names on the channels a figure reads.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub(crate) struct LogFields {
    pub actuators: Vec<String>,
    pub controller: Vec<String>,
    pub prediction: Vec<String>,
}

impl LogFields {
    /// The field names of a whole log in memory.
    pub fn of_run(run: &RunData) -> Self {
        LogFields {
            actuators: run.actuators.names.clone(),
            controller: run.controller.names.clone(),
            prediction: run.prediction.names.clone(),
        }
    }
}

/// How a command's trim is taken off.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Trim {
    /// Per frame, from this `/controller` field (`u_trim.<input>`).
    PerFrame(usize),
    /// The run's trim value (`heli.run` `trim.u`), 0 when it has none.
    Constant(f64),
}

/// Where one series' samples come from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Source {
    /// Field `field` of `channel`'s frames, times `scale`.
    Field {
        channel: FrameChannel,
        field: usize,
        scale: f64,
    },
    /// `/actuators` field `field` less its trim, times `scale`.
    Command {
        field: usize,
        trim: Trim,
        scale: f64,
    },
}

/// The plant's (solid) and the prediction's (dashed) source of one panel
/// key, where the log has them.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Signal {
    pub plant: Option<Source>,
    pub prediction: Option<Source>,
}

/// Whether an axis label's unit is radians or radians per second.
pub(crate) fn is_angular(y_label: &str) -> bool {
    y_label.ends_with("[rad]") || y_label.ends_with("[rad/s]")
}

/// The sources of panel key `key` (axis label `y_label`) in a log with
/// `fields` and `setup`. The plant is the error state `x_err.<key>`, else
/// the command sent for model input `key` (the plant field `<key>_<unit>`);
/// its trim comes per frame from `/controller` when `frames_paired` (the
/// log has as many `/controller` as `/actuators` frames) and the field is
/// there, else from the run's trim.
pub(crate) fn signal(
    fields: &LogFields,
    setup: &RunMetadata,
    key: &str,
    y_label: &str,
    degrees: bool,
    frames_paired: bool,
) -> Signal {
    let scale = if degrees && is_angular(y_label) {
        180.0 / PI
    } else {
        1.0
    };
    let position = |names: &[String], name: &str| names.iter().position(|n| n == name);
    let plant = match position(&fields.controller, &format!("x_err.{key}")) {
        Some(field) => Some(Source::Field {
            channel: FrameChannel::Controller,
            field,
            scale,
        }),
        None => {
            let prefix = format!("{key}_");
            setup
                .command_fields
                .iter()
                .find(|f| f.starts_with(&prefix))
                .and_then(|f| position(&fields.actuators, f))
                .map(|field| {
                    let trim = match position(&fields.controller, &format!("u_trim.{key}")) {
                        Some(t) if frames_paired => Trim::PerFrame(t),
                        _ => Trim::Constant(setup.trim.u.get(key).copied().unwrap_or(0.0)),
                    };
                    Source::Command { field, trim, scale }
                })
        }
    };
    let prediction = position(&fields.prediction, key).map(|field| Source::Field {
        channel: FrameChannel::Prediction,
        field,
        scale,
    });
    Signal { plant, prediction }
}

impl Source {
    /// The channel whose frames carry this source's samples (their times).
    pub fn channel(&self) -> FrameChannel {
        match self {
            Source::Field { channel, .. } => *channel,
            Source::Command { .. } => FrameChannel::Actuators,
        }
    }

    /// The plotted value of a logged value `v` whose trim is `trim` (0 for
    /// a field).
    pub fn value(&self, v: f64, trim: f64) -> f64 {
        match self {
            Source::Field { scale, .. } => v * scale,
            Source::Command { scale, .. } => (v - trim) * scale,
        }
    }

    /// The same command with the run's constant trim instead of the
    /// per-frame one; None for anything else.
    pub fn with_constant_trim(&self, setup: &RunMetadata, key: &str) -> Option<Source> {
        match *self {
            Source::Command {
                field,
                trim: Trim::PerFrame(_),
                scale,
            } => Some(Source::Command {
                field,
                trim: Trim::Constant(setup.trim.u.get(key).copied().unwrap_or(0.0)),
                scale,
            }),
            _ => None,
        }
    }

    /// The samples `(t_s, y)` of this source in a whole log.
    pub fn series(&self, run: &RunData) -> (Vec<f64>, Vec<f64>) {
        let columns: &Columns = run.series(self.channel());
        let (field, trims) = match *self {
            Source::Field { field, .. } => (field, None),
            Source::Command { field, trim, .. } => (
                field,
                match trim {
                    Trim::PerFrame(t) => Some(&run.controller.columns[t][..]),
                    Trim::Constant(_) => None,
                },
            ),
        };
        let constant = match self {
            Source::Command {
                trim: Trim::Constant(c),
                ..
            } => *c,
            _ => 0.0,
        };
        let y = columns.columns[field]
            .iter()
            .enumerate()
            // Per-frame trims are chosen only for as many trims as frames.
            .map(|(j, &v)| {
                let trim = trims.and_then(|t| t.get(j).copied());
                self.value(v, trim.unwrap_or(constant))
            })
            .collect();
        (columns.t_s.clone(), y)
    }
}
