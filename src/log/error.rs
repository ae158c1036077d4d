//! The one error type of the run log: everything the writer and reader can
//! fail with, each message carrying the offending path, value or record.

use std::path::PathBuf;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum LogError {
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
    #[error("the run log writer thread for {path} stopped: {detail}")]
    WriterThread { path: PathBuf, detail: String },
    #[error("the run log {path} was already closed by an earlier error")]
    Closed { path: PathBuf },
}
