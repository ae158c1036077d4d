//! [`ReplayError`]: why a replay could not compare, each message naming the
//! model, signal or frame at fault.

use crate::sim::fields::FieldError;
use crate::sim::linear::LinearError;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum ReplayError {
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
    /// the re-simulation failing (exit 3).
    pub fn is_bad_input(&self) -> bool {
        !matches!(self, ReplayError::Diverged { .. })
    }
}
