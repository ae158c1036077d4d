//! The host process: spawning `scripts/jsbsim_host.py` from the project
//! venv in a private socket directory, waiting for its `LISTENING` line,
//! keeping its last stderr lines for error messages, and making sure it
//! never outlives us (killed and reaped on drop).

use super::error::{LinkError, StderrTail};
use super::profile::{Profile, Stepping};
use crate::pyenv;
use std::collections::VecDeque;
use std::fmt;
use std::os::unix::fs::DirBuilderExt;
use std::path::{Path, PathBuf};
use std::process::{ExitStatus, Stdio};
use std::str::FromStr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tokio::io::{AsyncBufReadExt, BufReader};
use tokio::process::{Child, ChildStdout, Command};
use tokio::task::JoinHandle;

/// The host script, relative to the project root.
pub const HOST_SCRIPT: &str = "scripts/jsbsim_host.py";
/// The host's Python package (the plant, its trim and linearization),
/// beside [`HOST_SCRIPT`], which imports it from there.
pub const HOST_PACKAGE: &str = "plant";
/// The aircraft directory, relative to the project root.
pub const AIRCRAFT_DIR: &str = "aircraft";
/// The aircraft the project flies.
pub const DEFAULT_AIRCRAFT: &str = "xcell60";
/// The default integration step: 1 kHz, the rate the paper's controller
/// design assumes is fast enough to look continuous.
pub const DEFAULT_DT_S: f64 = 0.001;
/// Unix socket paths are limited to `sun_path` (108 bytes on Linux,
/// 104 on macOS), including the terminating NUL.
pub const MAX_SOCKET_PATH_BYTES: usize = 103;

/// A fault the host injects (tests only; see the protocol).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fault {
    pub mode: FaultMode,
    /// The step request (`k`) at which it fires.
    pub frame: u64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultMode {
    Exit,
    Hang,
    Garbage,
    Nan,
    Inf,
}

impl fmt::Display for Fault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let mode = match self.mode {
            FaultMode::Exit => "exit",
            FaultMode::Hang => "hang",
            FaultMode::Garbage => "garbage",
            FaultMode::Nan => "nan",
            FaultMode::Inf => "inf",
        };
        write!(f, "{mode}@{}", self.frame)
    }
}

impl FromStr for Fault {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let (mode, frame) = s
            .split_once('@')
            .ok_or_else(|| format!("fault {s:?} is not MODE@FRAME"))?;
        let mode = match mode {
            "exit" => FaultMode::Exit,
            "hang" => FaultMode::Hang,
            "garbage" => FaultMode::Garbage,
            "nan" => FaultMode::Nan,
            "inf" => FaultMode::Inf,
            other => {
                return Err(format!(
                    "unknown fault mode {other:?} (exit, hang, garbage, nan, inf)"
                ))
            }
        };
        let frame = frame
            .parse()
            .map_err(|_| format!("fault frame {frame:?} is not a frame number"))?;
        Ok(Fault { mode, frame })
    }
}

/// How to start the host.
#[derive(Debug, Clone)]
pub struct HostConfig {
    /// The venv's Python interpreter.
    pub python: PathBuf,
    /// The host script.
    pub script: PathBuf,
    /// The directory holding `<aircraft>/<aircraft>.xml`.
    pub aircraft_dir: PathBuf,
    pub aircraft: String,
    /// The frame (the controller's period).
    pub dt_s: f64,
    /// JSBSim steps per frame (JSBSim's step is `dt_s / substeps`).
    pub substeps: u32,
    pub profile: Profile,
    /// The host exits after this long without a request (its default: 60 s).
    pub idle_timeout_s: Option<f64>,
    pub fault: Option<Fault>,
    /// How long to wait for the `LISTENING` line (Python start-up, JSBSim
    /// model load; generous because the machine may be loaded).
    pub startup_timeout: Duration,
    /// How many of the host's last stderr lines to keep for errors.
    pub stderr_lines: usize,
    /// Poll the socket briefly before sleeping, on both sides (client:
    /// the session's `SPIN`; host: `--spin-us`). Both polls yield between
    /// tries, so a host and its client on one core hand it over at once;
    /// right while the concurrent lockstep runs are no more than the cores,
    /// wrong beyond (the spinners then steal each other's time): batches
    /// ask [`spin_suits`].
    pub spin: bool,
}

impl HostConfig {
    /// Flies `profile` with frames and JSBSim steps of `stepping`.
    pub fn set_plant(&mut self, profile: Profile, stepping: Stepping) {
        self.profile = profile;
        self.dt_s = stepping.frame_dt_s();
        self.substeps = stepping.substeps();
    }

    /// The project's host in the project's venv (creating the venv if
    /// needed), at the default aircraft and step, ideal profile (what
    /// callers that name no profile flew before profiles existed).
    pub fn from_project() -> Result<Self, LinkError> {
        let env = pyenv::ensure()?;
        let root = env.root();
        Ok(HostConfig {
            python: env.python(),
            script: root.join(HOST_SCRIPT),
            aircraft_dir: root.join(AIRCRAFT_DIR),
            aircraft: DEFAULT_AIRCRAFT.to_string(),
            dt_s: DEFAULT_DT_S,
            substeps: 1,
            profile: Profile::Ideal,
            idle_timeout_s: None,
            fault: None,
            startup_timeout: Duration::from_secs(30),
            stderr_lines: 40,
            spin: true,
        })
    }
}

/// Environment variables that cap numpy's BLAS threads in the host at one.
const BLAS_THREAD_VARS: [&str; 3] = ["OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"];

/// The host's poll before it sleeps, when [`HostConfig::spin`] is on:
/// longer than the client takes between a reply and its next request, so
/// the host does not pay a wake-up per frame (`heli bench link`; figures
/// in the README).
pub const HOST_SPIN_US: u32 = 200;

/// Whether `workers` concurrent lockstep runs should poll
/// ([`HostConfig::spin`]): while they are no more than the cores. On the
/// 2-core machine two sweep workers fly faster polling than sleeping, and
/// three slower (`heli bench sweep`, figures in the README).
pub fn spin_suits(workers: usize) -> bool {
    workers <= std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// A private directory (mode 0700) for the socket, removed on drop.
#[derive(Debug)]
struct PrivateDir(PathBuf);

impl PrivateDir {
    fn create() -> Result<Self, LinkError> {
        static COUNTER: AtomicU64 = AtomicU64::new(0);
        let base = std::env::temp_dir();
        let mut last_err = None;
        // A name collision (another process, a stale directory) is retried
        // with the next counter value; the cap keeps it from looping.
        for _ in 0..16 {
            let nanos = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0, |d| d.subsec_nanos());
            let n = COUNTER.fetch_add(1, Ordering::Relaxed);
            let path = base.join(format!("heli-link-{}-{n}-{nanos:x}", std::process::id()));
            match std::fs::DirBuilder::new().mode(0o700).create(&path) {
                Ok(()) => return Ok(PrivateDir(path)),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    last_err = Some((path, e))
                }
                Err(source) => return Err(LinkError::TempDir { path, source }),
            }
        }
        let (path, source) = last_err.expect("the loop ran at least once");
        Err(LinkError::TempDir { path, source })
    }
}

impl Drop for PrivateDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A running host. Dropping it kills and reaps the process and removes the
/// socket directory.
#[derive(Debug)]
pub struct Host {
    child: Child,
    socket: PathBuf,
    stderr: Arc<Mutex<VecDeque<String>>>,
    stderr_task: Option<JoinHandle<()>>,
    /// Held open so that a stray print in the host cannot die of SIGPIPE.
    _stdout: BufReader<ChildStdout>,
    _dir: PrivateDir,
}

impl Host {
    /// Starts the host and waits for its `LISTENING unix:PATH` line.
    pub async fn spawn(config: &HostConfig) -> Result<Host, LinkError> {
        if !config.script.is_file() {
            return Err(LinkError::NoScript(config.script.clone()));
        }
        let dir = PrivateDir::create()?;
        let socket = dir.0.join("host.sock");
        if socket.as_os_str().len() > MAX_SOCKET_PATH_BYTES {
            return Err(LinkError::SocketPathTooLong(socket));
        }
        let mut cmd = Command::new(&config.python);
        cmd.arg(&config.script)
            .arg("--socket")
            .arg(&socket)
            .arg("--aircraft-dir")
            .arg(&config.aircraft_dir)
            .arg("--aircraft")
            .arg(&config.aircraft)
            .arg("--dt")
            .arg(format!("{:?}", config.dt_s))
            .arg("--substeps")
            .arg(config.substeps.to_string())
            .arg("--profile")
            .arg(config.profile.as_str());
        if let Some(idle) = config.idle_timeout_s {
            cmd.arg("--idle-timeout").arg(format!("{idle:?}"));
        }
        if config.spin {
            cmd.arg("--spin-us").arg(HOST_SPIN_US.to_string());
        }
        if let Some(fault) = config.fault {
            cmd.arg("--fault").arg(fault.to_string());
        }
        // numpy's OpenBLAS starts a thread per core that busy-waits after
        // each call; the host's matrices are tiny (trim, linearization), and
        // those threads would take the cores the lockstep loop runs on.
        for var in BLAS_THREAD_VARS {
            cmd.env(var, "1");
        }
        cmd.stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .kill_on_drop(true);
        if let Some(root) = config.script.parent().and_then(Path::parent) {
            cmd.current_dir(root);
        }
        let mut child = cmd.spawn().map_err(|source| LinkError::Spawn {
            program: config.python.clone(),
            source,
        })?;
        let stdout = child.stdout.take().expect("stdout is piped");
        let stderr_pipe = child.stderr.take().expect("stderr is piped");
        let stderr = Arc::new(Mutex::new(VecDeque::new()));
        let stderr_task = tokio::spawn(keep_tail(
            stderr_pipe,
            Arc::clone(&stderr),
            config.stderr_lines,
        ));
        let mut host = Host {
            child,
            socket,
            stderr,
            stderr_task: Some(stderr_task),
            _stdout: BufReader::new(stdout),
            _dir: dir,
        };
        host.await_listening(config.startup_timeout).await?;
        Ok(host)
    }

    async fn await_listening(&mut self, limit: Duration) -> Result<(), LinkError> {
        const OP: &str = "start-up";
        let mut line = String::new();
        let read = tokio::time::timeout(limit, self._stdout.read_line(&mut line)).await;
        match read {
            Err(_) => Err(LinkError::Timeout {
                op: OP,
                after: limit,
                stderr: self.stderr_tail(),
            }),
            Ok(Err(source)) => Err(LinkError::Io { op: OP, source }),
            Ok(Ok(0)) => Err(self.exit_error(OP).await),
            Ok(Ok(_)) => {
                let wanted = format!("LISTENING unix:{}", self.socket.display());
                if line.trim_end() == wanted {
                    Ok(())
                } else {
                    Err(LinkError::BadListening {
                        line: line.trim_end().to_string(),
                        stderr: self.stderr_tail(),
                    })
                }
            }
        }
    }

    /// The host's process id (None once it has been waited for).
    pub fn pid(&self) -> Option<u32> {
        self.child.id()
    }

    /// The socket the host listens on.
    pub fn socket(&self) -> &Path {
        &self.socket
    }

    /// The host's last stderr lines so far.
    pub fn stderr_tail(&self) -> StderrTail {
        let lines = self
            .stderr
            .lock()
            .map(|q| q.iter().cloned().collect())
            .unwrap_or_default();
        StderrTail(lines)
    }

    /// Waits up to `limit` for the host to exit by itself.
    pub async fn wait_exit(&mut self, limit: Duration) -> Option<ExitStatus> {
        let status = tokio::time::timeout(limit, self.child.wait())
            .await
            .ok()?
            .ok()?;
        // The exit closes stderr; let the reader take in the last lines
        // (the host's dying words are the useful ones).
        if let Some(task) = self.stderr_task.take() {
            let _ = tokio::time::timeout(Duration::from_millis(500), task).await;
        }
        Some(status)
    }

    /// The error for a host that stopped talking during `op`: `HostExited`
    /// with its status if it exits soon, else `Disconnected`.
    pub async fn exit_error(&mut self, op: &'static str) -> LinkError {
        // A closed pipe or socket usually means the process is exiting;
        // give it a moment to be reaped.
        match self.wait_exit(Duration::from_secs(2)).await {
            Some(status) => LinkError::HostExited {
                op,
                status,
                stderr: self.stderr_tail(),
            },
            None => LinkError::Disconnected {
                op,
                stderr: self.stderr_tail(),
            },
        }
    }
}

impl Drop for Host {
    fn drop(&mut self) {
        if let Ok(Some(_)) = self.child.try_wait() {
            return;
        }
        let _ = self.child.start_kill();
        // Reap here rather than leave a zombie to whichever runtime is
        // left: SIGKILL takes effect within milliseconds, and the cap keeps
        // drop from ever hanging.
        for _ in 0..200 {
            match self.child.try_wait() {
                Ok(None) => std::thread::sleep(Duration::from_millis(5)),
                _ => return,
            }
        }
    }
}

/// The most bytes of one host stderr line kept; the rest of a longer line
/// is drained and dropped, so the tail's memory is bounded by
/// `stderr_lines` × this whatever the host writes.
pub const STDERR_LINE_KEPT_BYTES: usize = 1000;

/// Reads the host's stderr line by line, keeping the last `keep` lines,
/// each cut to [`STDERR_LINE_KEPT_BYTES`]. Bytes, not text: a non-UTF-8
/// line must not stop the draining, or a chatty host would block on a full
/// pipe.
async fn keep_tail<R: tokio::io::AsyncRead + Unpin>(
    pipe: R,
    tail: Arc<Mutex<VecDeque<String>>>,
    keep: usize,
) {
    let push = |line: &[u8], cut: bool| {
        if let Ok(mut q) = tail.lock() {
            if q.len() >= keep.max(1) {
                q.pop_front();
            }
            let mut text = String::from_utf8_lossy(line).trim_end().to_string();
            if cut {
                text.push_str(" ... (line cut)");
            }
            q.push_back(text);
        }
    };
    let mut reader = BufReader::new(pipe);
    let mut line = Vec::new();
    let mut cut = false;
    loop {
        let (used, line_end) = match reader.fill_buf().await {
            Ok([]) | Err(_) => {
                if !line.is_empty() {
                    push(&line, cut);
                }
                return;
            }
            Ok(buf) => {
                let end = buf.iter().position(|&b| b == b'\n');
                let piece = &buf[..end.unwrap_or(buf.len())];
                let room = STDERR_LINE_KEPT_BYTES.saturating_sub(line.len());
                line.extend_from_slice(&piece[..piece.len().min(room)]);
                cut |= piece.len() > room;
                (end.map_or(buf.len(), |e| e + 1), end.is_some())
            }
        };
        reader.consume(used);
        if !line_end {
            continue;
        }
        push(&line, cut);
        line.clear();
        cut = false;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_stderr_tail_keeps_few_short_lines_of_a_flood() {
        let tail = Arc::new(Mutex::new(VecDeque::new()));
        let mut input = vec![b'x'; 5 * 1024 * 1024];
        input.extend_from_slice(b"\nlast words\n");
        let rt = tokio::runtime::Builder::new_current_thread()
            .build()
            .unwrap();
        rt.block_on(keep_tail(&input[..], Arc::clone(&tail), 3));
        let q = tail.lock().unwrap();
        assert_eq!(q.len(), 2);
        assert!(q[0].len() < STDERR_LINE_KEPT_BYTES + 20, "{}", q[0].len());
        assert!(q[0].ends_with("(line cut)"));
        assert_eq!(q[1], "last words");
    }

    #[test]
    fn faults_parse_and_print() {
        let f: Fault = "hang@12".parse().unwrap();
        assert_eq!(
            f,
            Fault {
                mode: FaultMode::Hang,
                frame: 12
            }
        );
        assert_eq!(f.to_string(), "hang@12");
        assert!("hang".parse::<Fault>().is_err());
        assert!("sleep@1".parse::<Fault>().is_err());
        assert!("exit@-1".parse::<Fault>().is_err());
    }

    #[test]
    fn the_socket_directory_is_private_and_removed() {
        use std::os::unix::fs::PermissionsExt;
        let dir = PrivateDir::create().unwrap();
        let path = dir.0.clone();
        let mode = std::fs::metadata(&path).unwrap().permissions().mode();
        assert_eq!(mode & 0o777, 0o700);
        drop(dir);
        assert!(!path.exists());
    }
}
