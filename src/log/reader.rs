//! Reading a run log back: metadata, per-channel time series and events,
//! for replay and plotting — streamed frame by frame to a [`FrameSink`]
//! ([`stream_run`]), or collected into columns ([`read_run`]).
//!
//! The file is streamed front to back with the `mcap` crate's linear
//! record reader (module `records`), which needs no summary or footer, so a
//! log whose writer was killed reads as far as it goes. Each chunk is
//! decoded completely and its CRC checked (module `chunk`) before any of its
//! messages is used: a log cut short (a writer killed: its last record
//! incomplete or its last chunk bad, with nothing after it) is recovered up
//! to its last intact chunk, and [`RunData::truncated`] says it ended
//! early, with [`RunData::truncation`] saying where and why; so does a log
//! without its final `stop` event. A bad chunk with records after it was
//! damaged in place: a [`LogError::Damaged`]. So is a log read to its end
//! whose frame channels hold fewer frames than its `stop` event counts
//! (frames missing at the end, or the plant's whole channel), and a
//! record stream that fails other than by ending inside a record.
//!
//! A frame channel whose channel record says message encoding `cdr` (log
//! schema 2, refused in an older log) is decoded by module `cdr`, one that
//! says `json` by `frame_decode`; both give the same values for the same
//! frame, and a frame channel in any other encoding is an error naming it.
//!
//! Every frame channel's messages are frames `k = 0, 1, 2, ...` in order
//! (the schema's `k`): a frame missing or repeated is damage, a
//! [`LogError::Discontinuity`] naming the first bad frame, not a shorter
//! or longer run.
//!
//! # Memory
//!
//! [`stream_run`] reads on up to three threads: a reading thread reads the
//! file's records, decompresses each chunk (checking its CRC) and indexes
//! its records (16 bytes each, `chunk::ChunkIndex`) while the calling
//! thread decodes the frames of the chunk before it, with a helper
//! taking part of each chunk of JSON frames (module `frame_batch`; CDR
//! frames are too cheap to split); at most `CHUNKS_AHEAD` (one)
//! decompressed chunk waits between them, and at most `BUFFERS_BACK` (one)
//! decoded chunk's buffer goes back to be reused. So at most four chunk
//! buffers are alive at once (one being decoded, one waiting, one being
//! decompressed into, one on its way back) besides the compressed record
//! being decompressed, each at most `MAX_CHUNK_BYTES` (256 MiB, for other
//! tools' chunks; heli's own are 256 KiB for linear runs and 64 KiB for
//! JSBSim runs, see the writer): about 1.3 MiB for heli's logs, at most
//! 1.25 GiB for another tool's. A buffer reused keeps the size of the
//! largest chunk it held until the read ends. Besides
//! that it keeps the metadata and the events (a run logs a handful), the
//! decoded values of at most two chunks (the helper's part of one waits
//! while it decodes the next: 8 bytes per number and about 200 bytes of
//! bookkeeping per message, in buffers as large as the largest chunk's),
//! and per frame channel and decoding thread the layout of its last message
//! (`frame_layout`, at most one message's bytes). So memory depends on the
//! chunk size and the number of channels and fields,
//! not on the log's length: `heli bench replay` measures it on a 3.6 M-frame
//! log (the README has the figure). [`read_run`] keeps every frame, 8 bytes
//! per field per frame (about 1.4 GB for that log): it is for short logs
//! and tests.
//!
//! Nothing from the file is trusted: every failure is a [`LogError`] or a
//! truncation, never a panic (`tests/log_damaged.rs`: cuts, random byte
//! changes, a writer killed with SIGKILL).

use super::chunk::{ChunkDecoder, ChunkIndex, ChunkRecord, PlainChunk};
use super::error::LogError;
use super::frame_batch::{Job, Lanes, MessageId};
use super::frame_decode::FrameShape;
use super::records::Records;
use super::schema::{
    frame_fields, validate_setup, Event, RunMetadata, ScenarioText, Versions, CDR_MESSAGE_ENCODING,
    LOG_SCHEMA_VERSION, MESSAGE_ENCODING, META_CONTROLLER, META_MODELS, META_RUN, META_SCENARIO,
    META_VERSIONS, STOP_KIND, TOPIC_ACTUATORS, TOPIC_CLOSED_LOOP, TOPIC_CONTROLLER, TOPIC_EVENTS,
    TOPIC_MEASURED, TOPIC_PLANT, TOPIC_PREDICTION,
};
use mcap::records::Record;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufReader, Cursor, ErrorKind, Read};
use std::ops::Deref;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, Receiver, SyncSender};
use std::sync::Arc;

/// The frame channels: each message is one frame `k` of the run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameChannel {
    /// `/plant/state`, fields named by `setup.state_fields`.
    Plant,
    /// `/actuators`, fields named by `setup.command_fields`, with the
    /// `saturated` flags.
    Actuators,
    /// `/controller`, fields named by their message path: `airspeed_mps`,
    /// `x_err.<state>`, `u_cmd.<input>`, `u_trim.<input>`,
    /// `gains.k_<input>_<state>`.
    Controller,
    /// `/linear/prediction`, fields named by `setup.model_states`.
    Prediction,
    /// `/plant/measured` (log schema 1.2), fields named by
    /// `setup.state_fields`; no frames in an older log.
    Measured,
    /// `/linear/closed_loop` (log schema 1.3), fields named by
    /// `setup.model_states`; no frames in an older log.
    ClosedLoop,
}

impl FrameChannel {
    pub const ALL: [FrameChannel; CHANNELS] = [
        FrameChannel::Plant,
        FrameChannel::Actuators,
        FrameChannel::Controller,
        FrameChannel::Prediction,
        FrameChannel::Measured,
        FrameChannel::ClosedLoop,
    ];

    pub fn topic(self) -> &'static str {
        match self {
            FrameChannel::Plant => TOPIC_PLANT,
            FrameChannel::Actuators => TOPIC_ACTUATORS,
            FrameChannel::Controller => TOPIC_CONTROLLER,
            FrameChannel::Prediction => TOPIC_PREDICTION,
            FrameChannel::Measured => TOPIC_MEASURED,
            FrameChannel::ClosedLoop => TOPIC_CLOSED_LOOP,
        }
    }

    fn of_topic(topic: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|c| c.topic() == topic)
    }

    fn index(self) -> usize {
        self as usize
    }
}

/// The number of frame channels.
const CHANNELS: usize = 6;

/// One frame message, decoded.
#[derive(Debug, Clone, Copy)]
pub struct Frame<'a> {
    pub k: u64,
    pub t_s: f64,
    /// One value per field of the channel ([`LogStart::fields`]), NaN where
    /// the log has `null`.
    pub values: &'a [f64],
    /// `/actuators`: per command, whether it was saturated; else empty.
    pub flags: &'a [bool],
}

/// What the log said before its first frame (a heli log writes all its
/// metadata first), handed to a [`FrameSink`] once.
#[derive(Debug, Clone, Copy)]
pub struct LogStart<'a> {
    pub setup: &'a RunMetadata,
    pub scenario: Option<&'a ScenarioText>,
    pub controller_json: Option<&'a str>,
    pub models: &'a BTreeMap<String, String>,
    fields: &'a [Vec<String>; CHANNELS],
}

impl LogStart<'_> {
    /// The field names of `channel`'s frames, the order of [`Frame::values`].
    pub fn fields(&self, channel: FrameChannel) -> &[String] {
        &self.fields[channel.index()]
    }
}

/// A consumer of a log's frames, in file order. Every frame handed over
/// has passed the reader's checks (decoded, continuous); damage found later
/// still makes the read an error, so a sink's result counts only when
/// [`stream_run`] succeeds.
pub trait FrameSink {
    /// Called once, before the first frame (or at the end of a log with
    /// none), when the log has its `heli.run` metadata.
    fn start(&mut self, start: &LogStart<'_>);
    fn frame(&mut self, channel: FrameChannel, frame: &Frame<'_>);
    /// Whether the sink uses the values of `channel`'s field `field` (a
    /// name of [`LogStart::fields`]). A field it does not is still decoded
    /// and checked in full, but its numbers need not be converted: its
    /// place in [`Frame::values`] may be NaN. Asked after `start`, once
    /// per field.
    fn wants(&self, channel: FrameChannel, field: &str) -> bool {
        let _ = (channel, field);
        true
    }
}

/// Everything a run log holds but its frames.
#[derive(Debug, Clone)]
pub struct RunInfo {
    pub path: PathBuf,
    pub versions: Versions,
    pub setup: RunMetadata,
    pub scenario: Option<ScenarioText>,
    pub controller_json: Option<String>,
    /// Model name → model JSON text.
    pub models: BTreeMap<String, String>,
    pub events: Vec<Event>,
    /// Frames read per channel, in [`FrameChannel::ALL`] order.
    pub frames: [usize; CHANNELS],
    /// The log ended before its footer (the writer was killed or the file
    /// was cut), or has no `stop` event. The frames read are the intact
    /// prefix.
    pub truncated: bool,
    /// Where and why reading stopped early, when `truncated`.
    pub truncation: Option<String>,
}

impl RunInfo {
    /// The final `stop` event, present when the run was finished properly.
    pub fn stop_event(&self) -> Option<&Event> {
        stop_event(&self.events)
    }

    /// Frames read on `channel`.
    pub fn frames(&self, channel: FrameChannel) -> usize {
        self.frames[channel.index()]
    }
}

/// One channel's frames as columns. `columns[i]` is the time series of
/// `names[i]`; every column has one value per frame (NaN where the log has
/// `null`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Series {
    pub k: Vec<u64>,
    pub t_s: Vec<f64>,
    pub names: Vec<String>,
    pub columns: Vec<Vec<f64>>,
}

impl Series {
    fn with_names(names: Vec<String>) -> Self {
        Series {
            columns: vec![Vec::new(); names.len()],
            names,
            ..Series::default()
        }
    }

    fn push(&mut self, frame: &Frame<'_>) {
        self.k.push(frame.k);
        self.t_s.push(frame.t_s);
        for (col, v) in self.columns.iter_mut().zip(frame.values) {
            col.push(*v);
        }
    }

    /// The column of `name`, if the channel has it.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        let i = self.names.iter().position(|n| n == name)?;
        Some(&self.columns[i])
    }

    /// Number of frames.
    pub fn len(&self) -> usize {
        self.k.len()
    }

    pub fn is_empty(&self) -> bool {
        self.k.is_empty()
    }
}

/// A whole run log in memory: its [`RunInfo`] (through `Deref`) and every
/// frame channel as columns.
#[derive(Debug, Clone)]
pub struct RunData {
    pub info: RunInfo,
    pub plant: Series,
    pub actuators: Series,
    /// Per command (in `setup.command_fields` order), per frame of
    /// `actuators`: whether it was saturated.
    pub saturated: Vec<Vec<bool>>,
    pub controller: Series,
    pub prediction: Series,
    pub measured: Series,
    pub closed_loop: Series,
}

impl RunData {
    /// The series of `channel`.
    pub fn series(&self, channel: FrameChannel) -> &Series {
        match channel {
            FrameChannel::Plant => &self.plant,
            FrameChannel::Actuators => &self.actuators,
            FrameChannel::Controller => &self.controller,
            FrameChannel::Prediction => &self.prediction,
            FrameChannel::Measured => &self.measured,
            FrameChannel::ClosedLoop => &self.closed_loop,
        }
    }
}

impl Deref for RunData {
    type Target = RunInfo;
    fn deref(&self) -> &RunInfo {
        &self.info
    }
}

/// The [`FrameSink`] of [`read_run`]: every frame into columns.
#[derive(Default)]
struct Columns {
    series: [Series; CHANNELS],
    saturated: Vec<Vec<bool>>,
}

impl FrameSink for Columns {
    fn start(&mut self, start: &LogStart<'_>) {
        for c in FrameChannel::ALL {
            self.series[c.index()] = Series::with_names(start.fields(c).to_vec());
        }
        self.saturated = vec![Vec::new(); start.setup.command_fields.len()];
    }

    fn frame(&mut self, channel: FrameChannel, frame: &Frame<'_>) {
        self.series[channel.index()].push(frame);
        if channel == FrameChannel::Actuators {
            for (col, f) in self.saturated.iter_mut().zip(frame.flags) {
                col.push(*f);
            }
        }
    }
}

/// Reads a whole run log into memory. See the module doc for what a
/// damaged file gives, and for memory: [`stream_run`] reads a long log in
/// bounded memory.
pub fn read_run(path: impl AsRef<Path>) -> Result<RunData, LogError> {
    let mut columns = Columns::default();
    let info = stream_run(path, &mut columns)?;
    Ok(collected(info, columns))
}

/// [`read_run`] on bytes already in memory; `path` names them in errors.
pub fn read_run_bytes(path: &Path, bytes: &[u8]) -> Result<RunData, LogError> {
    let mut columns = Columns::default();
    let info = read_from(path, bytes, bytes.len() as u64, &mut columns)?;
    Ok(collected(info, columns))
}

fn collected(info: RunInfo, columns: Columns) -> RunData {
    let [plant, actuators, controller, prediction, measured, closed_loop] = columns.series;
    RunData {
        info,
        plant,
        actuators,
        saturated: columns.saturated,
        controller,
        prediction,
        measured,
        closed_loop,
    }
}

/// Streams a run log's frames to `sink` and returns the rest of what it
/// holds. See the module doc for damage and memory.
pub fn stream_run(path: impl AsRef<Path>, sink: &mut impl FrameSink) -> Result<RunInfo, LogError> {
    let path = path.as_ref();
    let io = |source| LogError::Io {
        path: path.to_path_buf(),
        source,
    };
    // A FIFO or device would block or never end: refused before opening.
    crate::input::check_regular_file(path).map_err(|e| match e {
        crate::input::InputError::Io { source, .. } => io(source),
        other => LogError::Input(other),
    })?;
    let file = File::open(path).map_err(io)?;
    let len = file.metadata().map_err(io)?.len();
    read_from(path, BufReader::new(file), len, sink)
}

/// Chunks the reading thread may decompress ahead of the one whose frames
/// are being decoded (see the module doc's memory bound).
const CHUNKS_AHEAD: usize = 1;

/// What the reading thread hands over, in file order.
enum Item {
    /// A record outside any chunk.
    Record(Record<'static>),
    /// A chunk, decompressed, its CRC checked and its records found, or
    /// its damage (whether records follow tells damage from a log cut
    /// short).
    Chunk(Result<(Arc<PlainChunk>, ChunkIndex), String>),
    /// The record stream failed here; nothing follows. `cut`: the file
    /// ends inside a record, as a log whose writer was killed does; else
    /// the records are damaged in place.
    Failed { error: String, cut: bool },
}

/// Reads a log of `len` bytes from `source`: a second thread reads and
/// decompresses the chunks while this one decodes their frames.
fn read_from(
    path: &Path,
    mut source: impl Read + Send,
    len: u64,
    sink: &mut impl FrameSink,
) -> Result<RunInfo, LogError> {
    let mut magic = [0u8; 8];
    let not_mcap = |detail: &str| LogError::NotMcap {
        path: path.to_path_buf(),
        detail: detail.into(),
    };
    let io = |source| LogError::Io {
        path: path.to_path_buf(),
        source,
    };
    match source.read_exact(&mut magic) {
        Ok(()) if magic[..] == mcap::MAGIC[..] => {}
        Ok(()) => return Err(not_mcap("it does not start with the MCAP magic bytes")),
        Err(e) if e.kind() == ErrorKind::UnexpectedEof => {
            return Err(not_mcap("it is shorter than the MCAP magic bytes"))
        }
        Err(source) => return Err(io(source)),
    }
    let records = Records::new(Cursor::new(magic).chain(source), len);
    std::thread::scope(|scope| {
        let (items, received) = mpsc::sync_channel(CHUNKS_AHEAD);
        let (emptied, to_reuse) = mpsc::sync_channel(BUFFERS_BACK);
        std::thread::Builder::new()
            .name("log-read".into())
            .spawn_scoped(scope, move || read_ahead(records, items, to_reuse))
            .map_err(io)?;
        // `received` is dropped when decoding returns, early or not, which
        // ends the reading thread's next send.
        decode(path, received, &emptied, sink)
    })
}

/// Decoded chunks' buffers on their way back to the reading thread, at
/// most (see the module doc's memory bound); one more is let go.
const BUFFERS_BACK: usize = 1;

/// The reading thread: records and decompressed chunks to `items` until
/// the file ends, fails, or the decoder stops listening.
fn read_ahead(records: Records<impl Read>, items: SyncSender<Item>, to_reuse: Receiver<Vec<u8>>) {
    let mut chunks = ChunkDecoder::default();
    for record in records {
        let (item, last) = match record {
            Err(e) => {
                // A record that claims more bytes than the file has left
                // is a cut one too (its length was written, not its body);
                // a length damaged to point past the end reads the same.
                let cut = match &e {
                    mcap::McapError::UnexpectedEof | mcap::McapError::RecordTooLarge { .. } => true,
                    mcap::McapError::Io(io) => io.kind() == ErrorKind::UnexpectedEof,
                    _ => false,
                };
                let error = e.to_string();
                (Item::Failed { error, cut }, true)
            }
            Ok(Record::Chunk { header, data }) => {
                let buffer = to_reuse.try_recv().unwrap_or_default();
                // A damaged chunk is not the end: whether records follow it
                // tells damage from a log cut short (see `decode`).
                let plain = chunks
                    .decode(&header, &data, buffer)
                    .and_then(|p| p.index().map(|index| (Arc::new(p), index)));
                (Item::Chunk(plain), false)
            }
            // Indexes and summaries would cost a hand-over each (a chunk's
            // message indexes, one per channel in it, outnumbered the chunks
            // seven to one) for records the decoder ignores.
            Ok(other) if !decoder_reads(&other) => continue,
            Ok(other) => (Item::Record(other), false),
        };
        if items.send(item).is_err() || last {
            return;
        }
    }
}

/// Whether [`decode`] does anything with a record (outside a chunk or,
/// as `chunk` keeps them, inside one).
pub(super) fn decoder_reads(record: &Record) -> bool {
    matches!(
        record,
        Record::Channel(_)
            | Record::Metadata(_)
            | Record::Message { .. }
            | Record::DataEnd(_)
            | Record::Footer(_)
    )
}

/// Decodes the items of the reading thread into the sink.
fn decode(
    path: &Path,
    items: Receiver<Item>,
    emptied: &SyncSender<Vec<u8>>,
    sink: &mut impl FrameSink,
) -> Result<RunInfo, LogError> {
    let mut acc = Accumulator::new(path, sink);
    let mut chunks = 0usize;
    let mut stopped: Option<String> = None;
    let mut saw_data_end = false;
    let mut saw_footer = false;
    for item in items {
        if let Some(bad) = &stopped {
            // A writer cut off leaves a chunk damaged at the end of the
            // file; one with records after it was damaged in place. What
            // came before it is reported first.
            if matches!(item, Item::Failed { cut: true, .. }) {
                break;
            }
            acc.catch_up()?;
            return Err(LogError::Damaged {
                path: path.to_path_buf(),
                detail: format!("{bad}, and the file goes on after it"),
            });
        }
        match item {
            Item::Failed { error, cut: true } => {
                stopped = Some(error);
                break;
            }
            Item::Failed { error, cut: false } => {
                acc.catch_up()?;
                return Err(LogError::Damaged {
                    path: path.to_path_buf(),
                    detail: format!("after {chunks} chunks its records are damaged: {error}"),
                });
            }
            Item::Chunk(Ok((plain, index))) => {
                acc.chunk(plain.records(index), &plain)?;
                chunks += 1;
                // Every value read from it has been copied out (the helper
                // let go of it before handing its results over): its buffer
                // goes back to be reused.
                if let Some(p) = Arc::into_inner(plain) {
                    let _ = emptied.try_send(p.into_buffer());
                }
            }
            Item::Chunk(Err(e)) => stopped = Some(format!("chunk {} is damaged: {e}", chunks + 1)),
            Item::Record(Record::DataEnd(_)) => saw_data_end = true,
            Item::Record(Record::Footer(_)) => saw_footer = true,
            Item::Record(other) => {
                acc.catch_up()?;
                acc.record(other)?;
            }
        }
    }
    acc.catch_up()?;
    // The record stream checks the end magic after the footer.
    let truncation = if saw_footer && stopped.is_none() {
        None
    } else {
        let part = if saw_data_end {
            "the whole data section (the summary, footer or end magic is missing)"
        } else {
            "its data section"
        };
        let last_frame = match acc.last_plant {
            Some((k, t_s)) => format!("frame k = {k}, t_s = {t_s}"),
            None => "no frame".to_string(),
        };
        let why = stopped.map_or(String::new(), |e| format!(": {e}"));
        Some(format!(
            "the log ends early: read {chunks} complete chunks of {part}, up to {last_frame}{why}"
        ))
    };
    acc.finish(truncation)
}

/// Hands the records to the sink, keeping the rest of [`RunInfo`].
struct Accumulator<'s, S> {
    path: PathBuf,
    sink: &'s mut S,
    /// Per channel id (a table, not a hash map: it is looked up once per
    /// message).
    channels: Vec<Option<Channel>>,
    versions: Option<Versions>,
    setup: Option<RunMetadata>,
    scenario: Option<ScenarioText>,
    controller_json: Option<String>,
    models: BTreeMap<String, String>,
    shapes: Option<Shapes>,
    /// Whether the sink has been started.
    started: bool,
    last_plant: Option<(u64, f64)>,
    events: Vec<Event>,
}

/// An announced channel.
struct Channel {
    topic: String,
    /// Its messages read so far.
    count: usize,
    encoding: Encoding,
    /// What its topic is to the reader, found once, not per message.
    kind: ChannelKind,
}

/// What a channel's messages are to the reader.
#[derive(Clone, Copy)]
enum ChannelKind {
    Events,
    Frames(FrameChannel),
    /// Added by another tool: skipped.
    Other,
}

/// A channel's topic, or "" for an unknown one.
fn topic_of(channels: &[Option<Channel>], channel_id: u16) -> String {
    channels
        .get(usize::from(channel_id))
        .and_then(|c| c.as_ref())
        .map_or_else(String::new, |c| c.topic.clone())
}

/// Message `index` of channel `channel_id` is bad: `detail`.
fn bad_message(
    path: &Path,
    channels: &[Option<Channel>],
    channel_id: u16,
    index: usize,
    detail: String,
) -> LogError {
    LogError::BadMessage {
        path: path.to_path_buf(),
        topic: topic_of(channels, channel_id),
        index,
        detail,
    }
}

/// A channel's message encoding, as its channel record names it.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Encoding {
    Json,
    Cdr,
    Other(String),
}

/// How to decode each frame channel's messages, and where each stands.
struct Shapes {
    /// Every channel's decoders, two of each (module `frame_batch`).
    lanes: Lanes,
    fields: [Vec<String>; CHANNELS],
    /// The last frame number read per channel.
    last_k: [Option<u64>; CHANNELS],
    /// Per channel, per field: whether the sink wants its values
    /// ([`FrameSink::wants`]).
    wants: [Vec<bool>; CHANNELS],
}

impl Shapes {
    fn new(s: &RunMetadata) -> Self {
        let lanes = Lanes::new(CHANNELS, |c| {
            let fields = frame_fields(s, FrameChannel::ALL[c].topic())
                .expect("every frame channel's topic has its fields");
            FrameShape::new(fields.numbers, fields.flags)
        });
        Shapes {
            wants: FrameChannel::ALL.map(|c| vec![true; lanes.shape(c.index()).field_count()]),
            fields: [
                s.state_fields.clone(),
                s.command_fields.clone(),
                lanes.shape(FrameChannel::Controller.index()).column_names(),
                s.model_states.clone(),
                s.state_fields.clone(),
                s.model_states.clone(),
            ],
            lanes,
            last_k: [None; CHANNELS],
        }
    }
}

impl<'s, S: FrameSink> Accumulator<'s, S> {
    fn new(path: &Path, sink: &'s mut S) -> Self {
        Accumulator {
            path: path.to_path_buf(),
            sink,
            channels: Vec::new(),
            versions: None,
            setup: None,
            scenario: None,
            controller_json: None,
            models: BTreeMap::new(),
            shapes: None,
            started: false,
            last_plant: None,
            events: Vec::new(),
        }
    }

    fn bad_meta(&self, name: &'static str, detail: impl Into<String>) -> LogError {
        LogError::BadMetadata {
            path: self.path.clone(),
            name,
            detail: detail.into(),
        }
    }

    fn record(&mut self, record: Record) -> Result<(), LogError> {
        match record {
            Record::Channel(c) => {
                let id = usize::from(c.id);
                if self.channels.len() <= id {
                    self.channels.resize_with(id + 1, || None);
                }
                let encoding = match c.message_encoding.as_str() {
                    MESSAGE_ENCODING => Encoding::Json,
                    CDR_MESSAGE_ENCODING => Encoding::Cdr,
                    _ => Encoding::Other(c.message_encoding),
                };
                let kind = match FrameChannel::of_topic(&c.topic) {
                    Some(frames) => ChannelKind::Frames(frames),
                    None if c.topic == TOPIC_EVENTS => ChannelKind::Events,
                    None => ChannelKind::Other,
                };
                self.channels[id] = Some(Channel {
                    topic: c.topic,
                    count: 0,
                    encoding,
                    kind,
                });
            }
            Record::Metadata(m) => self.metadata(&m.name, m.metadata)?,
            Record::Message { header, data } => self.message(header.channel_id, &data)?,
            // Schemas are regenerated from the setup; indexes and summary
            // records are not needed by a front-to-back read.
            _ => {}
        }
        Ok(())
    }

    fn metadata(&mut self, name: &str, mut m: BTreeMap<String, String>) -> Result<(), LogError> {
        match name {
            META_VERSIONS => {
                let v = Versions::from_metadata(&m).map_err(|e| self.bad_meta(META_VERSIONS, e))?;
                if v.log_schema > LOG_SCHEMA_VERSION {
                    return Err(LogError::NewerSchema {
                        path: self.path.clone(),
                        found: v.log_schema,
                        supported: LOG_SCHEMA_VERSION,
                    });
                }
                self.versions = Some(v);
            }
            META_RUN => {
                let json = m
                    .remove("json")
                    .ok_or_else(|| self.bad_meta(META_RUN, "no `json` key"))?;
                let setup: RunMetadata = serde_json::from_str(&json)
                    .map_err(|e| self.bad_meta(META_RUN, e.to_string()))?;
                // What the writer refuses to write is damage when read (a
                // `dt_s` of 0 would put every settling time at 0 s).
                validate_setup(&setup).map_err(|e| self.bad_meta(META_RUN, e.to_string()))?;
                if self.started {
                    return Err(self.bad_meta(META_RUN, "it follows the first frame"));
                }
                self.shapes = Some(Shapes::new(&setup));
                self.setup = Some(setup);
            }
            META_SCENARIO => {
                self.scenario = Some(ScenarioText {
                    name: m.remove("name").unwrap_or_default(),
                    text: m.remove("text").unwrap_or_default(),
                })
            }
            META_CONTROLLER => self.controller_json = m.remove("json"),
            META_MODELS => self.models = m,
            // Metadata added by other tools is not ours to interpret.
            _ => {}
        }
        Ok(())
    }

    /// Starts the sink, once, if the log has named its fields.
    fn start(&mut self) {
        if self.started {
            return;
        }
        if let (Some(setup), Some(shapes)) = (&self.setup, &self.shapes) {
            self.sink.start(&LogStart {
                setup,
                scenario: self.scenario.as_ref(),
                controller_json: self.controller_json.as_deref(),
                models: &self.models,
                fields: &shapes.fields,
            });
            self.started = true;
            let sink = &self.sink;
            if let Some(shapes) = self.shapes.as_mut() {
                shapes.wants = FrameChannel::ALL.map(|c| {
                    shapes.fields[c.index()]
                        .iter()
                        .map(|f| sink.wants(c, f))
                        .collect()
                });
            }
        }
    }

    fn bad_message(&self, channel_id: u16, index: usize, detail: String) -> LogError {
        bad_message(&self.path, &self.channels, channel_id, index, detail)
    }

    /// A message outside a chunk.
    fn message(&mut self, channel_id: u16, data: &[u8]) -> Result<(), LogError> {
        let job = self.classify(channel_id, data)?;
        self.deliver(job.as_slice(), None)
    }

    /// A chunk's records, in order: its JSON frame messages are decoded
    /// together (module `frame_batch`), and every other record waits for
    /// those before it, so that whatever is reported first is what comes
    /// first in the file. A CDR frame is decoded at once: queueing it cost
    /// a CDR replay a fifth of its time, and handing CDR frames to the
    /// helper made it slower still (2.7 s against 2.2 s for the 3.6 M-frame
    /// log).
    fn chunk<'c>(
        &mut self,
        records: impl ExactSizeIterator<Item = ChunkRecord<'c>>,
        plain: &Arc<PlainChunk>,
    ) -> Result<(), LogError> {
        let mut jobs = Vec::with_capacity(records.len());
        for r in records {
            match r {
                ChunkRecord::Message { channel_id, data } => {
                    match self.classify(channel_id, data) {
                        Ok(Some(job)) if job.cdr => {
                            self.flush(&mut jobs, plain)?;
                            self.deliver(&[job], None)?;
                        }
                        Ok(job) => jobs.extend(job),
                        Err(e) => {
                            self.flush(&mut jobs, plain)?;
                            self.catch_up()?;
                            return Err(e);
                        }
                    }
                }
                ChunkRecord::Other(r) => {
                    self.flush(&mut jobs, plain)?;
                    self.catch_up()?;
                    self.record(*r)?;
                }
            }
        }
        // Part of the results may wait for the next batch (module
        // `frame_batch`).
        self.flush(&mut jobs, plain)
    }

    /// Hands the sink the frames whose results still wait (module
    /// `frame_batch`): done before anything else is read or reported.
    fn catch_up(&mut self) -> Result<(), LogError> {
        self.deliver(&[], None)
    }

    /// Delivers the queued `jobs` of chunk `plain` and empties the queue.
    fn flush(&mut self, jobs: &mut Vec<Job<'_>>, plain: &Arc<PlainChunk>) -> Result<(), LogError> {
        let delivered = self.deliver(jobs, Some(plain));
        jobs.clear();
        delivered
    }

    /// A message, counted in its channel: events are read here, a frame
    /// message is checked as far as it can be without decoding it and
    /// returned to be decoded; other channels' messages are skipped.
    fn classify<'d>(
        &mut self,
        channel_id: u16,
        data: &'d [u8],
    ) -> Result<Option<Job<'d>>, LogError> {
        let Some(Some(announced)) = self.channels.get_mut(usize::from(channel_id)) else {
            return Err(LogError::BadMessage {
                path: self.path.clone(),
                topic: format!("channel {channel_id}"),
                index: 0,
                detail: "the channel was never announced".into(),
            });
        };
        let index = announced.count;
        announced.count += 1;
        let channel = match announced.kind {
            ChannelKind::Frames(channel) => channel,
            ChannelKind::Events => {
                let event: Event = serde_json::from_slice(data)
                    .map_err(|e| self.bad_message(channel_id, index, e.to_string()))?;
                self.events.push(event);
                return Ok(None);
            }
            ChannelKind::Other => return Ok(None),
        };
        let older = self
            .versions
            .as_ref()
            .map(|v| v.log_schema)
            .filter(|&v| v < 2);
        // Decided here, reported after the checks before it.
        let cdr = match (&announced.encoding, older) {
            (Encoding::Json, _) => Ok(false),
            (Encoding::Cdr, None) => Ok(true),
            (Encoding::Cdr, Some(v)) => Err(format!(
                "its channel is CDR, which log schema {v} does not have (CDR frames are log schema 2)"
            )),
            (Encoding::Other(e), _) => Err(format!(
                "its channel's message encoding is `{}`; a frame channel is `{MESSAGE_ENCODING}` or `{CDR_MESSAGE_ENCODING}`",
                crate::shown::shown(e)
            )),
        };
        self.start();
        if self.shapes.is_none() {
            let detail = format!("it precedes the `{META_RUN}` metadata that names its fields");
            return Err(self.bad_message(channel_id, index, detail));
        }
        let cdr = cdr.map_err(|detail| self.bad_message(channel_id, index, detail))?;
        Ok(Some(Job {
            id: MessageId {
                channel: channel.index(),
                channel_id,
                index,
            },
            data,
            cdr,
        }))
    }

    /// Decodes frame messages, checks that each channel's frames follow
    /// on, and hands them to the sink, in order, after those whose results
    /// waited; stops at the first bad one.
    fn deliver(
        &mut self,
        jobs: &[Job<'_>],
        chunk: Option<&Arc<PlainChunk>>,
    ) -> Result<(), LogError> {
        let Some(shapes) = self.shapes.as_mut() else {
            // A frame message is a job only once the shapes are known.
            return Ok(());
        };
        let Shapes {
            lanes,
            last_k,
            wants,
            ..
        } = shapes;
        let (path, channels) = (&self.path, &self.channels);
        let (sink, last_plant) = (&mut *self.sink, &mut self.last_plant);
        lanes.decode_each(jobs, wants, chunk, |job, decoded| {
            let (k, t_s) = decoded.frame.map_err(|detail| {
                bad_message(
                    path,
                    channels,
                    job.channel_id,
                    job.index,
                    detail.to_string(),
                )
            })?;
            let c = job.channel;
            let expected = last_k[c].map_or(0, |last| last + 1);
            if k != expected {
                return Err(LogError::Discontinuity {
                    path: path.clone(),
                    topic: topic_of(channels, job.channel_id),
                    index: job.index,
                    expected,
                    found: k,
                    what: if k > expected {
                        format!("{} frames missing", k - expected)
                    } else {
                        "a repeat or a frame out of order".into()
                    },
                });
            }
            last_k[c] = Some(k);
            let channel = FrameChannel::ALL[c];
            if channel == FrameChannel::Plant {
                *last_plant = Some((k, t_s));
            }
            sink.frame(
                channel,
                &Frame {
                    k,
                    t_s,
                    values: decoded.values,
                    flags: decoded.flags,
                },
            );
            Ok(())
        })
    }

    fn finish(mut self, truncation: Option<String>) -> Result<RunInfo, LogError> {
        self.start();
        let versions = self.versions.ok_or(LogError::MissingMetadata {
            path: self.path.clone(),
            name: META_VERSIONS,
        })?;
        let (Some(setup), Some(shapes)) = (self.setup, self.shapes) else {
            return Err(LogError::MissingMetadata {
                path: self.path,
                name: META_RUN,
            });
        };
        let frames = shapes.last_k.map(|k| k.map_or(0, |k| k as usize + 1));
        let stop = stop_event(&self.events);
        let truncation = match (truncation, stop) {
            (Some(t), _) => Some(t),
            // The writer's last record before the summary is the stop event.
            (None, None) => {
                Some("the log has no `stop` event: the run that wrote it did not finish it".into())
            }
            (None, Some(stop)) => {
                check_all_flown(&self.path, stop, &frames)?;
                None
            }
        };
        Ok(RunInfo {
            path: self.path,
            versions,
            setup,
            scenario: self.scenario,
            controller_json: self.controller_json,
            models: self.models,
            events: self.events,
            frames,
            truncated: truncation.is_some(),
            truncation,
        })
    }
}

/// The last `stop` event of `events`.
fn stop_event(events: &[Event]) -> Option<&Event> {
    events.iter().rev().find(|e| e.kind == STOP_KIND)
}

/// A log read to its end holds every frame its `stop` event counts (and at
/// most one more, see below): the plant's channel all of them, and every
/// other frame channel that has frames all of them too. Continuity ([`LogError::Discontinuity`]) finds
/// frames missing between others; this finds them missing at the end, or
/// the plant's whole channel gone (another channel without frames may be
/// one an older schema has not). A log without its stop event reads as
/// truncated.
fn check_all_flown(path: &Path, stop: &Event, frames: &[usize; CHANNELS]) -> Result<(), LogError> {
    let damaged = |detail: String| LogError::Damaged {
        path: path.to_path_buf(),
        detail,
    };
    // Logs older than the stop event's count have nothing to check against.
    let Some(flown) = stop.data.get("frames").and_then(serde_json::Value::as_u64) else {
        return Ok(());
    };
    for channel in FrameChannel::ALL {
        let read = frames[channel.index()] as u64;
        // A log sealed after a write error counts the frames it holds on
        // every channel; some channels may hold the next one too.
        let fits = (flown..=flown.saturating_add(1)).contains(&read);
        if !fits && (read > 0 || channel == FrameChannel::Plant) {
            return Err(damaged(format!(
                "{} has {read} frames, but its stop event says {flown} were flown",
                channel.topic()
            )));
        }
    }
    Ok(())
}
