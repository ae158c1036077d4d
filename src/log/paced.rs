//! The run log's file as the MCAP writer sees it. The writer hands over a
//! whole chunk at once (64 KiB uncompressed in a JSBSim run), and the
//! kernel's copy of a whole chunk lasts several host steps, none of which
//! it would overlap. A [`PacedFile`] queues the bytes in memory
//! instead, and its [`Pump`] moves at most [`SLICE_BYTES`] of them to the
//! file per call: the writer pumps once per frame, inside the time the
//! frame waits for the host anyway.
//!
//! Without pacing ([`paced`] with `false`, linear runs) every write goes
//! straight through.
//!
//! # A full disk
//!
//! Every write to the file first makes sure that the file has blocks
//! allocated (`fallocate` with `FALLOC_FL_KEEP_SIZE`, which leaves the
//! file's length alone) for the bytes written plus [`TAIL_RESERVE_BYTES`];
//! when the filesystem has no room for that, the write fails with `ENOSPC`
//! before a byte of it reaches the file. The writer marks each record
//! boundary it passes ([`Pump::mark`]) and the queue keeps the last one
//! that is wholly in the file ([`Pump::complete`]). After a failure
//! [`Pump::seal`] writes a short ending over whatever follows that
//! boundary: into blocks the file already holds, so it needs no free space
//! on a filesystem that overwrites in place (ext4, xfs, tmpfs; a
//! copy-on-write filesystem such as btrfs may still refuse it, and the log
//! then ends at its last complete chunk). A filesystem without `fallocate`
//! gets the same ending on a best-effort basis. [`Pump::release`] gives the
//! blocks reserved past the end back when the log is finished; a killed
//! process leaves them allocated (at most [`TAIL_RESERVE_BYTES`] +
//! [`RESERVE_STEP_BYTES`]) until the file is next truncated or removed.
//!
//! The queue is shared between the MCAP writer, which owns the
//! [`PacedFile`], and the [`Pump`], because the `mcap` crate gives no access
//! to its writer's sink until it is finished; the lock is never contended
//! (both halves live on one thread).

use std::collections::VecDeque;
use std::fs::File;
use std::io::{self, Seek, SeekFrom, Write};
use std::os::fd::AsRawFd;
use std::os::unix::fs::FileExt;
use std::sync::{Arc, Mutex, MutexGuard};

/// Bytes moved to the file per [`Pump::pump`]: a copy well inside a host
/// step (README, "The measurements behind the constants"), and a 64 KiB
/// chunk drains in 4 frames while the next one takes about 34 to fill.
pub const SLICE_BYTES: usize = 16 * 1024;

/// Bytes kept allocated past the last byte written, for the ending
/// [`Pump::seal`] writes: a stop event whose message names the log's path
/// (at most `PATH_MAX`, 4096 bytes, twice that JSON-escaped) and four short
/// records.
pub const TAIL_RESERVE_BYTES: u64 = 64 * 1024;

/// Bytes allocated beyond the need per `fallocate`, so that a run makes one
/// such call per megabyte of log rather than one per chunk.
pub const RESERVE_STEP_BYTES: u64 = 1024 * 1024;

/// What the writer had written at a record boundary.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Mark {
    /// Frames whose every message lies before the boundary.
    pub frames: u64,
    /// The last such frame's `k` and `t_s` (0 before the first).
    pub k: u64,
    pub t_s: f64,
}

struct Queue {
    file: File,
    /// Bytes not yet in the file, from `pending[start..]`.
    pending: Vec<u8>,
    start: usize,
    paced: bool,
    /// Bytes accepted so far: the position the MCAP writer sees.
    accepted: u64,
    /// Bytes in the file.
    written: u64,
    /// The file holds blocks up to this offset; None once the filesystem
    /// refused to preallocate (no `fallocate`).
    reserved_to: Option<u64>,
    /// Boundaries accepted but not yet wholly in the file.
    boundaries: VecDeque<(u64, Mark)>,
    /// The last boundary wholly in the file.
    complete: (u64, Mark),
    /// Set by [`Pump::seal`]: nothing more reaches the file.
    sealed: bool,
}

impl Queue {
    /// Writes up to `limit` pending bytes.
    fn write_out(&mut self, limit: usize) -> io::Result<()> {
        let end = self.pending.len().min(self.start.saturating_add(limit));
        let bytes = std::mem::take(&mut self.pending);
        let result = self.write_file(&bytes[self.start..end]);
        self.pending = bytes;
        result?;
        self.start = end;
        if self.start == self.pending.len() {
            self.pending.clear();
            self.start = 0;
        }
        Ok(())
    }

    /// Appends `bytes` to the file, inside the reservation.
    fn write_file(&mut self, mut bytes: &[u8]) -> io::Result<()> {
        if self.sealed {
            return Err(io::Error::other(
                "the run log was closed after a write failed",
            ));
        }
        self.reserve(self.written + bytes.len() as u64 + TAIL_RESERVE_BYTES)?;
        while !bytes.is_empty() {
            match self.file.write(bytes) {
                Ok(0) => return Err(io::ErrorKind::WriteZero.into()),
                Ok(n) => {
                    self.written += n as u64;
                    bytes = &bytes[n..];
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
        while let Some(&(at, mark)) = self.boundaries.front() {
            if at > self.written {
                break;
            }
            self.complete = (at, mark);
            self.boundaries.pop_front();
        }
        Ok(())
    }

    /// Makes the file hold blocks up to `need` (module doc).
    fn reserve(&mut self, need: u64) -> io::Result<()> {
        let Some(reserved_to) = self.reserved_to else {
            return Ok(());
        };
        if need <= reserved_to {
            return Ok(());
        }
        // The step first; on a nearly full disk just what is needed.
        for end in [need + RESERVE_STEP_BYTES, need] {
            match fallocate_keep_size(&self.file, self.written, end - self.written) {
                Ok(()) => {
                    self.reserved_to = Some(end);
                    return Ok(());
                }
                Err(e) if e.raw_os_error() == Some(libc::ENOSPC) => continue,
                Err(e) if unsupported(&e) => {
                    self.reserved_to = None;
                    return Ok(());
                }
                Err(e) => return Err(e),
            }
        }
        Err(io::Error::from_raw_os_error(libc::ENOSPC))
    }
}

/// Allocates blocks for `len` bytes at `offset` without changing the
/// file's length.
fn fallocate_keep_size(file: &File, offset: u64, len: u64) -> io::Result<()> {
    let (Ok(offset), Ok(len)) = (i64::try_from(offset), i64::try_from(len)) else {
        return Err(io::Error::from_raw_os_error(libc::EFBIG));
    };
    loop {
        // SAFETY: a valid open descriptor; fallocate touches no memory.
        let rc =
            unsafe { libc::fallocate(file.as_raw_fd(), libc::FALLOC_FL_KEEP_SIZE, offset, len) };
        if rc == 0 {
            return Ok(());
        }
        let e = io::Error::last_os_error();
        if e.kind() != io::ErrorKind::Interrupted {
            return Err(e);
        }
    }
}

/// The filesystem (or the file's kind) cannot preallocate.
fn unsupported(e: &io::Error) -> bool {
    matches!(
        e.raw_os_error(),
        Some(libc::EOPNOTSUPP | libc::ENOSYS | libc::EINVAL | libc::ENODEV | libc::ESPIPE)
    )
}

/// The sink the MCAP writer writes to.
pub struct PacedFile(Arc<Mutex<Queue>>);

/// Moves queued bytes to the file.
pub struct Pump(Arc<Mutex<Queue>>);

/// A sink over `file` and its pump; `paced = false` writes straight through.
pub fn paced(file: File, paced: bool) -> (PacedFile, Pump) {
    let queue = Arc::new(Mutex::new(Queue {
        file,
        pending: Vec::new(),
        start: 0,
        paced,
        accepted: 0,
        written: 0,
        reserved_to: Some(0),
        boundaries: VecDeque::new(),
        complete: (0, Mark::default()),
        sealed: false,
    }));
    (PacedFile(Arc::clone(&queue)), Pump(queue))
}

fn lock(queue: &Mutex<Queue>) -> MutexGuard<'_, Queue> {
    // A panic while holding the lock cannot leave the queue inconsistent
    // (`write_out` updates `start` only after a successful write).
    queue
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

impl Write for PacedFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let mut q = lock(&self.0);
        if q.sealed {
            return Err(io::Error::other(
                "the run log was closed after a write failed",
            ));
        }
        if q.paced {
            q.pending.extend_from_slice(buf);
        } else {
            q.write_file(buf)?;
        }
        q.accepted += buf.len() as u64;
        Ok(buf.len())
    }

    fn flush(&mut self) -> io::Result<()> {
        let mut q = lock(&self.0);
        q.write_out(usize::MAX)?;
        q.file.flush()
    }
}

/// Only reports the position (`stream_position`, all the MCAP writer asks
/// for when it does not seek back to patch chunk headers): the queue
/// cannot move bytes it has not written yet.
impl Seek for PacedFile {
    fn seek(&mut self, pos: SeekFrom) -> io::Result<u64> {
        match pos {
            SeekFrom::Current(0) => Ok(lock(&self.0).accepted),
            other => Err(io::Error::new(
                io::ErrorKind::Unsupported,
                format!("the run log's file only appends; cannot seek to {other:?}"),
            )),
        }
    }
}

impl Pump {
    /// Moves up to [`SLICE_BYTES`] queued bytes to the file.
    pub fn pump(&self) -> io::Result<()> {
        lock(&self.0).write_out(SLICE_BYTES)
    }

    /// Moves every queued byte to the file.
    pub fn drain(&self) -> io::Result<()> {
        lock(&self.0).write_out(usize::MAX)
    }

    /// The file's length on disk (after [`Pump::drain`], the whole log).
    pub fn file_len(&self) -> io::Result<u64> {
        Ok(lock(&self.0).file.metadata()?.len())
    }

    /// Notes that the bytes accepted so far end at a record boundary, where
    /// the writer had written `mark`. Only the first mark at a position
    /// counts: later ones describe records still held in the MCAP writer's
    /// open chunk, not in the bytes before the boundary.
    pub fn mark(&self, mark: Mark) {
        let mut q = lock(&self.0);
        let at = q.accepted;
        let last = q.boundaries.back().map_or(q.complete.0, |b| b.0);
        if at <= last {
            return;
        }
        if at <= q.written {
            q.complete = (at, mark);
        } else {
            q.boundaries.push_back((at, mark));
        }
    }

    /// The mark of the last record boundary wholly in the file.
    pub fn complete(&self) -> Mark {
        lock(&self.0).complete.1
    }

    /// After a failed write: drops what is queued, writes `tail` at the last
    /// complete boundary (over any partial record after it) and ends the
    /// file there. Nothing reaches the file afterwards.
    pub fn seal(&self, tail: &[u8]) -> io::Result<()> {
        let mut q = lock(&self.0);
        q.sealed = true;
        q.pending = Vec::new();
        q.start = 0;
        q.boundaries.clear();
        let at = q.complete.0;
        let written = q.file.write_all_at(tail, at);
        let end = if written.is_ok() {
            at + tail.len() as u64
        } else {
            at
        };
        let cut = q.file.set_len(end);
        written.and(cut)
    }

    /// Gives back the blocks reserved past the file's end (after
    /// [`Pump::drain`], when the log is finished).
    pub fn release(&self) -> io::Result<()> {
        let q = lock(&self.0);
        match q.reserved_to {
            Some(to) if to > q.written => q.file.set_len(q.written),
            _ => Ok(()),
        }
    }

    /// Whether the file still has a name: false once it was removed (or
    /// its directory was) while open.
    pub fn file_linked(&self) -> io::Result<bool> {
        use std::os::unix::fs::MetadataExt;
        Ok(lock(&self.0).file.metadata()?.nlink() > 0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Read;

    fn contents(path: &std::path::Path) -> Vec<u8> {
        let mut v = Vec::new();
        File::open(path).unwrap().read_to_end(&mut v).unwrap();
        v
    }

    #[test]
    fn paced_bytes_reach_the_file_a_slice_per_pump_and_in_order() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f");
        let (mut sink, pump) = paced(File::create(&path).unwrap(), true);
        let data: Vec<u8> = (0..(2 * SLICE_BYTES + 100)).map(|i| i as u8).collect();
        sink.write_all(&data[..SLICE_BYTES + 50]).unwrap();
        assert!(contents(&path).is_empty(), "nothing written before a pump");
        pump.pump().unwrap();
        assert_eq!(contents(&path), data[..SLICE_BYTES]);
        sink.write_all(&data[SLICE_BYTES + 50..]).unwrap();
        pump.pump().unwrap();
        assert_eq!(contents(&path), data[..2 * SLICE_BYTES]);
        pump.drain().unwrap();
        assert_eq!(contents(&path), data);
        assert_eq!(pump.file_len().unwrap(), data.len() as u64);
        pump.pump().unwrap();
        assert_eq!(
            contents(&path),
            data,
            "pumping an empty queue writes nothing"
        );
        assert_eq!(sink.stream_position().unwrap(), data.len() as u64);
        assert!(sink.seek(SeekFrom::Start(0)).is_err());
    }

    #[test]
    fn unpaced_bytes_go_straight_through() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f");
        let (mut sink, _pump) = paced(File::create(&path).unwrap(), false);
        sink.write_all(b"chunk").unwrap();
        assert_eq!(contents(&path), b"chunk");
    }
}
