//! Decoding a chunk's frame messages on two threads.
//!
//! Decoding frames is most of a replay's work: on `heli bench replay`'s
//! 3.6 M-frame JSON log the decoding thread worked three times as long as
//! the thread that reads and decompresses the chunks, so the replay waited
//! on one core while the other idled. A batch is the frame messages of one
//! chunk, in file order ([`Job`]s); [`Lanes::decode_each`] splits it in two
//! halves of about equal bytes, one decoded by the calling thread and one
//! by a helper thread (`log-decode`, started with the first batch worth
//! it), each with its own decoders, since a [`FrameShape`] learns the
//! layout of the messages it decodes (`frame_layout`). The reader then
//! takes the results in file order ([`Lanes::decode_each`]), checks frame
//! continuity and feeds the sink as it did message by message.
//!
//! Nothing changes but the time: a message's decoding depends on its bytes
//! and its channel's shape alone (a learned layout decodes exactly as the
//! scanner would), so either half gives the same values, and the first
//! error in file order is the one reported. A batch too small to be worth
//! the hand-over (under [`PARALLEL_MIN_BYTES`]), or one not within a chunk,
//! is decoded by the calling thread alone, and so is every batch if the
//! helper cannot be started or has gone. The reader batches JSON frames
//! only: a CDR frame is read by a length check and loads, too cheap to be
//! worth a batch (module `reader`), and comes here as a batch of one.
//!
//! Why one long-lived helper fed by a channel: a thread pool's idle workers
//! spin waiting for the next batch, and on two cores that spinning took
//! the time of the thread decompressing the chunks (`rayon::join` per
//! chunk: 3.7 s more CPU on the 3.6 M-frame log, and no faster); a thread
//! started per chunk cost its start-up and was often not run at once. The
//! helper holds the chunk it decodes (an [`Arc`]) until it has decoded its
//! half, so memory grows by the decoded values of one chunk: 8 bytes per
//! number, and about 130 bytes per message of job, result and range, in
//! buffers that keep the size of the largest chunk read.

use super::cdr;
use super::chunk::PlainChunk;
use super::frame_decode::{Decoded, FrameShape};
use std::ops::Range;
use std::sync::mpsc::{self, Receiver, SyncSender};
use std::sync::Arc;
use std::thread::JoinHandle;

/// One frame message waiting to be decoded.
pub(super) struct Job<'a> {
    /// The frame channel's index (`FrameChannel::index`).
    pub channel: usize,
    pub channel_id: u16,
    /// The message's index in its channel, for errors.
    pub index: usize,
    pub data: &'a [u8],
    /// Whether the message is CDR (else JSON).
    pub cdr: bool,
}

impl<'a> Job<'a> {
    /// What a lane decodes: channel, data and whether CDR.
    fn parts(&self) -> (usize, &'a [u8], bool) {
        (self.channel, self.data, self.cdr)
    }
}

/// Below this many bytes of messages a batch is decoded by the calling
/// thread alone: a hand-over costs some microseconds, a message's decoding
/// well under one.
pub(super) const PARALLEL_MIN_BYTES: usize = 16 * 1024;

/// One decoded message: its `k` and `t_s` or what is wrong with it, and
/// where its values and flags are in its [`Output`].
type Entry = (Result<(u64, f64), String>, Range<usize>, Range<usize>);

/// What one lane decoded, in job order.
#[derive(Default)]
struct Output {
    entries: Vec<Entry>,
    values: Vec<f64>,
    flags: Vec<bool>,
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

    /// Decodes `(channel, data, cdr)` messages into `out`, cleared first.
    fn decode<'d>(
        &mut self,
        jobs: impl Iterator<Item = (usize, &'d [u8], bool)>,
        convert: &[Vec<bool>],
        out: &mut Output,
    ) {
        out.entries.clear();
        out.values.clear();
        out.flags.clear();
        for job in jobs {
            let decoded = self.decode_one(job, convert);
            let (values, flags) = if decoded.is_ok() {
                let v = out.values.len();
                out.values.extend_from_slice(&self.scratch.values);
                let f = out.flags.len();
                out.flags.extend_from_slice(&self.scratch.flags);
                (v..out.values.len(), f..out.flags.len())
            } else {
                (0..0, 0..0)
            };
            out.entries.push((decoded, values, flags));
        }
    }
}

/// Work for the helper: messages at byte ranges of a chunk, `(channel,
/// range, cdr)`, and the output to fill (handed back and forth, so that
/// its buffers are reused).
struct Work {
    chunk: Arc<PlainChunk>,
    jobs: Vec<(usize, Range<usize>, bool)>,
    convert: Vec<Vec<bool>>,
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
                for w in inbox {
                    let Work {
                        chunk,
                        jobs,
                        convert,
                        mut out,
                    } = w;
                    let bytes = chunk.bytes();
                    let parts = jobs.iter().map(|(c, r, cdr)| (*c, &bytes[r.clone()], *cdr));
                    lane.decode(parts, &convert, &mut out);
                    // The chunk is let go before its results are handed
                    // back, so that it is not alive past the reader's
                    // bound (module `reader`, "Memory").
                    drop(chunk);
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
    first_out: Output,
    /// The helper's lane until the helper starts with it.
    spare: Option<Lane>,
    helper: Option<Helper>,
    /// The helper's output of the last batch.
    second_out: Output,
    /// How many of the last batch's jobs the calling thread decoded.
    split: usize,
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
            first_out: Output::default(),
            spare: Some(lane()),
            helper: None,
            second_out: Output::default(),
            split: 0,
        }
    }

    /// A channel's decoder (every lane's equals it but for the layout it
    /// learned).
    pub fn shape(&self, channel: usize) -> &FrameShape {
        &self.first.shapes[channel]
    }

    /// Decodes `jobs`, whose data are all within `chunk` when it is given,
    /// and hands each result to `take`, in order, until it fails: half on
    /// the helper when they are many bytes, else one by one, each
    /// taken as soon as it is decoded (no copy: that cost a CDR replay a
    /// quarter of its time).
    pub fn decode_each<E>(
        &mut self,
        jobs: &[Job<'_>],
        convert: &[Vec<bool>],
        chunk: Option<&Arc<PlainChunk>>,
        mut take: impl FnMut(&Job<'_>, Outcome<'_>) -> Result<(), E>,
    ) -> Result<(), E> {
        let bytes: usize = jobs.iter().map(|j| j.data.len()).sum();
        let split = match chunk {
            Some(chunk) if bytes >= PARALLEL_MIN_BYTES => {
                // Halves of about equal bytes: a controller message is four
                // times a state's.
                let mut sum = 0;
                let split = jobs
                    .iter()
                    .position(|j| {
                        sum += j.data.len();
                        2 * sum >= bytes
                    })
                    .map_or(jobs.len(), |i| i + 1);
                // Nothing to hand over when the last message is half the bytes.
                (split < jobs.len() && self.hand_over(chunk, &jobs[split..], convert))
                    .then_some(split)
            }
            _ => None,
        };
        let Some(split) = split else {
            self.split = jobs.len();
            for job in jobs {
                let frame = self.first.decode_one(job.parts(), convert);
                let scratch = &self.first.scratch;
                take(job, Outcome::of(&frame, &scratch.values, &scratch.flags))?;
            }
            return Ok(());
        };
        let (mine, theirs) = jobs.split_at(split);
        self.split = split;
        self.first
            .decode(mine.iter().map(Job::parts), convert, &mut self.first_out);
        match self.helper.as_ref().map(|h| h.done.recv()) {
            Some(Ok(out)) => self.second_out = out,
            // The helper has gone (it cannot, but if it did): its half
            // here, and no helper from now on.
            _ => {
                self.helper = None;
                let mut out = Output::default();
                self.first
                    .decode(theirs.iter().map(Job::parts), convert, &mut out);
                self.second_out = out;
            }
        }
        for (i, job) in jobs.iter().enumerate() {
            take(job, self.get(i))?;
        }
        Ok(())
    }

    /// Sends `jobs` to the helper, starting it if need be; false if there
    /// is no helper or a job is not within `chunk`.
    fn hand_over(
        &mut self,
        chunk: &Arc<PlainChunk>,
        jobs: &[Job<'_>],
        convert: &[Vec<bool>],
    ) -> bool {
        let bytes = chunk.bytes();
        let base = bytes.as_ptr() as usize;
        let mut at = Vec::with_capacity(jobs.len());
        for j in jobs {
            let start = (j.data.as_ptr() as usize).wrapping_sub(base);
            let range = start..start.saturating_add(j.data.len());
            if bytes.get(range.clone()).map(<[u8]>::as_ptr) != Some(j.data.as_ptr()) {
                return false;
            }
            at.push((j.channel, range, j.cdr));
        }
        if self.helper.is_none() {
            let Some(lane) = self.spare.take() else {
                return false;
            };
            self.helper = Helper::start(lane).ok();
        }
        let Some(helper) = &self.helper else {
            return false;
        };
        let work = Work {
            chunk: Arc::clone(chunk),
            jobs: at,
            convert: convert.to_vec(),
            out: std::mem::take(&mut self.second_out),
        };
        if helper.work.send(work).is_err() {
            self.helper = None;
            return false;
        }
        true
    }

    /// Job `i`'s result of the last batch split.
    fn get(&self, i: usize) -> Outcome<'_> {
        let (out, i) = if i < self.split {
            (&self.first_out, i)
        } else {
            (&self.second_out, i - self.split)
        };
        let (frame, values, flags) = &out.entries[i];
        Outcome::of(
            frame,
            &out.values[values.clone()],
            &out.flags[flags.clone()],
        )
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

    /// A job's result: frame or error, value bits, flags.
    type Owned = (Result<(u64, f64), String>, Vec<u64>, Vec<bool>);

    /// Every job's result, as the reader takes them, and whether the
    /// helper decoded part of them.
    fn outcomes(
        lanes: &mut Lanes,
        jobs: &[Job<'_>],
        convert: &[Vec<bool>],
        chunk: Option<&Arc<PlainChunk>>,
    ) -> (Vec<Owned>, bool) {
        let mut got = Vec::new();
        let taken: Result<(), ()> = lanes.decode_each(jobs, convert, chunk, |_, o| {
            let values = o.values.iter().map(|v| v.to_bits()).collect();
            got.push((o.frame.map_err(str::to_string), values, o.flags.to_vec()));
            Ok(())
        });
        assert!(taken.is_ok());
        (got, lanes.split < jobs.len())
    }

    proptest! {
        /// A chunk's messages decoded half by the helper give what one
        /// thread gives, job by job (values, flags and errors), whatever
        /// the mix of channels and where the bad messages are.
        #[test]
        fn two_lanes_decode_as_one(
            messages in proptest::collection::vec((0usize..2, any::<f64>(), proptest::bool::weighted(0.02)), 200..600),
        ) {
            let mut bytes = Vec::new();
            let mut at = Vec::new();
            for (k, (channel, v, broken)) in messages.iter().enumerate() {
                let text = message(*channel, k as u64, *v, *broken);
                at.push((*channel, bytes.len()..bytes.len() + text.len()));
                bytes.extend_from_slice(text.as_bytes());
            }
            prop_assume!(bytes.len() >= PARALLEL_MIN_BYTES);
            let chunk = Arc::new(PlainChunk::from_bytes(bytes));
            let jobs: Vec<Job<'_>> = at
                .iter()
                .enumerate()
                .map(|(index, (channel, r))| Job {
                    channel: *channel,
                    channel_id: *channel as u16,
                    index,
                    data: &chunk.bytes()[r.clone()],
                    cdr: false,
                })
                .collect();
            let convert = vec![vec![true; 2], vec![true; 3]];
            let (alone, helped) = outcomes(&mut Lanes::new(2, shape), &jobs, &convert, None);
            prop_assert!(!helped);
            let mut two = Lanes::new(2, shape);
            // Twice, so that the second batch meets layouts learned from the first.
            for _ in 0..2 {
                let (split, helped) = outcomes(&mut two, &jobs, &convert, Some(&chunk));
                prop_assert!(helped, "the helper took no part");
                prop_assert_eq!(&split, &alone);
            }
        }
    }

    /// A batch whose data are not all within the chunk given is decoded by
    /// the calling thread alone, not by a helper reading the wrong bytes.
    #[test]
    fn a_job_outside_the_chunk_is_decoded_here() {
        let texts: Vec<String> = (0..400).map(|k| message(0, k, 0.5, false)).collect();
        let chunk = Arc::new(PlainChunk::from_bytes(texts.concat().into_bytes()));
        let elsewhere = message(0, 400, 0.25, false);
        let mut jobs = Vec::new();
        let mut at = 0;
        for (index, text) in texts.iter().enumerate() {
            jobs.push(Job {
                channel: 0,
                channel_id: 0,
                index,
                data: &chunk.bytes()[at..at + text.len()],
                cdr: false,
            });
            at += text.len();
        }
        jobs.push(Job {
            channel: 0,
            channel_id: 0,
            index: 400,
            data: elsewhere.as_bytes(),
            cdr: false,
        });
        let mut lanes = Lanes::new(2, shape);
        let convert = [vec![true; 2], vec![true; 3]];
        let (got, helped) = outcomes(&mut lanes, &jobs, &convert, Some(&chunk));
        assert!(!helped);
        assert!(lanes.helper.is_none());
        let want = [0.25f64, -1.5e-7].map(f64::to_bits).to_vec();
        assert_eq!(got[400], (Ok((400, 0.4)), want, vec![]));
    }
}
