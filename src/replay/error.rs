//! [`ReplayError`]: why a replay could not compare, each message naming the
//! model, signal or frame at fault.

use crate::log::LogError;
use crate::sim::fields::FieldError;
use crate::sim::linear::LinearError;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum ReplayError {
    #[error(transparent)]
    Log(#[from] LogError),
    #[error("the run log has no `heli.run` metadata to replay")]
    NoSetup,
    #[error(
        "the run log's `/controller` frames and the {against} are more than {lead_frames} frames \
         apart in the file; replay needs the channels interleaved frame by frame, as heli writes them"
    )]
    TooFarApart {
        against: &'static str,
        lead_frames: usize,
    },
    #[error("model `{model}` does not match the run log: {source}")]
    Mismatch { model: String, source: FieldError },
    #[error("the run log's trim (`heli.run` trim.u) has no value for model input `{input}`")]
    MissingTrim { input: String },
    #[error("model `{model}`: {source}")]
    Linear { model: String, source: LinearError },
    #[error("re-simulation of model `{model}` became non-finite at frame k = {k}")]
    Diverged { model: String, k: u64 },
}

impl ReplayError {
    /// Whether the log or the model given is at fault (exit 2), rather than
    /// the re-simulation failing (exit 3); a log that cannot be read is bad
    /// input.
    pub fn is_bad_input(&self) -> bool {
        !matches!(self, ReplayError::Diverged { .. })
    }
}
