//! One lockstep session with the JSBSim host: the handshake, the control
//! plane (trim, linearize, reset, bench, bye) and the per-frame step,
//! whole or in two halves so that the caller can work while the host steps.
//!
//! Every exchange is one request and one reply (a JSON line, or for the
//! step a binary frame: [`super::frame`]), each under a timeout. After a
//! failure that may leave the byte stream out of step (a timeout, a dead
//! host, an I/O error) the session refuses further use rather than misread
//! a late reply as the answer to a new request.
//!
//! A reply's timeout measures the host's silence, not the client's own
//! suspension: the wait runs in slices of [`SILENCE_SLICE`], and a slice
//! that took longer than planned (heli was stopped by SIGSTOP or Ctrl-Z,
//! or not scheduled) counts only its planned length, after which the socket
//! is read again. A reply that arrived while heli was stopped is therefore
//! read, not timed out.
//!
//! The step is the hot path: the request is encoded into a reused buffer
//! and sent with one write, the reply is read into a reused buffer and
//! parsed into a reused [`State`], so a frame allocates nothing.

use super::error::{shown_line, LinkError};
use super::frame::{encode_step, message_end, parse_step_reply};
use super::host::{Host, HostConfig};
use super::perturbation::PlantPerturbation;
use super::protocol::{
    BenchReply, ByeReply, Commands, ErrorCode, ErrorReply, HelloReply, LinearizeReply, Request,
    ResetReply, State, TrimReply, TrimRequest, WindReply, COMMAND_FIELDS, PROTOCOL_VERSION,
    REQUIRED_STATE_FIELDS,
};
use serde::de::DeserializeOwned;
use std::collections::BTreeMap;
use std::process::ExitStatus;
use std::time::{Duration, Instant};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::unix::{OwnedReadHalf, OwnedWriteHalf};
use tokio::net::UnixStream;

/// The client name sent in `hello`.
pub const CLIENT_NAME: &str = concat!("heli/", env!("CARGO_PKG_VERSION"));

/// How long a request polls for its reply before sleeping in epoll. Long
/// enough to cover a host step of the ideal profile, short enough that a
/// slow reply (trim, linearize) costs only this much extra CPU. The poll
/// makes its own `recv(2)` ([`recv_now`]): looking only at epoll it never
/// saw a reply, and epoll's wake-up alone cost as much as the step
/// (`heli bench link`; figures in the README).
///
/// A step polls longer when its host takes longer: for up to
/// [`STEP_SPIN_FACTOR`] times the last step's reply time, between `SPIN`
/// and [`STEP_SPIN_MAX`]. A frame of several JSBSim steps (the realistic
/// profile's 10) takes the host more than `SPIN`, and a fixed poll then
/// gave up just before every reply and paid epoll's wake-up on each frame.
const SPIN: Duration = Duration::from_micros(50);

/// A step polls for up to this multiple of the last step's reply time:
/// room for the host's jitter from frame to frame.
const STEP_SPIN_FACTOR: u32 = 2;

/// The longest a step polls before sleeping, whatever the last reply took:
/// one slow frame (the host descheduled) costs at most this much CPU on
/// the next, and a host that is slow on every frame is not polled for.
const STEP_SPIN_MAX: Duration = Duration::from_millis(2);

/// The slice a reply is awaited in (module doc): short against every
/// timeout, long against a timer's cost.
pub const SILENCE_SLICE: Duration = Duration::from_millis(100);

/// Room made in the reply buffer before each read: a step reply (22 + 8
/// bytes per state field, 246 on `realistic`) or most control replies in
/// one read.
const READ_CHUNK: usize = 64 * 1024;

/// How long each kind of exchange may take.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timeouts {
    /// One step. A JSBSim frame costs tens of microseconds; seconds mean
    /// the host is stuck.
    pub frame: Duration,
    /// Hello, reset, bye.
    pub control: Duration,
    /// Trim, linearize and bench, which do real work in the host.
    pub work: Duration,
}

impl Default for Timeouts {
    fn default() -> Self {
        Timeouts {
            frame: Duration::from_secs(2),
            control: Duration::from_secs(10),
            work: Duration::from_secs(120),
        }
    }
}

/// A trim point as the host reported it, with the commands also in packet
/// order.
#[derive(Debug, Clone, PartialEq)]
pub struct HostTrim {
    pub reply: TrimReply,
    /// `reply.controls` in [`COMMAND_FIELDS`] order.
    pub commands: Commands,
}

/// A connected session (the handshake is done).
#[derive(Debug)]
pub struct Session {
    host: Host,
    reader: OwnedReadHalf,
    writer: OwnedWriteHalf,
    info: HelloReply,
    timeouts: Timeouts,
    out: Vec<u8>,
    /// The reply being received: a JSON line or a step frame.
    line: Vec<u8>,
    /// How much of `line` is known to hold no line end.
    scanned: usize,
    state: State,
    /// Why the session is unusable, once it is.
    broken: Option<String>,
    /// How long to poll for a reply before sleeping (see [`HostConfig::spin`]).
    spin: Duration,
    /// The frame number the host's reply to the step sent last will carry,
    /// and when that step was sent, until [`Session::receive_step`] reads it.
    step_in_flight: Option<(u64, Instant)>,
    /// How long the last step took from its send to its whole reply (the
    /// step's poll follows it, see [`SPIN`]).
    step_reply_time: Duration,
}

impl Session {
    /// Starts the host, connects and says hello. The host is checked to
    /// speak [`PROTOCOL_VERSION`], to step at `config.dt_s` and to send the
    /// required state fields and exactly the [`COMMAND_FIELDS`].
    pub async fn connect(config: &HostConfig, timeouts: Timeouts) -> Result<Session, LinkError> {
        let mut host = Host::spawn(config).await?;
        let stream = match UnixStream::connect(host.socket()).await {
            Ok(s) => s,
            Err(source) => {
                // Refused often means the host died right after LISTENING.
                return Err(match host.wait_exit(Duration::from_millis(200)).await {
                    Some(_) => host.exit_error("connect").await,
                    None => LinkError::Io {
                        op: "connect",
                        source,
                    },
                });
            }
        };
        let (read, writer) = stream.into_split();
        let mut session = Session {
            host,
            reader: read,
            writer,
            // Filled in by the hello below.
            info: HelloReply::default(),
            timeouts,
            out: Vec::with_capacity(256),
            line: Vec::with_capacity(READ_CHUNK),
            scanned: 0,
            state: State::with_fields(0),
            broken: None,
            spin: if config.spin { SPIN } else { Duration::ZERO },
            step_in_flight: None,
            step_reply_time: Duration::ZERO,
        };
        let hello: HelloReply = session
            .call(
                &Request::Hello {
                    protocol: PROTOCOL_VERSION,
                    client: CLIENT_NAME,
                },
                timeouts.control,
            )
            .await
            .map_err(|e| match e {
                // A host of another version refuses the hello (the
                // protocol): that is a mismatch, not the user's bad input.
                LinkError::Remote {
                    code: ErrorCode::BadRequest,
                    message,
                    ..
                } => LinkError::Handshake(format!(
                    "the host refused hello with protocol {PROTOCOL_VERSION}: {message}"
                )),
                other => other,
            })?;
        check_hello(&hello, config)?;
        session.state = State::with_fields(hello.state_fields.len());
        session.info = hello;
        Ok(session)
    }

    /// What the host announced in `hello`.
    pub fn info(&self) -> &HelloReply {
        &self.info
    }

    /// Index of a state field (e.g. `"theta_rad"`) in [`State::x`].
    pub fn state_index(&self, name: &str) -> Option<usize> {
        self.info.state_fields.iter().position(|f| f == name)
    }

    /// The host's process id (for benches that read its CPU clock).
    pub fn host_pid(&self) -> Option<u32> {
        self.host.pid()
    }

    /// The host's last stderr lines (diagnostics, e.g. trim progress).
    pub fn stderr_tail(&self) -> super::error::StderrTail {
        self.host.stderr_tail()
    }

    /// Trims the aircraft; the trim becomes the host's operating point.
    pub async fn trim(&mut self, request: &TrimRequest) -> Result<HostTrim, LinkError> {
        let reply: TrimReply = self
            .call(&Request::Trim(request), self.timeouts.work)
            .await?;
        let mut commands = [0.0; 4];
        for (slot, name) in commands.iter_mut().zip(COMMAND_FIELDS) {
            *slot = *reply.controls.get(name).ok_or_else(|| LinkError::Garbage {
                op: "trim",
                problem: format!("`controls` has no {name}"),
                line: shown_line(&self.line),
            })?;
        }
        self.check_state_len("trim", reply.state.len())?;
        Ok(HostTrim { reply, commands })
    }

    /// Linearizes about the current trim.
    pub async fn linearize(&mut self) -> Result<LinearizeReply, LinkError> {
        self.call(&Request::Linearize, self.timeouts.work).await
    }

    /// Resets to the trim plus `offsets` (state field name, value), with
    /// the trim controls or `controls`; the frame counter restarts at 0.
    /// The plant is the nominal one.
    pub async fn reset(
        &mut self,
        offsets: &[(&str, f64)],
        controls: Option<&Commands>,
    ) -> Result<&State, LinkError> {
        self.reset_perturbed(offsets, controls, None).await
    }

    /// [`Session::reset`] onto the plant with `perturbation` (nominal if `None`).
    pub async fn reset_perturbed(
        &mut self,
        offsets: &[(&str, f64)],
        controls: Option<&Commands>,
        perturbation: Option<&PlantPerturbation>,
    ) -> Result<&State, LinkError> {
        let request = Request::Reset {
            perturbation,
            offsets: offsets.iter().copied().collect(),
            controls: controls.map(|c| {
                COMMAND_FIELDS
                    .iter()
                    .copied()
                    .zip(c.iter().copied())
                    .collect::<BTreeMap<_, _>>()
            }),
        };
        let reply: ResetReply = self.call(&request, self.timeouts.control).await?;
        self.check_state_len("reset", reply.state.len())?;
        if reply.k != 0 {
            return Err(LinkError::Garbage {
                op: "reset",
                problem: format!("frame counter is {}, expected 0", reply.k),
                line: shown_line(&self.line),
            });
        }
        self.state.k = 0;
        self.state.t_s = reply.t_s;
        self.state.x.copy_from_slice(&reply.state);
        Ok(&self.state)
    }

    /// Advances one frame: sends the commands for frame `k` (the frame
    /// whose state the caller has) and returns the state of frame `k + 1`.
    /// The same as [`Session::send_step`] then [`Session::receive_step`].
    pub async fn step(&mut self, k: u64, commands: &Commands) -> Result<&State, LinkError> {
        self.send_step(k, commands).await?;
        self.receive_step().await
    }

    /// The first half of [`Session::step`]: sends frame `k`'s commands and
    /// returns as soon as they are written, so that the caller can work
    /// (log the frame) while the host steps. Commands are saturated to the
    /// host's `command_limits` (the protocol puts saturation on the
    /// client); a non-finite command is an error. Until
    /// [`Session::receive_step`] collects the reply, every other request is
    /// refused as out of turn.
    pub async fn send_step(&mut self, k: u64, commands: &Commands) -> Result<(), LinkError> {
        const OP: &str = "step";
        self.usable(OP)?;
        let expected = k
            .checked_add(1)
            .ok_or_else(|| LinkError::Unusable("frame counter overflow".into()))?;
        let mut sent = *commands;
        for (c, [lo, hi]) in sent.iter_mut().zip(&self.info.command_limits) {
            // NaN passes through `clamp` and is rejected by the encoder.
            *c = c.clamp(*lo, *hi);
        }
        encode_step(&mut self.out, k, &sent)
            .map_err(|source| LinkError::Command { op: OP, source })?;
        self.send(OP, self.timeouts.frame).await?;
        self.step_in_flight = Some((expected, Instant::now()));
        Ok(())
    }

    /// The second half of [`Session::step`]: waits (under the frame
    /// timeout) for the state of the frame after the one
    /// [`Session::send_step`] sent.
    pub async fn receive_step(&mut self) -> Result<&State, LinkError> {
        const OP: &str = "step";
        let Some((expected, sent_at)) = self.step_in_flight.take() else {
            return Err(LinkError::OutOfTurn {
                op: OP,
                why: "no step was sent",
            });
        };
        self.unbroken()?;
        let spin_until = sent_at + step_poll(self.spin, self.step_reply_time);
        self.receive(OP, self.timeouts.frame, spin_until).await?;
        self.step_reply_time = sent_at.elapsed();
        if first_byte(&self.line) == Some(b'{') {
            return Err(self.error_reply(OP));
        }
        match parse_step_reply(&self.line, expected, &mut self.state) {
            Ok(()) => Ok(&self.state),
            Err(e) => Err(LinkError::Garbage {
                op: OP,
                problem: e.to_string(),
                line: shown_line(&self.line),
            }),
        }
    }

    /// The bare JSBSim step rate over `steps` frames, measured in the host.
    /// Leaves the simulation state unspecified: reset before stepping.
    pub async fn bench(&mut self, steps: u64) -> Result<BenchReply, LinkError> {
        self.call(&Request::Bench { steps }, self.timeouts.work)
            .await
    }

    /// Sets the body-axis wind (air velocity, m/s) from the next step on;
    /// returns it in NED as the host set it.
    pub async fn wind(&mut self, u_mps: f64, w_mps: f64) -> Result<WindReply, LinkError> {
        self.call(&Request::Wind { u_mps, w_mps }, self.timeouts.control)
            .await
    }

    /// Says goodbye and waits for the host to exit; returns its status.
    pub async fn bye(mut self) -> Result<ExitStatus, LinkError> {
        let _: ByeReply = self.call(&Request::Bye, self.timeouts.control).await?;
        match self.host.wait_exit(self.timeouts.control).await {
            Some(status) => Ok(status),
            None => Err(LinkError::Timeout {
                op: "exit after bye",
                after: self.timeouts.control,
                stderr: self.host.stderr_tail(),
            }),
        }
    }

    /// One control-plane exchange: the reply must be `{"op": <op>, "ok": true, ...}`
    /// or an error reply.
    async fn call<T: DeserializeOwned>(
        &mut self,
        request: &Request<'_>,
        limit: Duration,
    ) -> Result<T, LinkError> {
        let op = request.op();
        self.usable(op)?;
        self.out.clear();
        serde_json::to_writer(&mut self.out, request).expect("requests always serialize");
        self.out.push(b'\n');
        self.exchange(op, limit).await?;
        let garbage = |line: &[u8], problem: String| LinkError::Garbage {
            op,
            problem,
            line: shown_line(line),
        };
        let value: serde_json::Value =
            serde_json::from_slice(&self.line).map_err(|e| garbage(&self.line, e.to_string()))?;
        match (
            value.get("op").and_then(|v| v.as_str()),
            value.get("ok").and_then(|v| v.as_bool()),
        ) {
            (Some(o), Some(true)) if o == op => {
                serde_json::from_value(value).map_err(|e| garbage(&self.line, e.to_string()))
            }
            (Some("error"), Some(false)) => Err(self.error_reply(op)),
            _ => Err(garbage(
                &self.line,
                format!("expected {{\"op\":\"{op}\",\"ok\":true,...}}"),
            )),
        }
    }

    /// Sends `self.out` and reads one reply into `self.line`, each
    /// under `limit`. Failures that desynchronize the stream break the
    /// session.
    async fn exchange(&mut self, op: &'static str, limit: Duration) -> Result<(), LinkError> {
        self.send(op, limit).await?;
        let spin_until = Instant::now() + self.spin;
        self.receive(op, limit, spin_until).await
    }

    /// Writes `self.out`, under `limit`.
    async fn send(&mut self, op: &'static str, limit: Duration) -> Result<(), LinkError> {
        let write = self.writer.write_all(&self.out);
        let result = match tokio::time::timeout(limit, write).await {
            Ok(r) => r.map_err(|source| LinkError::Io { op, source }),
            Err(_) => Err(self.timeout(op, limit)),
        };
        self.settle(op, result).await
    }

    /// Reads one reply into `self.line`, polling for it until
    /// `spin_until` before sleeping; once the host has been silent for
    /// `limit` a timeout (module doc: the client's own suspension is not
    /// counted).
    async fn receive(
        &mut self,
        op: &'static str,
        limit: Duration,
        spin_until: Instant,
    ) -> Result<(), LinkError> {
        self.line.clear();
        self.scanned = 0;
        let mut silent = Duration::ZERO;
        let result = loop {
            let slice = limit.saturating_sub(silent).min(SILENCE_SLICE);
            let start = Instant::now();
            // A cancelled `read_reply` keeps what it read in `self.line`
            // (`read_buf` is cancel-safe), so the next slice goes on from there.
            match tokio::time::timeout(slice, self.read_reply(op, spin_until)).await {
                Ok(r) => break r,
                Err(_) => {
                    // Beyond the slice (and a half for timer lateness) the
                    // time was heli's own, not the host's.
                    silent += start.elapsed().min(slice + slice / 2);
                    if silent >= limit {
                        break Err(self.timeout(op, limit));
                    }
                }
            }
        };
        self.settle(op, result).await
    }

    fn timeout(&self, op: &'static str, after: Duration) -> LinkError {
        LinkError::Timeout {
            op,
            after,
            stderr: self.host.stderr_tail(),
        }
    }

    /// Names a dead host as the cause of a broken pipe, and marks the
    /// session broken when the failure may have left the stream out of step.
    async fn settle(
        &mut self,
        op: &'static str,
        result: Result<(), LinkError>,
    ) -> Result<(), LinkError> {
        let result = match result {
            Err(LinkError::Io { .. }) | Err(LinkError::Disconnected { .. }) => {
                Err(self.host.exit_error(op).await)
            }
            other => other,
        };
        if let Err(e) = &result {
            // A complete bad reply leaves the stream in step (one reply per
            // request); a cut one does not.
            if e.breaks_link() || message_end(&self.line, 0) != Ok(Some(self.line.len())) {
                self.broken = Some(e.to_string());
            }
        }
        result
    }

    async fn read_reply(&mut self, op: &'static str, spin_until: Instant) -> Result<(), LinkError> {
        if self.spin_for_reply(op, spin_until)? {
            return Ok(());
        }
        loop {
            if self.reply_complete(op)? {
                return Ok(());
            }
            self.line.reserve(READ_CHUNK);
            let n = self
                .reader
                .read_buf(&mut self.line)
                .await
                .map_err(|source| LinkError::Io { op, source })?;
            if n == 0 {
                if self.line.is_empty() {
                    return Err(LinkError::Disconnected {
                        op,
                        stderr: self.host.stderr_tail(),
                    });
                }
                return Err(LinkError::Garbage {
                    op,
                    problem: format!(
                        "the reply is cut short by EOF after {} bytes",
                        self.line.len()
                    ),
                    line: shown_line(&self.line),
                });
            }
        }
    }

    /// Whether `self.line` holds one whole reply: a frame as long as its
    /// length prefix says or a line up to its end, and nothing after it
    /// (lockstep: one reply per request).
    fn reply_complete(&mut self, op: &'static str) -> Result<bool, LinkError> {
        let garbage = |line: &[u8], problem: String| LinkError::Garbage {
            op,
            problem,
            line: shown_line(line),
        };
        match message_end(&self.line, self.scanned) {
            Ok(Some(end)) if end == self.line.len() => Ok(true),
            Ok(Some(_)) => Err(garbage(
                &self.line,
                "bytes after the end of the reply".into(),
            )),
            Ok(None) => {
                self.scanned = self.line.len();
                Ok(false)
            }
            Err(e) => Err(garbage(&self.line, e.to_string())),
        }
    }

    /// Polls the socket without sleeping until `spin_until` ([`SPIN`] after
    /// a request, longer for a step; never when the config turns spinning
    /// off):
    /// the host answers a step in a few tens of µs, and parking the thread
    /// in epoll and being woken costs about as much again on each side (and
    /// more when the core has gone idle). Returns `true` with a whole reply
    /// in `self.line`; otherwise what arrived so far stays in `self.line`
    /// for the blocking read to complete.
    fn spin_for_reply(&mut self, op: &'static str, spin_until: Instant) -> Result<bool, LinkError> {
        let mut chunk = [0u8; 4096];
        while Instant::now() < spin_until {
            match recv_now(&self.reader, &mut chunk) {
                Ok(0) => {
                    return Err(LinkError::Disconnected {
                        op,
                        stderr: self.host.stderr_tail(),
                    })
                }
                Ok(n) => {
                    self.line.extend_from_slice(&chunk[..n]);
                    if self.reply_complete(op)? {
                        return Ok(true);
                    }
                }
                // Yielding, not a busy loop: on a machine with a core to
                // spare it returns at once, on a loaded one it lets the host
                // (or whoever else waits) have the core the poll holds.
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => std::thread::yield_now(),
                Err(source) => return Err(LinkError::Io { op, source }),
            }
        }
        Ok(false)
    }

    fn error_reply(&self, op: &'static str) -> LinkError {
        match serde_json::from_slice::<ErrorReply>(&self.line) {
            Ok(e) => LinkError::Remote {
                op,
                code: e.code,
                message: e.message,
            },
            Err(e) => LinkError::Garbage {
                op,
                problem: format!("not a valid error reply: {e}"),
                line: shown_line(&self.line),
            },
        }
    }

    /// Whether a new request `op` may be sent now.
    fn usable(&self, op: &'static str) -> Result<(), LinkError> {
        self.unbroken()?;
        match self.step_in_flight {
            Some(_) => Err(LinkError::OutOfTurn {
                op,
                why: "a step is in flight: receive its state first",
            }),
            None => Ok(()),
        }
    }

    fn unbroken(&self) -> Result<(), LinkError> {
        match &self.broken {
            Some(why) => Err(LinkError::Unusable(why.clone())),
            None => Ok(()),
        }
    }

    fn check_state_len(&self, op: &'static str, got: usize) -> Result<(), LinkError> {
        if got == self.info.state_fields.len() {
            Ok(())
        } else {
            Err(LinkError::Garbage {
                op,
                problem: format!(
                    "`state` has {got} values but hello announced {}",
                    self.info.state_fields.len()
                ),
                line: shown_line(&self.line),
            })
        }
    }
}

/// One non-blocking `recv(2)` on the socket, bypassing tokio. Tokio's own
/// `try_read` does not even make the system call while its reactor still
/// believes the socket unreadable (readiness is only refreshed when the
/// runtime polls epoll), so spinning on it never sees a reply arrive.
/// Reading behind tokio's back is sound here: tokio made the socket
/// non-blocking, so the read returns `WouldBlock` rather than wait, and at
/// worst tokio's next read finds nothing and clears its stale readiness.
/// `socket2::SockRef` borrows the descriptor without owning or closing it.
fn recv_now(stream: &OwnedReadHalf, buf: &mut [u8]) -> std::io::Result<usize> {
    use std::io::Read;
    let socket = socket2::SockRef::from(stream.as_ref());
    (&*socket).read(buf)
}

/// A step's poll ([`SPIN`]) when a request polls for `spin` (zero: never)
/// and the last step's reply took `last_reply`.
fn step_poll(spin: Duration, last_reply: Duration) -> Duration {
    if spin.is_zero() {
        return Duration::ZERO;
    }
    (last_reply * STEP_SPIN_FACTOR).clamp(spin, STEP_SPIN_MAX)
}

fn first_byte(line: &[u8]) -> Option<u8> {
    line.iter().copied().find(|b| !b.is_ascii_whitespace())
}

/// Checks the handshake against what this client needs and asked for.
fn check_hello(hello: &HelloReply, config: &HostConfig) -> Result<(), LinkError> {
    let fail = |s: String| Err(LinkError::Handshake(s));
    if hello.protocol != PROTOCOL_VERSION {
        return fail(format!(
            "host protocol {}, client {PROTOCOL_VERSION}",
            hello.protocol
        ));
    }
    if hello.dt_s != config.dt_s {
        return fail(format!(
            "host steps at dt_s = {}, requested {}",
            hello.dt_s, config.dt_s
        ));
    }
    if hello.substeps != config.substeps || hello.profile != config.profile {
        return fail(format!(
            "host flies the {} profile with {} JSBSim steps per frame, requested {} with {}",
            hello.profile, hello.substeps, config.profile, config.substeps
        ));
    }
    if hello.servos.len() != COMMAND_FIELDS.len() {
        return fail(format!(
            "host announces {} servos, expected {}",
            hello.servos.len(),
            COMMAND_FIELDS.len()
        ));
    }
    let head: Vec<&str> = hello
        .state_fields
        .iter()
        .take(REQUIRED_STATE_FIELDS.len())
        .map(String::as_str)
        .collect();
    if head != REQUIRED_STATE_FIELDS {
        return fail(format!(
            "state fields start {head:?}, expected {REQUIRED_STATE_FIELDS:?}"
        ));
    }
    // Every field becomes a log field and is looked up by name: a bad or
    // repeated name is the host's protocol error, not the user's input.
    for (i, name) in hello.state_fields.iter().enumerate() {
        if let Some(problem) = crate::log::schema::field_name_problem(name) {
            return fail(format!(
                "state field {i} {:?} is not a field name: {problem}",
                crate::shown::shown(name)
            ));
        }
        if hello.state_fields[..i].contains(name) {
            return fail(format!(
                "state field {i} {:?} appears twice",
                crate::shown::shown(name)
            ));
        }
    }
    if hello.command_fields != COMMAND_FIELDS {
        return fail(format!(
            "command fields {:?}, expected {COMMAND_FIELDS:?}",
            hello.command_fields
        ));
    }
    if hello.command_limits.len() != COMMAND_FIELDS.len()
        || hello
            .command_limits
            .iter()
            .any(|[lo, hi]| !(lo.is_finite() && hi.is_finite() && lo < hi))
    {
        return fail(format!(
            "command limits {:?} are not 4 finite [lo, hi] pairs",
            hello.command_limits
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_polls_twice_the_last_reply_within_its_bounds() {
        let us = Duration::from_micros;
        // Spinning off stays off, however long the host took.
        assert_eq!(step_poll(Duration::ZERO, us(130)), Duration::ZERO);
        // The first step (no reply yet) and fast hosts poll the base.
        assert_eq!(step_poll(SPIN, Duration::ZERO), SPIN);
        assert_eq!(step_poll(SPIN, us(10)), SPIN);
        // A realistic frame: 10 JSBSim steps and the host's Python.
        assert_eq!(step_poll(SPIN, us(130)), us(260));
        // One descheduled frame costs at most the cap.
        assert_eq!(step_poll(SPIN, Duration::from_millis(40)), STEP_SPIN_MAX);
    }

    fn hello() -> HelloReply {
        HelloReply {
            protocol: PROTOCOL_VERSION,
            jsbsim: "1.3.3".into(),
            aircraft: "xcell60".into(),
            profile: crate::link::Profile::Ideal,
            dt_s: 0.001,
            substeps: 1,
            integration_dt_s: 0.001,
            servos: vec![Default::default(); 4],
            engine_power_max_w: None,
            state_fields: REQUIRED_STATE_FIELDS
                .iter()
                .map(|s| s.to_string())
                .chain(["alt_m".to_string()])
                .collect(),
            command_fields: COMMAND_FIELDS.iter().map(|s| s.to_string()).collect(),
            command_limits: vec![[-0.2, 0.3]; 4],
        }
    }

    fn config(dt_s: f64) -> HostConfig {
        HostConfig {
            python: "python3".into(),
            script: "host.py".into(),
            aircraft_dir: "aircraft".into(),
            aircraft: "xcell60".into(),
            dt_s,
            substeps: 1,
            profile: crate::link::Profile::Ideal,
            idle_timeout_s: None,
            fault: None,
            startup_timeout: Duration::from_secs(1),
            stderr_lines: 1,
            spin: false,
        }
    }

    #[test]
    fn accepts_a_good_hello_and_names_what_is_wrong_in_a_bad_one() {
        assert!(check_hello(&hello(), &config(0.001)).is_ok());
        let msg = |h: HelloReply, dt: f64| check_hello(&h, &config(dt)).unwrap_err().to_string();
        assert!(msg(hello(), 0.002).contains("0.002"));
        let mut h = hello();
        h.protocol = 1;
        assert!(msg(h, 0.001).contains("protocol 1"));
        let mut h = hello();
        h.profile = crate::link::Profile::Realistic;
        assert!(msg(h, 0.001).contains("realistic"));
        let mut h = hello();
        h.substeps = 10;
        assert!(msg(h, 0.001).contains("10 JSBSim steps"));
        let mut h = hello();
        h.state_fields.swap(0, 1);
        assert!(msg(h, 0.001).contains("v_mps"));
        let mut h = hello();
        h.command_fields.pop();
        assert!(msg(h, 0.001).contains("command fields"));
        let mut h = hello();
        h.command_limits[2] = [0.1, -0.1];
        assert!(msg(h, 0.001).contains("limits"));
        for (extra, problem) in [("alt_m", "appears twice"), ("x y", "not a field name")] {
            let mut h = hello();
            h.state_fields.push(extra.into());
            assert!(msg(h, 0.001).contains(problem), "{extra}");
        }
    }
}
