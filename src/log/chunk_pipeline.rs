//! A log's records read on several threads and handed over in file order:
//! the reader's way of using every core on a long log.
//!
//! A reading thread reads the file's top-level records (module `records`)
//! and deals its chunks out in turn to [`workers`] decoding threads; each
//! decompresses its chunk and checks its CRC (module `chunk`) and, once
//! the consumer has published a [`Plan`], also decodes the chunk's frame
//! messages ([`PreDecoded`]). The consumer takes the records back in file
//! order ([`Ordered`]): from the reading thread it learns which comes next
//! (a record, or the next chunk of worker `w`), and it takes worker `w`'s
//! results in the order they were dealt.
//!
//! # Same results as one thread
//!
//! A frame decoded on a worker is the one the consumer would decode: a
//! message's decoding depends only on its bytes, its channel's shape (from
//! the `heli.run` metadata, which cannot change once frames are read) and
//! which fields the sink wants (fixed when it starts), never on earlier
//! messages (`frame_layout` module doc). A worker may decode with a stale
//! channel table, so the consumer uses a pre-decoded frame only when its
//! own table gives the message the same channel (`reader`), and decodes a
//! message itself whenever a worker did not: every message before the plan,
//! events, a message the worker could not decode (whose error the consumer
//! then names, with its index), a chunk larger than
//! [`PREDECODE_MAX_CHUNK_BYTES`].
//!
//! # Memory
//!
//! Each worker holds at most one dealt chunk waiting (compressed), the one
//! it decodes, and one finished, waiting for the consumer; the consumer
//! holds the one it hands to its sink. So at most `2 × workers + 1`
//! decompressed chunks are alive (five on two cores), each with its frames'
//! values (8 bytes per field of a decoded message: about a third of the
//! chunk's JSON for heli's frames), plus the record the reading thread is
//! waiting to hand over. With heli's 256 KiB chunks that is a few MiB,
//! whatever the log's length.

use super::chunk::{ChunkDecoder, ChunkRecord, PlainChunk};
use super::frame_decode::{Decoded, FrameShape};
use super::reader::{frame_shapes, Frame, FrameChannel, CHANNELS};
use super::records::Records;
use super::schema::RunMetadata;
use mcap::records::{ChunkHeader, Record};
use std::borrow::Cow;
use std::io::Read;
use std::ops::Range;
use std::sync::mpsc::{self, Receiver, SyncSender};
use std::sync::{Arc, Mutex};

/// Chunks larger than this (other tools' logs; heli's are 256 KiB) are
/// only decompressed on a worker, their frames decoded by the consumer, so
/// that the decoded values of the chunks in flight stay small.
pub(super) const PREDECODE_MAX_CHUNK_BYTES: usize = 4 * 1024 * 1024;

/// The most decoding threads used, however many cores there are: past the
/// consumer's own pace more only hold more chunks.
const MAX_WORKERS: usize = 4;

/// The decoding threads: one per core, at least one, at most
/// [`MAX_WORKERS`].
pub(super) fn workers() -> usize {
    std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .clamp(1, MAX_WORKERS)
}

/// What the workers need to decode frames, published by the consumer once
/// its sink has started.
pub(super) struct Plan {
    pub setup: Arc<RunMetadata>,
    /// Per frame channel, per field: whether the sink wants its values.
    pub wants: [Vec<bool>; CHANNELS],
    /// Per channel id: its frame channel, if it is one.
    pub channels: Vec<Option<FrameChannel>>,
}

/// The plan as last published; None until the sink has started.
pub(super) type SharedPlan = Mutex<Option<Arc<Plan>>>;

/// One chunk's frames decoded on a worker: per message record of the chunk,
/// in order, its channel and frame, where the worker could decode it.
#[derive(Default)]
pub(super) struct PreDecoded {
    frames: Vec<Option<PreFrame>>,
    values: Vec<f64>,
    flags: Vec<bool>,
}

struct PreFrame {
    channel: FrameChannel,
    k: u64,
    t_s: f64,
    values: Range<usize>,
    flags: Range<usize>,
}

impl PreDecoded {
    /// The chunk's `message`-th message record (counting from 0), if a
    /// worker decoded it: its channel and frame.
    pub fn get(&self, message: usize) -> Option<(FrameChannel, Frame<'_>)> {
        let f = self.frames.get(message)?.as_ref()?;
        Some((
            f.channel,
            Frame {
                k: f.k,
                t_s: f.t_s,
                values: self.values.get(f.values.clone())?,
                flags: self.flags.get(f.flags.clone())?,
            },
        ))
    }
}

/// A chunk decompressed, its CRC checked, and its frames as far as decoded.
pub(super) struct DecodedChunk {
    pub plain: PlainChunk,
    pub frames: PreDecoded,
}

/// The next record in file order.
pub(super) enum Item {
    /// A record outside any chunk.
    Record(Record<'static>),
    /// A chunk, or its damage; the consumer reads nothing after a damaged one.
    Chunk(Result<DecodedChunk, String>),
    /// The record stream failed here; nothing follows.
    Failed(String),
}

/// What the reading thread tells the consumer comes next.
enum Next {
    Record(Record<'static>),
    /// The next result of worker `w`.
    Chunk(usize),
    Failed(String),
}

/// A chunk dealt to a worker.
struct Job {
    header: ChunkHeader,
    data: Cow<'static, [u8]>,
}

/// The records in file order, as the threads finish them.
pub(super) struct Ordered {
    next: Receiver<Next>,
    results: Vec<Receiver<Result<DecodedChunk, String>>>,
}

impl Iterator for Ordered {
    type Item = Item;

    fn next(&mut self) -> Option<Item> {
        Some(match self.next.recv().ok()? {
            Next::Record(r) => Item::Record(r),
            Next::Failed(e) => Item::Failed(e),
            // A worker sends every dealt chunk's result unless the
            // consumer has gone, so this receives; it is an error, not a
            // hang, should a worker end early.
            Next::Chunk(w) => match self.results.get(w).map(Receiver::recv) {
                Some(Ok(result)) => Item::Chunk(result),
                _ => Item::Failed("a chunk-decoding thread ended early".into()),
            },
        })
    }
}

/// Runs `consume` on the records of `records` in file order while the
/// reading thread and `workers` decoding threads work ahead; every thread
/// ends once `consume` returns, early or not.
pub(super) fn read_in_order<T>(
    records: Records<impl Read + Send>,
    workers: usize,
    plan: &SharedPlan,
    consume: impl FnOnce(Ordered) -> T,
) -> std::io::Result<T> {
    std::thread::scope(|scope| {
        let (next_tx, next) = mpsc::sync_channel(workers);
        let mut jobs = Vec::with_capacity(workers);
        let mut results = Vec::with_capacity(workers);
        for w in 0..workers.max(1) {
            let (job_tx, job_rx) = mpsc::sync_channel(1);
            let (result_tx, result_rx) = mpsc::sync_channel(1);
            std::thread::Builder::new()
                .name(format!("log-decode-{w}"))
                .spawn_scoped(scope, move || work(job_rx, result_tx, plan))?;
            jobs.push(job_tx);
            results.push(result_rx);
        }
        std::thread::Builder::new()
            .name("log-read".into())
            .spawn_scoped(scope, move || read_ahead(records, jobs, next_tx))?;
        // The receivers are dropped when `consume` returns, which ends the
        // other threads' next send.
        Ok(consume(Ordered { next, results }))
    })
}

/// The reading thread: each record in turn, each chunk dealt to the next
/// worker, until the file ends, fails, or the consumer stops listening.
fn read_ahead(records: Records<impl Read>, jobs: Vec<SyncSender<Job>>, next: SyncSender<Next>) {
    let mut worker = 0;
    for record in records {
        let (item, last) = match record {
            Err(e) => (Next::Failed(e.to_string()), true),
            Ok(Record::Chunk { header, data }) => {
                if jobs[worker].send(Job { header, data }).is_err() {
                    return;
                }
                let item = Next::Chunk(worker);
                worker = (worker + 1) % jobs.len();
                (item, false)
            }
            Ok(other) => (Next::Record(other), false),
        };
        if next.send(item).is_err() || last {
            return;
        }
    }
}

/// A decoding thread: each dealt chunk decompressed, checked and, with a
/// plan, its frames decoded, until the jobs end or the consumer has gone.
fn work(jobs: Receiver<Job>, results: SyncSender<Result<DecodedChunk, String>>, plan: &SharedPlan) {
    let mut chunks = ChunkDecoder::default();
    let mut frames = WorkerFrames::default();
    for job in jobs {
        let result = chunks.decode(&job.header, &job.data).map(|plain| {
            let current = plan.lock().ok().and_then(|p| p.clone());
            let pre = current.map_or_else(PreDecoded::default, |p| frames.decode(&plain, &p));
            DecodedChunk { plain, frames: pre }
        });
        if results.send(result).is_err() {
            return;
        }
    }
}

/// A worker's own shapes (their learned layouts are per thread) for the
/// plan's setup.
#[derive(Default)]
struct WorkerFrames {
    shapes: Option<(Arc<RunMetadata>, [FrameShape; CHANNELS])>,
    scratch: Decoded,
}

impl WorkerFrames {
    fn decode(&mut self, plain: &PlainChunk, plan: &Plan) -> PreDecoded {
        let mut pre = PreDecoded::default();
        if plain.size_bytes() > PREDECODE_MAX_CHUNK_BYTES {
            return pre;
        }
        // Damage is the consumer's to report, in order.
        let Ok(records) = plain.records() else {
            return pre;
        };
        if !matches!(&self.shapes, Some((setup, _)) if Arc::ptr_eq(setup, &plan.setup)) {
            self.shapes = Some((plan.setup.clone(), frame_shapes(&plan.setup)));
        }
        let Some((_, shapes)) = &mut self.shapes else {
            return pre;
        };
        for record in records {
            let ChunkRecord::Message { channel_id, data } = record else {
                continue;
            };
            let channel = plan
                .channels
                .get(usize::from(channel_id))
                .copied()
                .flatten();
            let frame = channel.and_then(|channel| {
                let c = channel.index();
                let (k, t_s) = shapes[c]
                    .decode(data, &mut self.scratch, &plan.wants[c])
                    .ok()?;
                let values = pre.values.len()..pre.values.len() + self.scratch.values.len();
                pre.values.extend_from_slice(&self.scratch.values);
                let flags = pre.flags.len()..pre.flags.len() + self.scratch.flags.len();
                pre.flags.extend_from_slice(&self.scratch.flags);
                Some(PreFrame {
                    channel,
                    k,
                    t_s,
                    values,
                    flags,
                })
            });
            pre.frames.push(frame);
        }
        pre
    }
}
