//! Decoding a chunk's frame messages on two threads.
//!
//! Decoding frames is most of a replay's work: on `heli bench replay`'s
//! 3.6 M-frame JSON log the decoding thread worked three times as long as
//! the thread that reads and decompresses the chunks, so the replay waited
//! on one core while the other idled. A batch is a chunk's JSON frame
//! messages in file order ([`Job`]s), up to whatever the reader handles
//! itself (a CDR frame, another record). [`Lanes::decode_each`] hands a batch
//! to a helper thread (`log-decode`, started with the first batch worth
//! it), and the two decode it in blocks of [`BLOCK_JOBS`] messages: the
//! calling thread from the front, each result handed to the reader as soon
//! as it is decoded, the helper from the back, until they meet. Each has
//! its own decoders, since a [`FrameShape`] learns the layout of the
//! messages it decodes (`frame_layout`).
//!
//! Why they meet rather than split the batch in fixed halves: the calling
//! thread also feeds the sink, and on two cores with the reading thread
//! besides, either thread may be run late. With fixed halves the calling
//! thread waited on the helper for a quarter of the replay (1.3 s of the
//! 3.6 M-frame log's 5.7 s); meeting, each takes what it has time for,
//! but for the last block, which is the helper's from the hand-over (so
//! that it takes part in every batch): the calling thread may wait for
//! that one block, a few tens of microseconds, when the helper starts late
//! (0.2–0.4 s of the same replay in all).
//!
//! Why the helper's results wait ([`Lanes::catch_up`]): they are taken when
//! the next batch has been handed over, so that the helper decodes it
//! while the calling thread feeds the sink with the results, rather than
//! idle. The reader calls [`Lanes::catch_up`] before anything it
//! reports or hands over that is not a batch's result (a record, an error
//! found before decoding, the end), so that the sink and the errors see
//! everything in file order.
//!
//! Nothing changes but the time: a message's decoding depends on its bytes
//! and its channel's shape alone (a learned layout decodes exactly as the
//! scanner would), so either thread gives the same values, and the first
//! error in file order is the one reported. A batch too small to be worth
//! the hand-over (under [`PARALLEL_MIN_BYTES`], or a single block), or one
//! not within a chunk, is decoded by the calling thread alone, and so is
//! every batch if the helper cannot be started or has gone. The reader
//! batches JSON frames only: a CDR frame is read by a length check and
//! loads, too cheap to be worth a batch (module `reader`), and comes here
//! as a batch of one.
//!
//! Why one long-lived helper fed by a channel: a thread pool's idle workers
//! spin waiting for the next batch, and on two cores that spinning took
//! the time of the thread decompressing the chunks (`rayon::join` per
//! chunk: 3.7 s more CPU on the 3.6 M-frame log, and no faster); a thread
//! started per chunk cost its start-up and was often not run at once. The
//! helper holds the chunk it decodes (an [`Arc`]) until it has decoded its
//! blocks, and lets it go before handing its results over. Memory grows by
//! two outputs of the helper (the results that wait and the ones being
//! decoded), each at most one batch's: 8 bytes per number, and about 200
//! bytes per message of job, result and range (estimated from the types'
//! sizes), in buffers that keep the size of the largest batch read.

use super::cdr;
use super::chunk::PlainChunk;
use super::frame_decode::{Decoded, FrameShape};
use std::ops::Range;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, SyncSender};
use std::sync::Arc;
use std::thread::JoinHandle;

/// Which message a result is of, for the reader's checks and errors.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) struct MessageId {
    /// The frame channel's index (`FrameChannel::index`).
    pub channel: usize,
    pub channel_id: u16,
    /// The message's index in its channel.
    pub index: usize,
}

/// One frame message waiting to be decoded.
pub(super) struct Job<'a> {
    pub id: MessageId,
    pub data: &'a [u8],
    /// Whether the message is CDR (else JSON).
    pub cdr: bool,
}

impl<'a> Job<'a> {
    /// What a lane decodes: channel, data and whether CDR.
    fn parts(&self) -> (usize, &'a [u8], bool) {
        (self.id.channel, self.data, self.cdr)
    }
}

/// Below this many bytes of messages a batch is decoded by the calling
/// thread alone: a hand-over costs some microseconds, a message's decoding
/// well under one.
pub(super) const PARALLEL_MIN_BYTES: usize = 16 * 1024;

/// Messages per block: the unit the calling thread and the helper claim
/// of a batch. Small enough that neither waits long for the other's last
/// block (a message decodes in well under a microsecond, a block in some
/// tens), large enough that claiming is rare (one atomic operation per
/// block).
const BLOCK_JOBS: usize = 64;

/// The jobs of block `b` of a batch of `n` jobs.
fn block(b: usize, n: usize) -> Range<usize> {
    (b * BLOCK_JOBS).min(n)..((b + 1) * BLOCK_JOBS).min(n)
}

/// One message the helper decoded: which, its `k` and `t_s` or what is
/// wrong with it, and where its values and flags are in its [`Output`].
type Entry = (
    MessageId,
    Result<(u64, f64), String>,
    Range<usize>,
    Range<usize>,
);

/// What the helper decoded of a batch: its blocks in the order it decoded
/// them (last first), each block's results in job order.
#[derive(Default)]
struct Output {
    entries: Vec<Entry>,
    values: Vec<f64>,
    flags: Vec<bool>,
    /// Per block decoded: the index of its first entry.
    blocks: Vec<usize>,
}

impl Output {
    fn clear(&mut self) {
        self.entries.clear();
        self.values.clear();
        self.flags.clear();
        self.blocks.clear();
    }

    /// Every entry in job order: the blocks were decoded last first.
    fn in_job_order(&self) -> impl Iterator<Item = &Entry> {
        (0..self.blocks.len()).rev().flat_map(move |i| {
            let end = self
                .blocks
                .get(i + 1)
                .copied()
                .unwrap_or(self.entries.len());
            &self.entries[self.blocks[i]..end]
        })
    }

    fn outcome<'a>(&'a self, (_, frame, values, flags): &'a Entry) -> Outcome<'a> {
        Outcome::of(
            frame,
            &self.values[values.clone()],
            &self.flags[flags.clone()],
        )
    }
}

/// A decoder per frame channel.
struct Lane {
    shapes: Vec<FrameShape>,
    scratch: Decoded,
}

impl Lane {
    /// Decodes one message into `scratch` (`convert` per channel as for
    /// [`FrameShape::decode`]).
    fn decode_one(
        &mut self,
        (channel, data, cdr): (usize, &[u8], bool),
        convert: &[Vec<bool>],
    ) -> Result<(u64, f64), String> {
        let shape = &mut self.shapes[channel];
        if cdr {
            cdr::decode_frame(shape, data, &mut self.scratch)
        } else {
            shape.decode(data, &mut self.scratch, &convert[channel])
        }
    }

    /// Decodes block `b` of `batch`, adding its results to `out`.
    fn decode_block(&mut self, batch: &Batch, b: usize, out: &mut Output) {
        let bytes = batch.chunk.bytes();
        out.blocks.push(out.entries.len());
        for (id, range, cdr) in &batch.jobs[block(b, batch.jobs.len())] {
            let decoded =
                self.decode_one((id.channel, &bytes[range.clone()], *cdr), &batch.convert);
            let (values, flags) = if decoded.is_ok() {
                let v = out.values.len();
                out.values.extend_from_slice(&self.scratch.values);
                let f = out.flags.len();
                out.flags.extend_from_slice(&self.scratch.flags);
                (v..out.values.len(), f..out.flags.len())
            } else {
                (0..0, 0..0)
            };
            out.entries.push((*id, decoded, values, flags));
        }
    }

    /// Decodes `job` and hands the result to `take`.
    fn decode_and_take<E>(
        &mut self,
        job: &Job<'_>,
        convert: &[Vec<bool>],
        take: &mut impl FnMut(MessageId, Outcome<'_>) -> Result<(), E>,
    ) -> Result<(), E> {
        let frame = self.decode_one(job.parts(), convert);
        let scratch = &self.scratch;
        take(job.id, Outcome::of(&frame, &scratch.values, &scratch.flags))
    }
}

/// A batch being decoded: messages at byte ranges of a chunk, in blocks of
/// [`BLOCK_JOBS`], and which blocks are still unclaimed.
struct Batch {
    chunk: Arc<PlainChunk>,
    jobs: Vec<(MessageId, Range<usize>, bool)>,
    convert: Arc<[Vec<bool>]>,
    /// The block the helper decodes first, claimed for it at the hand-over
    /// (the last), so that it takes part in every batch however late it
    /// starts.
    given: usize,
    /// Blocks `front..back` are unclaimed, `front` in the high half. The
    /// calling thread claims from the front, the helper from the back.
    unclaimed: AtomicU64,
}

impl Batch {
    fn blocks(jobs: usize) -> usize {
        jobs.div_ceil(BLOCK_JOBS)
    }

    /// `jobs` as a batch of `chunk`, its last block given to the helper;
    /// None if a job is not within `chunk`, there are no jobs, or their
    /// blocks are more than 32 bits number.
    fn new(chunk: &Arc<PlainChunk>, jobs: &[Job<'_>], convert: Arc<[Vec<bool>]>) -> Option<Self> {
        let given = Batch::blocks(jobs.len()).checked_sub(1)?;
        if u32::try_from(given).is_err() {
            return None;
        }
        let bytes = chunk.bytes();
        let base = bytes.as_ptr() as usize;
        let mut at = Vec::with_capacity(jobs.len());
        for j in jobs {
            let start = (j.data.as_ptr() as usize).wrapping_sub(base);
            let range = start..start.saturating_add(j.data.len());
            if bytes.get(range.clone()).map(<[u8]>::as_ptr) != Some(j.data.as_ptr()) {
                return None;
            }
            at.push((j.id, range, j.cdr));
        }
        Some(Batch {
            chunk: Arc::clone(chunk),
            jobs: at,
            convert,
            given,
            unclaimed: AtomicU64::new(given as u64),
        })
    }

    /// Claims the first unclaimed block (`from_front`) or the last.
    fn claim(&self, from_front: bool) -> Option<usize> {
        let mut now = self.unclaimed.load(Ordering::Acquire);
        loop {
            let (front, back) = (now >> 32, now & u64::from(u32::MAX));
            if front >= back {
                return None;
            }
            let (claimed, next) = if from_front {
                (front, ((front + 1) << 32) | back)
            } else {
                (back - 1, (front << 32) | (back - 1))
            };
            match self.unclaimed.compare_exchange_weak(
                now,
                next,
                Ordering::AcqRel,
                Ordering::Acquire,
            ) {
                // A block number fits in 32 bits: a batch is one chunk's
                // messages (`hand_over` checks).
                Ok(_) => return Some(claimed as usize),
                Err(seen) => now = seen,
            }
        }
    }

    /// Leaves no block to claim: the calling thread has stopped.
    fn close(&self) {
        self.unclaimed.store(0, Ordering::Release);
    }
}

/// Work for the helper: a batch, and the output to fill (handed back and
/// forth, so that its buffers are reused).
struct Work {
    batch: Arc<Batch>,
    out: Output,
}

/// The helper thread and its two channels.
struct Helper {
    work: SyncSender<Work>,
    done: Receiver<Output>,
    thread: JoinHandle<()>,
}

impl Helper {
    fn start(mut lane: Lane) -> std::io::Result<Self> {
        let (work, inbox) = mpsc::sync_channel::<Work>(1);
        let (outbox, done) = mpsc::sync_channel(1);
        let thread = std::thread::Builder::new()
            .name("log-decode".into())
            .spawn(move || {
                for Work { batch, mut out } in inbox {
                    out.clear();
                    let mut next = Some(batch.given);
                    while let Some(b) = next {
                        lane.decode_block(&batch, b, &mut out);
                        next = batch.claim(false);
                    }
                    // The chunk is let go before the results are handed
                    // back, so that it is not alive past the reader's
                    // bound (module `reader`, "Memory").
                    drop(batch);
                    if outbox.send(out).is_err() {
                        return;
                    }
                }
            })?;
        Ok(Helper { work, done, thread })
    }
}

/// The decoders of a log's frame channels, for the calling thread and the
/// helper.
pub(super) struct Lanes {
    first: Lane,
    /// The helper's lane until the helper starts with it.
    spare: Option<Lane>,
    helper: Option<Helper>,
    /// The helper's results of the last batch it took part in, until they
    /// are taken.
    waiting: Option<Output>,
    /// An output for the helper to fill.
    spare_out: Output,
    /// The `convert` of the last batch handed over, shared with the helper.
    convert: Arc<[Vec<bool>]>,
}

impl Lanes {
    /// Decoders for `channels` channels; `shape` makes one channel's (each
    /// lane has its own).
    pub fn new(channels: usize, shape: impl Fn(usize) -> FrameShape) -> Self {
        let lane = || Lane {
            shapes: (0..channels).map(&shape).collect(),
            scratch: Decoded::default(),
        };
        Lanes {
            first: lane(),
            spare: Some(lane()),
            helper: None,
            waiting: None,
            spare_out: Output::default(),
            convert: Arc::from(Vec::new()),
        }
    }

    /// A channel's decoder (every lane's equals it but for the layout it
    /// learned).
    pub fn shape(&self, channel: usize) -> &FrameShape {
        &self.first.shapes[channel]
    }

    /// Decodes `jobs`, whose data are all within `chunk` when it is given,
    /// and hands the results to `take`, in order, until it fails: first
    /// the results still waiting from the batch before, then those of
    /// `jobs`. When the jobs are many bytes the helper decodes blocks from
    /// the back while this thread decodes and takes them from the front;
    /// the helper's results then wait for the next call (or
    /// [`Lanes::catch_up`]).
    pub fn decode_each<E>(
        &mut self,
        jobs: &[Job<'_>],
        convert: &[Vec<bool>],
        chunk: Option<&Arc<PlainChunk>>,
        mut take: impl FnMut(MessageId, Outcome<'_>) -> Result<(), E>,
    ) -> Result<(), E> {
        let bytes: usize = jobs.iter().map(|j| j.data.len()).sum();
        let batch = match chunk {
            Some(chunk) if bytes >= PARALLEL_MIN_BYTES && Batch::blocks(jobs.len()) >= 2 => {
                self.hand_over(chunk, jobs, convert)
            }
            _ => None,
        };
        // Taken after the hand-over: the helper decodes this batch
        // meanwhile.
        let caught_up = self.catch_up(&mut take);
        let Some(batch) = batch else {
            caught_up?;
            for job in jobs {
                self.first.decode_and_take(job, convert, &mut take)?;
            }
            return Ok(());
        };
        let n = jobs.len();
        // This thread's blocks are the first ones: it took jobs `..here`.
        let mut here = 0;
        let mut taken = caught_up;
        if taken.is_ok() {
            'claiming: while let Some(b) = batch.claim(true) {
                for job in &jobs[block(b, n)] {
                    taken = self.first.decode_and_take(job, convert, &mut take);
                    if taken.is_err() {
                        break 'claiming;
                    }
                }
                here = block(b, n).end;
            }
        }
        // After a failure here the helper stops at its block, and it is
        // waited for even then, so that its next output is the next
        // batch's.
        batch.close();
        drop(batch);
        match self.helper.as_ref().map(|h| h.done.recv()) {
            Some(Ok(out)) => {
                // After a failure nothing more is taken of this batch.
                match taken {
                    Ok(()) => self.waiting = Some(out),
                    Err(_) => self.spare_out = out,
                }
                taken
            }
            // The helper has gone (it cannot, but if it did): there is no
            // helper from now on, and what it claimed is decoded here.
            _ => {
                self.helper = None;
                taken?;
                for job in &jobs[here..] {
                    self.first.decode_and_take(job, convert, &mut take)?;
                }
                Ok(())
            }
        }
    }

    /// Hands the helper's waiting results, if any, to `take`, in order,
    /// until it fails.
    pub fn catch_up<E>(
        &mut self,
        take: &mut impl FnMut(MessageId, Outcome<'_>) -> Result<(), E>,
    ) -> Result<(), E> {
        let Some(out) = self.waiting.take() else {
            return Ok(());
        };
        let taken = out
            .in_job_order()
            .try_for_each(|entry| take(entry.0, out.outcome(entry)));
        self.spare_out = out;
        taken
    }

    /// Sends `jobs` to the helper as a batch, starting it if need be; None
    /// if there is no helper, a job is not within `chunk`, or the jobs are
    /// too many for a batch.
    fn hand_over(
        &mut self,
        chunk: &Arc<PlainChunk>,
        jobs: &[Job<'_>],
        convert: &[Vec<bool>],
    ) -> Option<Arc<Batch>> {
        if *self.convert != *convert {
            self.convert = Arc::from(convert);
        }
        let batch = Arc::new(Batch::new(chunk, jobs, Arc::clone(&self.convert))?);
        if self.helper.is_none() {
            let lane = self.spare.take()?;
            self.helper = Helper::start(lane).ok();
        }
        let helper = self.helper.as_ref()?;
        let work = Work {
            batch: Arc::clone(&batch),
            out: std::mem::take(&mut self.spare_out),
        };
        if helper.work.send(work).is_err() {
            self.helper = None;
            return None;
        }
        Some(batch)
    }
}

impl Drop for Lanes {
    fn drop(&mut self) {
        // Closing the work channel ends the helper's loop.
        if let Some(Helper { work, done, thread }) = self.helper.take() {
            drop((work, done));
            let _ = thread.join();
        }
    }
}

/// A decoded message as the reader hands it over.
pub(super) struct Outcome<'a> {
    pub frame: Result<(u64, f64), &'a str>,
    pub values: &'a [f64],
    pub flags: &'a [bool],
}

impl<'a> Outcome<'a> {
    /// A message's outcome; a bad one has no values or flags.
    fn of(frame: &'a Result<(u64, f64), String>, values: &'a [f64], flags: &'a [bool]) -> Self {
        match frame {
            Ok(frame) => Outcome {
                frame: Ok(*frame),
                values,
                flags,
            },
            Err(e) => Outcome {
                frame: Err(e),
                values: &[],
                flags: &[],
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::frame_decode::Key;
    use super::*;
    use proptest::prelude::*;

    /// Two channels: a state-like one and one with a group and flags.
    fn shape(channel: usize) -> FrameShape {
        let key = |group, key: &str| Key {
            group,
            key: key.into(),
        };
        match channel {
            0 => FrameShape::new(vec![key(None, "u_mps"), key(None, "q_radps")], None),
            _ => FrameShape::new(
                vec![key(None, "a"), key(Some("x"), "u"), key(Some("x"), "w")],
                Some(("saturated", vec!["a".into()])),
            ),
        }
    }

    fn message(channel: usize, k: u64, v: f64, broken: bool) -> String {
        let v = if broken {
            "\"oops\"".to_string()
        } else {
            format!("{v:?}")
        };
        match channel {
            0 => format!(
                r#"{{"k":{k},"t_s":{},"u_mps":{v},"q_radps":-1.5e-7}}"#,
                k as f64 * 1e-3
            ),
            _ => format!(
                r#"{{"k":{k},"t_s":{},"a":{v},"x":{{"u":0.1,"w":{v}}},"saturated":{{"a":{}}}}}"#,
                k as f64 * 1e-3,
                k.is_multiple_of(2)
            ),
        }
    }

    /// A job's result: which, frame or error, value bits, flags.
    type Owned = (MessageId, Result<(u64, f64), String>, Vec<u64>, Vec<bool>);

    /// A `take` that keeps each result in `got`, and fails instead of
    /// keeping the one at `fail_at`.
    fn keeping(
        got: &mut Vec<Owned>,
        fail_at: Option<usize>,
    ) -> impl FnMut(MessageId, Outcome<'_>) -> Result<(), usize> + '_ {
        move |id, o| {
            if fail_at == Some(got.len()) {
                return Err(got.len());
            }
            let values = o.values.iter().map(|v| v.to_bits()).collect();
            got.push((
                id,
                o.frame.map_err(str::to_string),
                values,
                o.flags.to_vec(),
            ));
            Ok(())
        }
    }

    /// Every job's result of batches of `jobs` in a row, one per
    /// `converts`, as the reader takes them (the last batch's waiting
    /// results taken at the end), and whether the helper took part in
    /// every batch.
    fn outcomes(
        lanes: &mut Lanes,
        jobs: &[Job<'_>],
        converts: &[Vec<Vec<bool>>],
        chunk: Option<&Arc<PlainChunk>>,
    ) -> (Vec<Owned>, bool) {
        let mut got = Vec::new();
        let mut helped = true;
        for convert in converts {
            let taken = lanes.decode_each(jobs, convert, chunk, keeping(&mut got, None));
            assert!(taken.is_ok());
            // The helper's results wait exactly when it took part.
            helped &= lanes.waiting.is_some();
        }
        assert!(lanes.catch_up(&mut keeping(&mut got, None)).is_ok());
        (got, helped)
    }

    /// `n` messages of both channels, every `broken`-th one bad, in one
    /// chunk.
    fn chunk_of(n: u64, broken: u64) -> Arc<PlainChunk> {
        let texts: Vec<String> = (0..n)
            .map(|k| {
                message(
                    (k % 2) as usize,
                    k,
                    k as f64 * 0.25,
                    k % broken == broken - 1,
                )
            })
            .collect();
        Arc::new(PlainChunk::from_bytes(texts.concat().into_bytes()))
    }

    /// The jobs of a chunk of concatenated messages, each ending with `}`
    /// followed by `{` or the end.
    fn jobs_of(chunk: &PlainChunk, channel_of: impl Fn(usize) -> usize) -> Vec<Job<'_>> {
        let bytes = chunk.bytes();
        let mut jobs = Vec::new();
        let mut start = 0;
        for end in 1..=bytes.len() {
            if bytes[end - 1] == b'}' && bytes.get(end).is_none_or(|&b| b == b'{') {
                let index = jobs.len();
                let channel = channel_of(index);
                jobs.push(Job {
                    id: MessageId {
                        channel,
                        channel_id: channel as u16,
                        index,
                    },
                    data: &bytes[start..end],
                    cdr: false,
                });
                start = end;
            }
        }
        jobs
    }

    proptest! {
        /// A chunk's messages decoded by the two threads give what one
        /// thread gives, job by job and in order (values, flags and
        /// errors), batch after batch with the helper's results waiting
        /// for the next, whatever the mix of channels and where the bad
        /// messages are.
        #[test]
        fn two_lanes_decode_as_one(
            messages in proptest::collection::vec((0usize..2, any::<f64>(), proptest::bool::weighted(0.02)), (BLOCK_JOBS + 1)..600),
            extra_pad in 0usize..40,
            convert_0 in proptest::collection::vec(any::<bool>(), 2),
            convert_1 in proptest::collection::vec(any::<bool>(), 3),
        ) {
            let texts: Vec<String> = messages
                .iter()
                .enumerate()
                .map(|(k, (channel, v, broken))| message(*channel, k as u64, *v, *broken))
                .collect();
            // Spaces after each message's `{`, enough for a hand-over
            // however few the messages (from two blocks on).
            let bytes: usize = texts.iter().map(String::len).sum();
            let pad = PARALLEL_MIN_BYTES.saturating_sub(bytes).div_ceil(texts.len()) + extra_pad;
            let padded: String = texts
                .iter()
                .map(|t| format!("{{{}{}", " ".repeat(pad), &t[1..]))
                .collect();
            let chunk = Arc::new(PlainChunk::from_bytes(padded.into_bytes()));
            let jobs = jobs_of(&chunk, |i| messages[i].0);
            prop_assert_eq!(jobs.len(), messages.len());
            // Three batches in a row, so that later ones meet layouts
            // learned from the first, and results that waited; the second
            // converts other fields.
            let all = vec![vec![true; 2], vec![true; 3]];
            let converts = [all.clone(), vec![convert_0, convert_1], all];
            let (alone, helped) = outcomes(&mut Lanes::new(2, shape), &jobs, &converts, None);
            prop_assert!(!helped);
            let (two, helped) = outcomes(&mut Lanes::new(2, shape), &jobs, &converts, Some(&chunk));
            prop_assert!(helped, "the helper took no part in a batch");
            prop_assert_eq!(two, alone);
        }
    }

    /// A `take` that fails stops the results there, wherever the result is
    /// (this thread's part, or the helper's, waiting), and the lanes then
    /// decode the next batch as if nothing had happened.
    #[test]
    fn a_failure_stops_at_its_result() {
        let chunk = chunk_of(500, 7);
        let jobs = jobs_of(&chunk, |i| i % 2);
        assert_eq!(jobs.len(), 500);
        let convert = vec![vec![true; 2], vec![true; 3]];
        let converts = [convert.clone()];
        let (want, _) = outcomes(&mut Lanes::new(2, shape), &jobs, &converts, None);
        for fail_at in [0, 1, 63, 64, 250, 437, 499] {
            let mut lanes = Lanes::new(2, shape);
            let mut got = Vec::new();
            let mut failed = None;
            // Two batches at most: the second call takes the first's
            // waiting results first.
            for _ in 0..2 {
                let taken = lanes.decode_each(
                    &jobs,
                    &convert,
                    Some(&chunk),
                    keeping(&mut got, Some(fail_at)),
                );
                if let Err(at) = taken {
                    failed = Some(at);
                    break;
                }
            }
            assert_eq!(failed, Some(fail_at));
            assert_eq!(got[..], want[..fail_at], "failing at {fail_at}");
            let (after, helped) = outcomes(&mut lanes, &jobs, &converts, Some(&chunk));
            assert!(helped);
            assert_eq!(after, want, "after failing at {fail_at}");
        }
    }

    /// The helper's blocks, decoded last first as it claims them, come back
    /// in job order, whatever block they start from.
    #[test]
    fn the_helper_s_blocks_come_back_in_job_order() {
        let chunk = chunk_of(5 * BLOCK_JOBS as u64 - 7, 11);
        let jobs = jobs_of(&chunk, |i| i % 2);
        let convert = vec![vec![true; 2], vec![true; 3]];
        let (want, _) = outcomes(
            &mut Lanes::new(2, shape),
            &jobs,
            std::slice::from_ref(&convert),
            None,
        );
        let batch = Batch::new(&chunk, &jobs, Arc::from(convert)).unwrap();
        assert_eq!(batch.given, 4);
        for first in 0..5 {
            let mut lane = Lane {
                shapes: (0..2).map(shape).collect(),
                scratch: Decoded::default(),
            };
            let mut out = Output::default();
            for b in (first..5).rev() {
                lane.decode_block(&batch, b, &mut out);
            }
            let got: Vec<Owned> = out
                .in_job_order()
                .map(|e| {
                    let o = out.outcome(e);
                    let values = o.values.iter().map(|v| v.to_bits()).collect();
                    (
                        e.0,
                        o.frame.map_err(str::to_string),
                        values,
                        o.flags.to_vec(),
                    )
                })
                .collect();
            assert_eq!(
                got[..],
                want[block(first, jobs.len()).start..],
                "from block {first}"
            );
        }
    }

    /// A batch of two blocks, the fewest handed over: the helper decodes
    /// the second (given) and the calling thread the first.
    #[test]
    fn a_batch_of_two_blocks_is_shared() {
        let texts: Vec<String> = (0..BLOCK_JOBS as u64 + 1)
            .map(|k| format!("{{{}{}", " ".repeat(300), &message(0, k, 0.5, false)[1..]))
            .collect();
        let chunk = Arc::new(PlainChunk::from_bytes(texts.concat().into_bytes()));
        let jobs = jobs_of(&chunk, |_| 0);
        assert_eq!(Batch::blocks(jobs.len()), 2);
        let converts = [vec![vec![true; 2], vec![true; 3]]];
        let (want, _) = outcomes(&mut Lanes::new(2, shape), &jobs, &converts, None);
        let mut lanes = Lanes::new(2, shape);
        let (got, helped) = outcomes(&mut lanes, &jobs, &converts, Some(&chunk));
        assert!(helped);
        assert_eq!(got, want);
    }

    /// A batch whose data are not all within the chunk given is decoded by
    /// the calling thread alone, not by a helper reading the wrong bytes.
    #[test]
    fn a_job_outside_the_chunk_is_decoded_here() {
        let texts: Vec<String> = (0..400).map(|k| message(0, k, 0.5, false)).collect();
        let chunk = Arc::new(PlainChunk::from_bytes(texts.concat().into_bytes()));
        let elsewhere = message(0, 400, 0.25, false);
        let mut jobs = jobs_of(&chunk, |_| 0);
        jobs.push(Job {
            id: MessageId {
                channel: 0,
                channel_id: 0,
                index: 400,
            },
            data: elsewhere.as_bytes(),
            cdr: false,
        });
        let mut lanes = Lanes::new(2, shape);
        let converts = [vec![vec![true; 2], vec![true; 3]]];
        let (got, helped) = outcomes(&mut lanes, &jobs, &converts, Some(&chunk));
        assert!(!helped);
        assert!(lanes.helper.is_none());
        let want = [0.25f64, -1.5e-7].map(f64::to_bits).to_vec();
        assert_eq!(got[400], (jobs[400].id, Ok((400, 0.4)), want, vec![]));
    }
}
