//! The run-log writer: one MCAP file per run in the format of
//! [`super::schema`] (log schema 1.4 with JSON frames, 2.0 with CDR ones,
//! [`LogOptions::encoding`]).
//!
//! # Where the work runs, and its cost
//!
//! Formatting the JSON (or appending the CDR bytes), compressing and
//! writing cost a few microseconds of CPU per frame, about twice that with zstd (the README's "The
//! measurements behind the constants" has the figures). It all runs on
//! the caller's thread, inside [`RunLogWriter::frame`]; [`LogOptions`]
//! chooses how:
//!
//! - JSBSim runs ([`LogOptions::lockstep`], `paced`): the runner calls
//!   [`RunLogWriter::frame`] between sending a frame's commands to the host
//!   and reading its reply, so the work overlaps the host's step instead
//!   of adding to the frame. Nothing one frame does may
//!   outlast that step:
//!   - a finished chunk reaches the file 16 KiB per frame
//!     (module `paced`), since writing a chunk at once stalls for several
//!     host steps;
//!   - chunks are [`LOCKSTEP_CHUNK_SIZE`], 64 KiB: handing a finished
//!     256 KiB chunk over outlasted a host step, a 64 KiB one does not;
//!   - the frame writes its slice before its messages, so the frame that
//!     finishes a chunk does not also write;
//!   - chunks are not compressed: compressing a chunk is a burst that no
//!     host step hides, so it adds to the run time, where an uncompressed
//!     log costs nothing measurable (`heli bench run --log-compression
//!     zstd|lz4|none`), for about five times the bytes per frame.
//!     `heli run --log-compression` trades the other way.
//! - Linear runs ([`Default`]): zstd level 1, [`CHUNK_SIZE`] chunks, each
//!   written whole as it closes. A linear run waits on nothing, so the log's
//!   work adds to its frames; it was once handed to a writer thread, but
//!   the run then waited on that thread anyway (its wall time was no
//!   shorter than the CPU of both threads), and every frame queued for
//!   the thread was a frame a killed run lost. On the caller's thread the
//!   run costs the same and loses at most one chunk.
//!
//! Either way the first error closes the writer: that call returns it, and
//! every call after it [`LogError::Closed`].
//!
//! `tests/log_bench.rs` measures the cost per frame, frames written flat
//! out, in each compression.
//!
//! # Durability
//!
//! Chunks ([`CHUNK_SIZE`] or [`LOCKSTEP_CHUNK_SIZE`] bytes uncompressed)
//! are assembled in memory and written whole, straight to the file (no
//! user-space buffer; paced, in 16 KiB slices over the next 4 frames), so
//! a process killed mid-run leaves every completed chunk in the file and
//! the reader recovers the run up to there. An `error`-level event closes
//! the current chunk at once, so it reaches the file even if the process
//! dies next. [`RunLogWriter::finish`] writes the final `stop` event and
//! the MCAP summary and footer; dropping an unfinished writer does the
//! same best-effort with reason `interrupted`. The file is not `fsync`ed:
//! what a log must survive is its process dying, which the kernel's page
//! cache already covers, and a sync would add to every run's time
//! (README, "The measurements behind the constants").
//!
//! What a killed process (SIGKILL) loses, per run kind, counted in frames
//! flown but not in the file:
//!
//! - JSBSim runs (paced): the open chunk, at most [`LOCKSTEP_CHUNK_SIZE`]
//!   of JSON (about 34 frames), plus the 4 frames a finished chunk takes to
//!   reach the file: at most about 40 frames.
//! - Linear runs: the open chunk, at most [`CHUNK_SIZE`] of JSON (about
//!   137 frames of 1.9 kB; fewer fields, more frames), a bound independent
//!   of the run's length. Nothing is lost of a run that ends, however it
//!   ends, short of SIGKILL.
//! - In the CDR encoding ([`LogOptions::encoding`]) a frame takes 0.4–0.6
//!   of the bytes, so the same chunk holds 1.6–2.6 times the frames, and
//!   the bound, still one chunk, is that many frames. Measured (median
//!   frames per chunk, from the chunk index): the paper's model flown
//!   linear, 289–293 against 139–181 in JSON (whose numbers print shorter
//!   as the state settles); `jsbsim-de-10mph`, with the host's 28 fields,
//!   49 against 19.
//!
//! Errors while writing: the first closes the writer and the run stops
//! with `log failed: ...` (exit 3). A full disk reads "no space left on
//! DIR" ([`LogError::NoSpace`]). The file is then finished in place
//! (module `paced`, "A full disk"; module `tail`): it ends with a `stop`
//! event of reason `error` carrying that message and the number of frames
//! it holds, at its last complete chunk, so it loses what a killed process
//! would (above) and reads back as a finished log without a summary. A log
//! that cannot take its header (a disk already full) is removed, not left
//! as an empty `.mcap`. A log removed while it is written (its directory
//! deleted) is found within 4096 frames and at [`RunLogWriter::finish`]
//! ([`LogError::Vanished`]), and the run fails instead of printing a path
//! that no longer exists.

use super::cdr;
use super::error::LogError;
use super::json::{push_bool, push_f64, push_u64, Template, TemplateBuilder};
use super::paced::{paced, Mark, PacedFile, Pump};
use super::pose::{Pose, FRAME_BODY, FRAME_WORLD};
use super::schema::{
    foxglove_level, frame_fields, registrations, time_ns, validate_setup, ChannelFields, Event,
    Level, LogEncoding, RunHeader, RunMetadata, StopKind, META_CONTROLLER, META_MODELS, META_RUN,
    META_SCENARIO, META_VERSIONS, STOP_KIND, TOPICS, TOPIC_ACTUATORS, TOPIC_CLOSED_LOOP,
    TOPIC_CONTROLLER, TOPIC_EVENTS, TOPIC_LOG, TOPIC_MEASURED, TOPIC_PLANT, TOPIC_PREDICTION,
    TOPIC_TF,
};
use super::tail::sealed_tail;
use mcap::records::{MessageHeader, Metadata};
use mcap::{Attachment, Compression, WriteOptions};
use serde_json::{json, Map};
use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};

/// Uncompressed chunk size: about 137 frames of 1.9 kB, so a killed run at
/// 1000 frames/s loses about 0.14 s of chunk. Larger chunks compress
/// under 1 % better, and smaller ones cost more per frame in per-chunk
/// records (`tests/log_bench.rs`; figures in the README).
pub const CHUNK_SIZE: u64 = 256 * 1024;
/// Uncompressed chunk size when the writes are paced (module doc):
/// about 34 frames of 1.9 kB, small enough that handing a finished chunk
/// to the file fits inside one host step.
pub const LOCKSTEP_CHUNK_SIZE: u64 = 64 * 1024;

/// How chunks are compressed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LogCompression {
    Zstd,
    Lz4,
    None,
}

impl LogCompression {
    /// The name `heli run --log-compression` takes.
    pub fn as_str(self) -> &'static str {
        match self {
            LogCompression::Zstd => "zstd",
            LogCompression::Lz4 => "lz4",
            LogCompression::None => "none",
        }
    }
}

/// Writer tuning; [`Default`] (zstd, chunks written whole) is what linear
/// runs use, [`LogOptions::lockstep`] what JSBSim runs use (see the module
/// doc).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LogOptions {
    pub compression: LogCompression,
    /// Uncompressed bytes per chunk.
    pub chunk_size_bytes: u64,
    /// A finished chunk reaches the file a slice per frame (module
    /// `paced`) instead of at once.
    pub paced: bool,
    /// How the frame channels' messages are encoded (log schema module
    /// doc, "Encodings").
    pub encoding: LogEncoding,
}

impl Default for LogOptions {
    fn default() -> Self {
        LogOptions {
            compression: LogCompression::Zstd,
            chunk_size_bytes: CHUNK_SIZE,
            paced: false,
            encoding: LogEncoding::Json,
        }
    }
}

impl LogOptions {
    /// What a lockstep run with a hosted plant uses: the log is written
    /// while the host steps, uncompressed and paced (see the module doc).
    pub fn lockstep() -> Self {
        LogOptions {
            compression: LogCompression::None,
            chunk_size_bytes: LOCKSTEP_CHUNK_SIZE,
            paced: true,
            encoding: LogEncoding::Json,
        }
    }
}

/// One frame of a run, borrowed from the caller. Slice lengths must match
/// the field lists of the run header.
#[derive(Debug, Clone, Copy)]
pub struct LogFrame<'a> {
    pub k: u64,
    pub t_s: f64,
    /// Plant state, one value per `state_fields`.
    pub plant_state: &'a [f64],
    /// Commands sent, one per `command_fields`.
    pub commands: &'a [f64],
    /// Whether each command was saturated, one per `command_fields`.
    pub saturated: &'a [bool],
    pub airspeed_mps: f64,
    /// `x − x_trim(V)`, one per `model_states`.
    pub x_err: &'a [f64],
    /// Commanded deviation from trim, one per `model_inputs`.
    pub u_cmd: &'a [f64],
    /// Trim inputs, one per `model_inputs`.
    pub u_trim: &'a [f64],
    /// Active gains `K`, row-major: `model_inputs × model_states`.
    pub gains: &'a [f64],
    /// Linear-model prediction, one per `model_states`.
    pub prediction: &'a [f64],
    /// Closed-loop linear prediction, one per `model_states`.
    pub closed_loop: &'a [f64],
    /// What the control law saw, one per `state_fields`.
    pub measured: &'a [f64],
    /// The aircraft's pose for `/tf`; `None`: no `/tf` message this frame.
    pub pose: Option<Pose>,
}

/// What a finished log holds.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogSummary {
    pub path: PathBuf,
    pub frames: u64,
    /// Events including the final `stop`.
    pub events: u64,
    pub messages: u64,
    pub chunks: u32,
    pub bytes: u64,
}

/// The field counts a frame must have.
#[derive(Debug, Clone, Copy)]
struct Layout {
    n_state: usize,
    n_cmd: usize,
    n_ms: usize,
    n_mi: usize,
}

impl Layout {
    fn of(setup: &RunMetadata) -> Self {
        Layout {
            n_state: setup.state_fields.len(),
            n_cmd: setup.command_fields.len(),
            n_ms: setup.model_states.len(),
            n_mi: setup.model_inputs.len(),
        }
    }

    /// Controller numbers: airspeed, x_err, u_cmd, u_trim, gains.
    fn n_ctl(&self) -> usize {
        1 + self.n_ms + 2 * self.n_mi + self.n_mi * self.n_ms
    }

    fn check(&self, f: &LogFrame) -> Result<(), LogError> {
        let want = [
            ("plant_state", self.n_state, f.plant_state.len()),
            ("commands", self.n_cmd, f.commands.len()),
            ("saturated", self.n_cmd, f.saturated.len()),
            ("x_err", self.n_ms, f.x_err.len()),
            ("u_cmd", self.n_mi, f.u_cmd.len()),
            ("u_trim", self.n_mi, f.u_trim.len()),
            ("gains", self.n_mi * self.n_ms, f.gains.len()),
            ("prediction", self.n_ms, f.prediction.len()),
            ("closed_loop", self.n_ms, f.closed_loop.len()),
            ("measured", self.n_state, f.measured.len()),
        ];
        for (what, expected, found) in want {
            if expected != found {
                return Err(LogError::FieldCount {
                    what,
                    expected,
                    found,
                });
            }
        }
        time_ns(f.k, f.t_s).map(|_| ())
    }
}

/// Writes one run's log. See the module doc for cost and durability.
pub struct RunLogWriter {
    path: PathBuf,
    layout: Layout,
    /// None once closed (finished, or stopped by an error).
    worker: Option<Box<Worker>>,
    frames: u64,
    events: u64,
    last_k: u64,
    last_t_s: f64,
}

impl RunLogWriter {
    /// Creates the log file, writes the metadata records and registers the
    /// channels.
    pub fn create(path: impl AsRef<Path>, header: &RunHeader) -> Result<Self, LogError> {
        Self::create_with(path, header, LogOptions::default())
    }

    /// [`RunLogWriter::create`] with explicit compression and chunk size.
    pub fn create_with(
        path: impl AsRef<Path>,
        header: &RunHeader,
        options: LogOptions,
    ) -> Result<Self, LogError> {
        let path = path.as_ref().to_path_buf();
        validate_setup(&header.setup)?;
        let file = File::create(&path).map_err(|source| LogError::io(&path, source))?;
        let created = file.metadata().map(|m| m.file_type().is_file());
        // A log that cannot even take its header (a full disk) is removed
        // rather than left as an empty or partial `.mcap`; `/dev/full` or
        // another non-file is not ours to remove.
        let worker = Worker::start(path.clone(), file, header, options).inspect_err(|_| {
            if matches!(created, Ok(true)) {
                let _ = std::fs::remove_file(&path);
            }
        })?;
        Ok(RunLogWriter {
            path,
            layout: Layout::of(&header.setup),
            worker: Some(Box::new(worker)),
            frames: 0,
            events: 0,
            last_k: 0,
            last_t_s: 0.0,
        })
    }

    /// The log file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Logs one frame on the six frame channels and, with a pose, `/tf`.
    pub fn frame(&mut self, frame: &LogFrame) -> Result<(), LogError> {
        self.layout.check(frame)?;
        let Some(worker) = self.worker.as_mut() else {
            return Err(self.closed());
        };
        let written = worker.write_frame(frame);
        self.close_on_error(written)?;
        self.frames += 1;
        self.last_k = frame.k;
        self.last_t_s = frame.t_s;
        Ok(())
    }

    /// Logs an event, after every frame logged so far.
    pub fn event(&mut self, event: Event) -> Result<(), LogError> {
        time_ns(event.k, event.t_s)?;
        let Some(worker) = self.worker.as_mut() else {
            return Err(self.closed());
        };
        let written = worker.write_event(&event);
        self.close_on_error(written)?;
        self.events += 1;
        Ok(())
    }

    /// Writes the final `stop` event (at the last frame's `k` and `t_s`),
    /// closes the file and reports what it holds.
    pub fn finish(mut self, reason: StopKind, message: &str) -> Result<LogSummary, LogError> {
        self.close(reason, message)
    }

    fn close(&mut self, reason: StopKind, message: &str) -> Result<LogSummary, LogError> {
        let mut data = Map::new();
        data.insert("reason".into(), json!(reason));
        data.insert("frames".into(), json!(self.frames));
        self.event(Event {
            k: self.last_k,
            t_s: self.last_t_s,
            level: reason.level(),
            kind: STOP_KIND.into(),
            message: message.into(),
            data,
        })?;
        let Some(worker) = self.worker.take() else {
            return Err(self.closed());
        };
        let done = worker.finish()?;
        Ok(LogSummary {
            path: self.path.clone(),
            frames: self.frames,
            events: self.events,
            messages: done.messages,
            chunks: done.chunks,
            bytes: done.bytes,
        })
    }

    fn closed(&self) -> LogError {
        LogError::Closed {
            path: self.path.clone(),
        }
    }

    /// The first error finishes the file as far as it got and closes the
    /// writer.
    fn close_on_error(&mut self, result: Result<(), LogError>) -> Result<(), LogError> {
        if let Err(e) = &result {
            if let Some(mut worker) = self.worker.take() {
                worker.seal(e);
            }
        }
        result
    }
}

impl Drop for RunLogWriter {
    fn drop(&mut self) {
        if self.worker.is_some() {
            let _ = self.close(
                StopKind::Interrupted,
                "the run log was closed without finish: the run was interrupted",
            );
        }
    }
}

/// The run's input files as MCAP attachments, so that a viewer (Foxglove's
/// attachment list, `mcap get attachment`) gives them back as files: the
/// scenario (`<file name>`, `application/toml`), each model
/// (`models/<name>.json`) and the controller (`controller.json`), all
/// `application/json`; `log_time` and `create_time` 0 (before the first
/// frame; the files' own times are not known here).
fn attachments(header: &RunHeader) -> Vec<Attachment<'_>> {
    fn file<'a>(name: String, media_type: &str, text: &'a str) -> Attachment<'a> {
        Attachment {
            log_time: 0,
            create_time: 0,
            name,
            media_type: media_type.to_string(),
            data: std::borrow::Cow::Borrowed(text.as_bytes()),
        }
    }
    let mut out = vec![file(
        header.scenario.name.clone(),
        "application/toml",
        &header.scenario.text,
    )];
    out.extend(
        header
            .models
            .iter()
            .map(|(name, text)| file(format!("models/{name}.json"), "application/json", text)),
    );
    out.push(file(
        "controller.json".to_string(),
        "application/json",
        &header.controller_json,
    ));
    out
}

/// The metadata records of [`super::schema`], from the header.
fn metadata_records(
    header: &RunHeader,
    encoding: LogEncoding,
) -> Vec<(&'static str, BTreeMap<String, String>)> {
    let one = |key: &str, value: String| BTreeMap::from([(key.to_string(), value)]);
    let run_json = serde_json::to_string(&header.setup).expect("a validated setup serializes");
    vec![
        (META_VERSIONS, header.versions.to_metadata(encoding)),
        (
            META_SCENARIO,
            BTreeMap::from([
                ("name".to_string(), header.scenario.name.clone()),
                ("text".to_string(), header.scenario.text.clone()),
            ]),
        ),
        (META_CONTROLLER, one("json", header.controller_json.clone())),
        (META_MODELS, header.models.clone()),
        (META_RUN, one("json", run_json)),
    ]
}

/// Channel ids and message templates of the frame channels.
struct Channels {
    plant: (u16, Template),
    actuators: (u16, Template),
    controller: (u16, Template),
    prediction: (u16, Template),
    closed_loop: (u16, Template),
    tf: (u16, Template),
    events: u16,
    measured: (u16, Template),
    log: u16,
}

impl Channels {
    /// `ids`: the channel id of each topic, as registered.
    fn new(ids: &[(&'static str, u16)], s: &RunMetadata) -> Self {
        // Every topic is registered from `registrations`.
        let id = |topic: &str| {
            ids.iter()
                .find(|(t, _)| *t == topic)
                .map(|(_, id)| *id)
                .expect("every topic is registered from registrations")
        };
        let frame = |topic: &'static str| {
            let fields = frame_fields(s, topic).expect("a frame channel's topic has its fields");
            (id(topic), frame_template(&fields))
        };
        let quoted = |frame: &str| format!("\"{frame}\"");
        let tf = TemplateBuilder::new()
            .open("timestamp")
            .slots(&["sec", "nsec"])
            .close()
            .constant("parent_frame_id", &quoted(FRAME_WORLD))
            .constant("child_frame_id", &quoted(FRAME_BODY))
            .open("translation")
            .slots(&["x", "y", "z"])
            .close()
            .open("rotation")
            .slots(&["x", "y", "z", "w"])
            .close()
            .build();
        Channels {
            plant: frame(TOPIC_PLANT),
            actuators: frame(TOPIC_ACTUATORS),
            controller: frame(TOPIC_CONTROLLER),
            prediction: frame(TOPIC_PREDICTION),
            closed_loop: frame(TOPIC_CLOSED_LOOP),
            events: id(TOPIC_EVENTS),
            measured: frame(TOPIC_MEASURED),
            log: id(TOPIC_LOG),
            tf: (id(TOPIC_TF), tf),
        }
    }
}

/// The JSON template of a frame channel: `k`, `t_s`, its top-level
/// numbers, each group as an object of its members, then the flags; the
/// slots in the order of [`ChannelFields::numbers`] and the flags.
fn frame_template(fields: &ChannelFields) -> Template {
    let mut b = TemplateBuilder::new().slot("k").slot("t_s");
    for key in fields.numbers.iter().filter(|k| k.group.is_none()) {
        b = b.slot(&key.key);
    }
    for group in &fields.groups {
        b = b.open(group);
        for key in fields.numbers.iter().filter(|k| k.group == Some(*group)) {
            b = b.slot(&key.key);
        }
        b = b.close();
    }
    if let Some((name, flags)) = &fields.flags {
        b = b.open(name).slots(flags).close();
    }
    b.build()
}

struct WorkerDone {
    messages: u64,
    chunks: u32,
    bytes: u64,
}

/// Formats, compresses and writes.
struct Worker {
    path: PathBuf,
    mcap: mcap::Writer<PacedFile>,
    pump: Pump,
    channels: Channels,
    encoding: LogEncoding,
    buf: Vec<u8>,
    /// The `/controller` numbers of the frame being written.
    controller: Vec<f64>,
    event_seq: u32,
    /// Frames written since the file was last checked to still have a name.
    unchecked_frames: usize,
    /// The frames wholly handed to the MCAP writer so far.
    done: Mark,
}

/// Frames between checks that the log still has a name (an `fstat`, about
/// a microsecond): a run whose log was removed stops within this many.
const LINK_CHECK_FRAMES: usize = 4096;

impl Worker {
    /// Writes the header, metadata and channels to `file`.
    fn start(
        path: PathBuf,
        file: File,
        header: &RunHeader,
        options: LogOptions,
    ) -> Result<Self, LogError> {
        let mcap_err = |source| LogError::mcap(&path, source);
        // zstd level 1: measured at about lz4's CPU cost per frame with
        // 40 % smaller files; the default level 3 costs about 1.6 times more
        // (tests/log_bench.rs). Level 0 is lz4's default.
        let (compression, level) = match options.compression {
            LogCompression::Zstd => (Some(Compression::Zstd), 1),
            LogCompression::Lz4 => (Some(Compression::Lz4), 0),
            LogCompression::None => (None, 0),
        };
        let mcap_options = WriteOptions::new()
            .compression(compression)
            .chunk_size(Some(options.chunk_size_bytes.max(1)))
            // Whole chunks are built in memory and written at once, so a
            // killed process never leaves a chunk header without its data.
            .disable_seeking(true)
            // zstd's own pool would compete with the run for the cores.
            .compression_threads(0)
            .compression_level(level)
            .library(format!("heli {}", env!("CARGO_PKG_VERSION")));
        let (sink, pump) = paced(file, options.paced);
        let mut mcap = mcap_options.create(sink).map_err(mcap_err)?;
        for (name, metadata) in metadata_records(header, options.encoding) {
            mcap.write_metadata(&Metadata {
                name: name.to_string(),
                metadata,
            })
            .map_err(mcap_err)?;
        }
        for attachment in attachments(header) {
            mcap.attach(&attachment).map_err(mcap_err)?;
        }
        let mut ids = Vec::with_capacity(TOPICS.len());
        for r in registrations(&header.setup, options.encoding)? {
            let schema_id = mcap
                .add_schema(&r.schema_name, r.schema_encoding, &r.schema)
                .map_err(mcap_err)?;
            let id = mcap
                .add_channel(schema_id, r.topic, r.message_encoding, &BTreeMap::new())
                .map_err(mcap_err)?;
            ids.push((r.topic, id));
        }
        // The header, metadata and channels are on disk before any frame
        // (the channels close a chunk of their own): a log sealed after its
        // first frames failed can still name the events channel.
        mcap.flush().map_err(mcap_err)?;
        pump.drain().map_err(|source| LogError::io(&path, source))?;
        pump.mark(Mark::default());
        let layout = Layout::of(&header.setup);
        Ok(Worker {
            path,
            mcap,
            pump,
            channels: Channels::new(&ids, &header.setup),
            encoding: options.encoding,
            buf: Vec::with_capacity(4096),
            controller: Vec::with_capacity(layout.n_ctl()),
            event_seq: 0,
            unchecked_frames: 0,
            done: Mark::default(),
        })
    }

    /// Closes the last chunk and writes the summary and footer; a failure
    /// seals the file.
    fn finish(mut self) -> Result<WorkerDone, LogError> {
        let finished = self.finish_file();
        if let Err(e) = &finished {
            self.seal(e);
        }
        finished
    }

    fn finish_file(&mut self) -> Result<WorkerDone, LogError> {
        // The last chunk first, as its own step: should the summary then
        // not fit, the seal keeps the chunk.
        self.mcap.flush().map_err(|e| self.mcap_err(e))?;
        self.pump.mark(self.done);
        let summary = self.mcap.finish().map_err(|e| self.mcap_err(e))?;
        let stats = summary.stats.unwrap_or_default();
        self.pump.drain().map_err(|e| self.io_err(e))?;
        self.pump.release().map_err(|e| self.io_err(e))?;
        self.check_linked()?;
        let bytes = self.pump.file_len().map_err(|e| self.io_err(e))?;
        Ok(WorkerDone {
            messages: stats.message_count,
            chunks: stats.chunk_count,
            bytes,
        })
    }

    /// After `error`: ends the file at its last complete record with a
    /// `stop` event that names the error (module `tail`), best-effort (the
    /// error itself is what the caller reports).
    fn seal(&mut self, error: &LogError) {
        let m = self.pump.complete();
        let mut data = Map::new();
        data.insert("reason".into(), json!(StopKind::Error));
        data.insert("frames".into(), json!(m.frames));
        let event = Event {
            k: m.k,
            t_s: m.t_s,
            level: Level::Error,
            kind: STOP_KIND.into(),
            message: format!("log failed: {error}"),
            data,
        };
        let json = serde_json::to_vec(&event).expect("an event serializes to memory");
        // Marks are of frames `Layout::check` accepted: their times are valid.
        let t_ns = time_ns(m.k, m.t_s).unwrap_or(0);
        let tail = sealed_tail(self.channels.events, self.event_seq, t_ns, &json);
        let _ = self.pump.seal(&tail);
    }

    fn io_err(&self, source: std::io::Error) -> LogError {
        LogError::io(&self.path, source)
    }

    fn mcap_err(&self, source: mcap::McapError) -> LogError {
        LogError::mcap(&self.path, source)
    }

    /// Writes to a removed file succeed and vanish with it: an error
    /// instead.
    fn check_linked(&mut self) -> Result<(), LogError> {
        self.unchecked_frames = 0;
        if self.pump.file_linked().map_err(|e| self.io_err(e))? {
            Ok(())
        } else {
            Err(LogError::Vanished {
                path: self.path.clone(),
            })
        }
    }

    fn write_frame(&mut self, f: &LogFrame) -> Result<(), LogError> {
        self.unchecked_frames += 1;
        if self.unchecked_frames >= LINK_CHECK_FRAMES {
            self.check_linked()?;
        }
        // A finished chunk reaches the file a slice per frame (see `paced`),
        // before the frame's messages: the frame whose messages finish a
        // chunk hands it over and writes nothing. Unpaced, there is never
        // anything queued.
        self.pump.pump().map_err(|e| self.io_err(e))?;
        // Checked by `Layout::check`.
        let t_ns = (f.t_s * 1e9).round() as u64;
        // MCAP sequences are 32-bit; the low bits of k keep them unique
        // for 2³² frames, i.e. 48 h at 25 kHz.
        let seq = f.k as u32;
        let Worker {
            path,
            mcap,
            pump,
            channels,
            encoding,
            buf,
            controller,
            done,
            ..
        } = self;
        controller.clear();
        controller.push(f.airspeed_mps);
        for part in [f.x_err, f.u_cmd, f.u_trim, f.gains] {
            controller.extend_from_slice(part);
        }
        let messages = [
            (&channels.plant, f.plant_state, &[][..]),
            (&channels.actuators, f.commands, f.saturated),
            (&channels.controller, &controller[..], &[][..]),
            (&channels.prediction, f.prediction, &[][..]),
            (&channels.measured, f.measured, &[][..]),
            (&channels.closed_loop, f.closed_loop, &[][..]),
        ];
        for ((id, template), nums, bools) in messages {
            match encoding {
                LogEncoding::Json => fill_frame(template, buf, f.k, f.t_s, nums, bools),
                LogEncoding::Cdr => cdr::encode_frame(buf, f.k, f.t_s, nums, bools),
            }
            put(mcap, path, *id, seq, t_ns, buf)?;
            // A message may have closed a chunk mid-frame: that boundary
            // holds only the frames before this one whole.
            pump.mark(*done);
        }
        if let Some(pose) = &f.pose {
            let (id, template) = &channels.tf;
            fill_transform(template, buf, t_ns, pose);
            put(mcap, path, *id, seq, t_ns, buf)?;
            pump.mark(*done);
        }
        *done = Mark {
            frames: done.frames + 1,
            k: f.k,
            t_s: f.t_s,
        };
        pump.mark(*done);
        Ok(())
    }

    fn write_event(&mut self, event: &Event) -> Result<(), LogError> {
        self.buf.clear();
        serde_json::to_writer(&mut self.buf, event).expect("an event serializes to memory");
        let t_ns = time_ns(event.k, event.t_s)?;
        let seq = self.event_seq;
        self.event_seq = self.event_seq.wrapping_add(1);
        put(
            &mut self.mcap,
            &self.path,
            self.channels.events,
            seq,
            t_ns,
            &self.buf,
        )?;
        self.buf.clear();
        serde_json::to_writer(&mut self.buf, &foxglove_log(event, t_ns))
            .expect("a log message serializes to memory");
        put(
            &mut self.mcap,
            &self.path,
            self.channels.log,
            seq,
            t_ns,
            &self.buf,
        )?;
        if event.level == Level::Error {
            // An error is often the last thing a run logs before it dies.
            self.mcap.flush().map_err(|e| self.mcap_err(e))?;
            self.pump.drain().map_err(|e| self.io_err(e))?;
        }
        self.pump.mark(self.done);
        Ok(())
    }
}

/// Writes one message with `log_time = publish_time = t_ns`.
fn put(
    mcap: &mut mcap::Writer<PacedFile>,
    path: &Path,
    channel_id: u16,
    sequence: u32,
    t_ns: u64,
    data: &[u8],
) -> Result<(), LogError> {
    let header = MessageHeader {
        channel_id,
        sequence,
        log_time: t_ns,
        publish_time: t_ns,
    };
    mcap.write_to_known_channel(&header, data)
        .map_err(|source| LogError::mcap(path, source))
}

/// Foxglove's `time` of a log time: whole seconds and nanoseconds.
fn sec_nsec(t_ns: u64) -> (u64, u64) {
    (t_ns / 1_000_000_000, t_ns % 1_000_000_000)
}

/// The `/log` message of an event (schema module doc).
fn foxglove_log(event: &Event, t_ns: u64) -> serde_json::Value {
    let (sec, nsec) = sec_nsec(t_ns);
    json!({
        "timestamp": {"sec": sec, "nsec": nsec},
        "level": foxglove_level(event.level),
        "message": event.message,
        "name": event.kind,
        "file": "",
        "line": 0,
    })
}

/// Fills a `/tf` message: the time, then translation and rotation.
fn fill_transform(t: &Template, out: &mut Vec<u8>, t_ns: u64, pose: &Pose) {
    let (sec, nsec) = sec_nsec(t_ns);
    let [tx, ty, tz] = pose.translation_m;
    let [qx, qy, qz, qw] = pose.rotation_xyzw;
    let nums = [tx, ty, tz, qx, qy, qz, qw];
    debug_assert_eq!(t.slot_count(), 2 + nums.len());
    t.fill(out, |o, i| match i {
        0 => push_u64(o, sec),
        1 => push_u64(o, nsec),
        i => push_f64(o, nums[i - 2]),
    });
}

/// Fills a frame message: slot 0 is `k`, slot 1 `t_s`, then `nums`, then
/// `bools`.
fn fill_frame(t: &Template, out: &mut Vec<u8>, k: u64, t_s: f64, nums: &[f64], bools: &[bool]) {
    debug_assert_eq!(t.slot_count(), 2 + nums.len() + bools.len());
    t.fill(out, |o, i| match i {
        0 => push_u64(o, k),
        1 => push_f64(o, t_s),
        i if i - 2 < nums.len() => push_f64(o, nums[i - 2]),
        i => push_bool(o, bools[i - 2 - nums.len()]),
    });
}
