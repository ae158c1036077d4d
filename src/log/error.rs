//! The one error type of the run log: everything the writer and reader can
//! fail with, each message carrying the offending path, value or record.

use std::path::{Path, PathBuf};
use thiserror::Error;

#[derive(Debug, Error)]
pub enum LogError {
    #[error("run log: {0}")]
    Input(#[from] crate::input::InputError),
    #[error("I/O error on run log {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("MCAP error on run log {path}: {source}")]
    Mcap {
        path: PathBuf,
        source: mcap::McapError,
    },
    #[error("{path} is not an MCAP file ({detail})")]
    NotMcap { path: PathBuf, detail: String },
    #[error(
        "{path} was written with log schema version {found}; this build reads up to version \
         {supported} (update heli to read it)"
    )]
    NewerSchema {
        path: PathBuf,
        found: u32,
        supported: u32,
    },
    #[error("{path} has no `{name}` metadata record, so it is not a heli run log (or it was cut short before its header)")]
    MissingMetadata { path: PathBuf, name: &'static str },
    #[error("{path}: metadata `{name}` is invalid: {detail}")]
    BadMetadata {
        path: PathBuf,
        name: &'static str,
        detail: String,
    },
    #[error("{path} is damaged: message {index} on {topic} is frame k = {found}, where frame k = {expected} was due ({what}); the frames of a channel follow one another from k = 0 without gaps or repeats")]
    Discontinuity {
        path: PathBuf,
        topic: String,
        index: usize,
        expected: u64,
        found: u64,
        what: String,
    },
    #[error("{path} is damaged: {detail}")]
    Damaged { path: PathBuf, detail: String },
    #[error("{path}: message {index} on {topic} is invalid: {detail}")]
    BadMessage {
        path: PathBuf,
        topic: String,
        index: usize,
        detail: String,
    },
    #[error("field name {name:?} in the {list} list is not allowed: {problem}")]
    BadFieldName {
        list: &'static str,
        name: String,
        problem: &'static str,
    },
    #[error("field {name:?} of {topic} cannot be logged as CDR (log schema 2): {problem}; log this run as JSON (`--log-encoding json`)")]
    NotCdr {
        topic: &'static str,
        name: String,
        problem: &'static str,
    },
    #[error(
        "run setup field `{field}` = {value} is not allowed (numbers must be finite, dt_s > 0)"
    )]
    BadSetup { field: String, value: f64 },
    #[error("{what} has {found} values, but the run header declares {expected}")]
    FieldCount {
        what: &'static str,
        expected: usize,
        found: usize,
    },
    #[error("time t_s = {t_s} of frame/event k = {k} is not a finite, non-negative time")]
    BadTime { k: u64, t_s: f64 },
    #[error("the run log {path} was already closed by an earlier error")]
    Closed { path: PathBuf },
    #[error("no space left on {dir} (writing run log {path})")]
    NoSpace { dir: PathBuf, path: PathBuf },
    #[error(
        "the run log {path} is gone: it was removed (or its directory was) while the run wrote it"
    )]
    Vanished { path: PathBuf },
}

impl LogError {
    /// An I/O error on the run log at `path`; a full disk says so and names
    /// the log's directory.
    pub(crate) fn io(path: &Path, source: std::io::Error) -> Self {
        if source.raw_os_error() == Some(libc::ENOSPC) {
            return Self::no_space(path);
        }
        LogError::Io {
            path: path.to_path_buf(),
            source,
        }
    }

    /// An MCAP writer error on the run log at `path`; its I/O errors as
    /// [`LogError::io`].
    pub(crate) fn mcap(path: &Path, source: mcap::McapError) -> Self {
        match source {
            mcap::McapError::Io(e) => Self::io(path, e),
            source => LogError::Mcap {
                path: path.to_path_buf(),
                source,
            },
        }
    }

    fn no_space(path: &Path) -> Self {
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        LogError::NoSpace {
            dir,
            path: path.to_path_buf(),
        }
    }
}
