//! The link's error type: every way talking to the host can fail, each
//! carrying what a user needs to see (the host's exit status and its last
//! stderr lines, the operation that timed out and after how long, the bad
//! line).

use super::frame::PacketError;
use super::protocol::ErrorCode;
use crate::pyenv::PyEnvError;
use std::fmt;
use std::path::PathBuf;
use std::process::ExitStatus;
use std::time::Duration;
use thiserror::Error;

/// The last lines the host wrote to stderr, oldest first.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct StderrTail(pub Vec<String>);

impl fmt::Display for StderrTail {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.0.is_empty() {
            return f.write_str("\n  (the host wrote nothing to stderr)");
        }
        f.write_str("\n  host stderr (last lines):")?;
        for line in &self.0 {
            write!(f, "\n  | {line}")?;
        }
        Ok(())
    }
}

/// Errors from starting or talking to the JSBSim host.
#[derive(Debug, Error)]
pub enum LinkError {
    #[error("cannot prepare the Python environment: {0}")]
    PyEnv(#[from] PyEnvError),
    #[error("the host script {0} does not exist")]
    NoScript(PathBuf),
    #[error("cannot create the private socket directory {path}: {source}")]
    TempDir {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("the socket path {0} is too long for a Unix socket (limit {limit} bytes); set TMPDIR to a shorter directory", limit = super::host::MAX_SOCKET_PATH_BYTES)]
    SocketPathTooLong(PathBuf),
    #[error("cannot start the host `{program}`: {source}")]
    Spawn {
        program: PathBuf,
        source: std::io::Error,
    },
    #[error("the host's first stdout line is {line:?}, expected `LISTENING unix:PATH`{stderr}")]
    BadListening { line: String, stderr: StderrTail },
    #[error("the host exited with {status} during {op}{stderr}")]
    HostExited {
        op: &'static str,
        status: ExitStatus,
        stderr: StderrTail,
    },
    #[error("the host closed the connection during {op} but has not exited{stderr}")]
    Disconnected {
        op: &'static str,
        stderr: StderrTail,
    },
    #[error("no reply to {op} within {after:?}; the host is stuck or overloaded{stderr}")]
    Timeout {
        op: &'static str,
        after: Duration,
        stderr: StderrTail,
    },
    #[error("the host's reply to {op} is not valid ({problem}): {line:?}")]
    Garbage {
        op: &'static str,
        problem: String,
        /// The bad line, truncated to [`GARBAGE_SHOWN_BYTES`].
        line: String,
    },
    #[error("the host refused {op}: {code}: {message}")]
    Remote {
        op: &'static str,
        code: ErrorCode,
        message: String,
    },
    #[error("the host speaks an incompatible protocol: {0}")]
    Handshake(String),
    #[error("cannot send {op}: {source}")]
    Command {
        op: &'static str,
        source: PacketError,
    },
    #[error("I/O error during {op}: {source}")]
    Io {
        op: &'static str,
        source: std::io::Error,
    },
    #[error("the link is unusable after an earlier failure ({0}); start a new session")]
    Unusable(String),
    /// A request made when the lockstep order does not allow it (the
    /// caller's mistake, not the host's).
    #[error("{op} out of turn: {why}")]
    OutOfTurn { op: &'static str, why: &'static str },
    #[error("cannot start the async runtime for the link: {0}")]
    Runtime(std::io::Error),
}

/// How much of a bad line an error shows.
pub const GARBAGE_SHOWN_BYTES: usize = 200;

/// A bad line, made printable and cut to [`GARBAGE_SHOWN_BYTES`].
pub(crate) fn shown_line(line: &[u8]) -> String {
    let cut = &line[..line.len().min(GARBAGE_SHOWN_BYTES)];
    let mut s = String::from_utf8_lossy(cut).trim_end().to_string();
    if line.len() > GARBAGE_SHOWN_BYTES {
        s.push_str("...");
    }
    s
}

impl LinkError {
    /// Whether the host refused a value that came from the user (a speed
    /// outside its range, a bad offset name), as opposed to a failure.
    pub fn is_bad_input(&self) -> bool {
        matches!(
            self,
            LinkError::Remote {
                code: ErrorCode::OutOfRange | ErrorCode::BadRequest,
                ..
            }
        )
    }

    /// Whether the byte stream may be out of step after this error, so the
    /// session must not be used again (a late reply would be read as the
    /// answer to the next request).
    pub(crate) fn breaks_link(&self) -> bool {
        matches!(
            self,
            LinkError::HostExited { .. }
                | LinkError::Disconnected { .. }
                | LinkError::Timeout { .. }
                | LinkError::Io { .. }
        )
    }
}
