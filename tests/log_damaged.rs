//! Damaged run logs: a log cut short (a killed writer) reads as its intact
//! prefix with `truncated = true`; any corruption gives a result or an
//! error, never a panic or a hang.

mod log_support;
mod tmpfs_support;

use heli::log::{
    read_run_bytes, FrameChannel, Level, LogEncoding, LogError, LogOptions, RunData, RunLogWriter,
    StopKind,
};
use log_support::{event, header, Frame};
use proptest::prelude::*;
use std::path::Path;
use tmpfs_support::Tmpfs;

/// The linear runs' options (zstd, chunks written whole) with another chunk size.
fn zstd_chunks(chunk_size_bytes: u64) -> LogOptions {
    LogOptions {
        chunk_size_bytes,
        ..LogOptions::default()
    }
}

/// What each kind of run writes: linear runs, JSBSim runs (uncompressed,
/// on the caller's thread), and both in the CDR encoding (whose frames are
/// smaller, so a chunk holds more of them).
fn run_kinds() -> [(&'static str, LogOptions); 4] {
    [
        ("linear", LogOptions::default()),
        ("lockstep", LogOptions::lockstep()),
        ("linear-cdr", cdr(LogOptions::default())),
        ("lockstep-cdr", cdr(LogOptions::lockstep())),
    ]
}

fn cdr(options: LogOptions) -> LogOptions {
    LogOptions {
        encoding: LogEncoding::Cdr,
        ..options
    }
}

/// Writes the synthetic run with `options` and returns the file.
fn log_bytes(frames: u64, options: LogOptions) -> Vec<u8> {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let mut w = RunLogWriter::create_with(&path, &header(), options).unwrap();
    w.event(event(0, Level::Info, "trim")).unwrap();
    for k in 0..frames {
        w.frame(&Frame::new(k).record()).unwrap();
    }
    w.finish(StopKind::Completed, "completed").unwrap();
    std::fs::read(&path).unwrap()
}

fn read(bytes: &[u8]) -> Result<RunData, heli::log::LogError> {
    read_run_bytes(Path::new("damaged.mcap"), bytes)
}

/// Where each chunk record ends, and how many `/plant/state` messages it
/// holds — found with the `mcap` crate's indexed reader, independently of
/// our linear reader.
fn chunk_ends_and_plant_counts(full: &[u8]) -> Vec<(usize, usize)> {
    let summary = mcap::Summary::read(full)
        .unwrap()
        .expect("a finished log has a summary");
    summary
        .chunk_indexes
        .iter()
        .map(|idx| {
            let plant = summary
                .stream_chunk(full, idx)
                .unwrap()
                .filter(|m| m.as_ref().unwrap().channel.topic == "/plant/state")
                .count();
            ((idx.chunk_start_offset + idx.chunk_length) as usize, plant)
        })
        .collect()
}

fn assert_prefix(full: &RunData, part: &RunData, cut: usize) {
    for (f, p) in FrameChannel::ALL.map(|c| (full.series(c), part.series(c))) {
        let n = p.len();
        assert!(n <= f.len(), "cut {cut}");
        assert_eq!(p.k[..], f.k[..n], "cut {cut}");
        for (fc, pc) in f.columns.iter().zip(&p.columns) {
            assert!(
                fc[..n]
                    .iter()
                    .zip(pc)
                    .all(|(a, b)| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())),
                "cut {cut}"
            );
        }
    }
    assert_eq!(
        part.events[..],
        full.events[..part.events.len()],
        "cut {cut}"
    );
}

#[test]
fn cut_logs_read_their_complete_chunks() {
    for (kind, options) in run_kinds() {
        cut_log_reads_its_complete_chunks(kind, options);
    }
}

fn cut_log_reads_its_complete_chunks(kind: &str, options: LogOptions) {
    let full_bytes = log_bytes(3000, options);
    let full = read(&full_bytes).unwrap();
    let chunks = chunk_ends_and_plant_counts(&full_bytes);
    assert!(
        chunks.len() >= 4,
        "{kind}: the test needs several chunks, got {}",
        chunks.len()
    );

    // Cut points: inside a chunk, right after a chunk record, inside the
    // message indexes after it, and inside the summary section.
    let mut cuts = Vec::new();
    for i in [1, 2, chunks.len() - 1] {
        let (end, _) = chunks[i];
        let start = chunks[i - 1].0;
        cuts.extend([start + (end - start) / 2, end, end + 5]);
    }
    cuts.push(full_bytes.len() - 20);

    for cut in cuts {
        let part = read(&full_bytes[..cut]).unwrap_or_else(|e| panic!("cut at {cut}: {e}"));
        assert!(
            part.truncated,
            "{kind}: cut at {cut} of {}",
            full_bytes.len()
        );
        let note = part.truncation.as_deref().unwrap();
        assert!(note.contains("ends early"), "{note}");
        let expected_plant: usize = chunks
            .iter()
            .filter(|(end, _)| *end <= cut)
            .map(|(_, n)| n)
            .sum();
        assert_eq!(
            part.plant.len(),
            expected_plant,
            "{kind}: cut at {cut}: {note}"
        );
        assert_prefix(&full, &part, cut);
        // The stop event is the last message: only a cut in the summary keeps it.
        assert_eq!(
            part.stop_event().is_some(),
            cut >= chunks.last().unwrap().0,
            "cut at {cut}"
        );
    }
}

/// Input counts of the fuzz tests below (reported in the task report).
const FLIP_CASES: u32 = 1500;
const TRUNCATIONS: usize = 1000;

#[test]
fn every_truncation_of_a_small_log_reads_or_errs_cleanly() {
    // 16 KiB chunks: a 300-frame log has several, so cuts land everywhere.
    let bytes = log_bytes(300, zstd_chunks(16 * 1024));
    let full = read(&bytes).unwrap();
    let mut inputs = 0;
    let mut prev_frames = 0;
    // About TRUNCATIONS cut points spread over the file, plus every byte of
    // its end (footer and magic).
    let step = (bytes.len() / TRUNCATIONS).max(1);
    let tail = bytes.len().saturating_sub(64);
    for cut in (0..bytes.len()).step_by(step).chain(tail..bytes.len()) {
        inputs += 1;
        if let Ok(part) = read(&bytes[..cut]) {
            assert!(part.truncated);
            assert_prefix(&full, &part, cut);
            // A longer prefix never yields fewer frames.
            assert!(part.plant.len() >= prev_frames, "cut {cut}");
            prev_frames = part.plant.len();
        }
    }
    println!(
        "{inputs} truncations of a {} byte log read without panic",
        bytes.len()
    );
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: FLIP_CASES,
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// Random byte changes anywhere (headers, lengths, compressed data,
    /// JSON in metadata, CDR frames), optionally with a truncation, of a
    /// JSON or a CDR log: no panic, no hang.
    #[test]
    fn corrupted_logs_never_panic(
        flips in prop::collection::vec((any::<prop::sample::Index>(), 1u8..=255), 1..8),
        cut in prop::option::of(any::<prop::sample::Index>()),
        in_cdr in any::<bool>(),
    ) {
        thread_local! {
            static LOGS: [Vec<u8>; 2] = [
                log_bytes(200, zstd_chunks(16 * 1024)),
                log_bytes(200, cdr(zstd_chunks(16 * 1024))),
            ];
        }
        LOGS.with(|logs| {
            let mut bytes = logs[usize::from(in_cdr)].clone();
            for (at, x) in &flips {
                let i = at.index(bytes.len());
                bytes[i] ^= x;
            }
            if let Some(c) = cut {
                bytes.truncate(c.index(bytes.len()));
            }
            // Either outcome is fine; reaching here without a panic is the test.
            let _ = read(&bytes);
        });
    }
}

/// Set for the child process of the killed-writer tests: the log path.
const CHILD_ENV: &str = "HELI_LOG_TEST_CHILD_PATH";
/// `frames`: log frames until killed; `error`: log a few frames and an
/// error event, then wait to be killed.
const CHILD_MODE_ENV: &str = "HELI_LOG_TEST_CHILD_MODE";
/// A file in which the child keeps, after each frame it logged, the number
/// of frames logged so far (8 bytes little-endian at offset 0).
const CHILD_COUNT_ENV: &str = "HELI_LOG_TEST_CHILD_COUNT";
/// Which of [`run_kinds`] the child writes.
const CHILD_KIND_ENV: &str = "HELI_LOG_TEST_CHILD_KIND";

/// The child process. Does nothing unless started by the tests below.
#[test]
#[ignore = "child process of the killed-writer tests"]
fn child_writes_until_killed() {
    let Some(path) = std::env::var_os(CHILD_ENV) else {
        return;
    };
    let kind = std::env::var(CHILD_KIND_ENV).unwrap_or_default();
    let (_, options) = run_kinds()
        .into_iter()
        .find(|(k, _)| *k == kind)
        .expect("a known run kind");
    let mut w = RunLogWriter::create_with(path, &header(), options).unwrap();
    w.event(event(0, Level::Info, "trim")).unwrap();
    let frames: Vec<Frame> = (0..1000).map(Frame::new).collect();
    if std::env::var(CHILD_MODE_ENV).as_deref() == Ok("error") {
        for f in &frames[..10] {
            w.frame(&f.record()).unwrap();
        }
        w.event(event(9, Level::Error, "error")).unwrap();
        loop {
            std::thread::sleep(std::time::Duration::from_secs(1));
        }
    }
    let count = std::env::var_os(CHILD_COUNT_ENV).map(|p| std::fs::File::create(p).unwrap());
    for k in 0.. {
        let mut r = frames[(k % 1000) as usize].record();
        r.k = k;
        r.t_s = k as f64 * 1e-3;
        w.frame(&r).unwrap();
        if let Some(c) = &count {
            std::os::unix::fs::FileExt::write_all_at(c, &(k + 1).to_le_bytes(), 0).unwrap();
        }
    }
}

/// Starts the child in `mode` writing a `kind` log, waits (at most 60 s)
/// until `ready` holds for the file, SIGKILLs it (no destructor, no finish)
/// and reads the log; also the number of frames the child had logged.
fn kill_child_when(mode: &str, kind: &str, ready: impl Fn(&Path) -> bool) -> (RunData, u64) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("killed.mcap");
    let count = dir.path().join("count");
    let mut child = std::process::Command::new(std::env::current_exe().unwrap())
        .args([
            "child_writes_until_killed",
            "--exact",
            "--ignored",
            "--quiet",
        ])
        .env(CHILD_ENV, &path)
        .env(CHILD_MODE_ENV, mode)
        .env(CHILD_KIND_ENV, kind)
        .env(CHILD_COUNT_ENV, &count)
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let mut waited = 0;
    while !ready(&path) {
        if waited == 1200 {
            child.kill().unwrap();
            panic!("the {mode} {kind} child did not get ready in 60 s");
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
        waited += 1;
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let logged = std::fs::read(&count)
        .ok()
        .and_then(|b| {
            b.get(..8)
                .map(|b| u64::from_le_bytes(b.try_into().unwrap()))
        })
        .unwrap_or(0);
    (heli::log::read_run(&path).unwrap(), logged)
}

/// The most frames one chunk of `options` holds (their uncompressed JSON
/// is what fills a chunk), from a finished log's chunk index.
fn frames_per_chunk(options: LogOptions) -> usize {
    let bytes = log_bytes(2000, options);
    chunk_ends_and_plant_counts(&bytes)
        .iter()
        .map(|(_, n)| *n)
        .max()
        .unwrap()
}

/// Frames a paced log's finished chunk takes to reach the file: 64 KiB in
/// 16 KiB slices, one per frame (`src/log/paced.rs`).
const PACED_DRAIN_FRAMES: usize = 4;

/// What a killed or failed log may lack, in frames: one chunk, plus the
/// frames a paced chunk takes to reach the file and the frame in flight.
fn loss_bound(options: LogOptions) -> usize {
    frames_per_chunk(options) + if options.paced { PACED_DRAIN_FRAMES } else { 0 } + 1
}

#[test]
fn killed_writer_leaves_its_complete_chunks() {
    for (kind, options) in run_kinds() {
        let (run, logged) = kill_child_when("frames", kind, |p| {
            std::fs::metadata(p).map_or(0, |m| m.len()) > 3_000_000
        });
        assert!(run.truncated, "{kind}");
        assert!(run.plant.len() > 1000, "{kind}: {} frames", run.plant.len());
        assert!(run.stop_event().is_none(), "{kind}");
        let lost = logged.saturating_sub(run.plant.len() as u64);
        let bound = loss_bound(options);
        assert!(
            lost <= bound as u64,
            "{kind}: {logged} frames logged, {} in the file: {lost} lost, more than one chunk ({bound})",
            run.plant.len()
        );
        println!(
            "killed {kind} writer: {logged} frames logged, {} read, {lost} lost (bound {bound}); {}",
            run.plant.len(),
            run.info.truncation.unwrap()
        );
    }
}

#[test]
fn error_event_reaches_the_file_before_the_writer_is_killed() {
    // Without the flush on error events the event would sit in the open
    // chunk in memory, and this would time out.
    let has_error =
        |p: &Path| heli::log::read_run(p).is_ok_and(|r| r.events.iter().any(|e| e.kind == "error"));
    for (kind, _) in run_kinds() {
        let (run, _) = kill_child_when("error", kind, has_error);
        assert!(run.truncated, "{kind}");
        assert_eq!(run.plant.len(), 10, "{kind}");
        let kinds: Vec<&str> = run.events.iter().map(|e| e.kind.as_str()).collect();
        assert_eq!(kinds, ["trim", "error"], "{kind}");
    }
}

#[test]
fn a_full_disk_finishes_the_log_at_its_last_chunk() {
    for (kind, options) in run_kinds() {
        let disk = Tmpfs::mount("1m");
        let path = disk.path().join("full.mcap");
        let mut w = RunLogWriter::create_with(&path, &header(), options).unwrap();
        w.event(event(0, Level::Info, "trim")).unwrap();
        let frames: Vec<Frame> = (0..1000).map(Frame::new).collect();
        let mut logged = 0u64;
        let error = loop {
            let mut r = frames[(logged % 1000) as usize].record();
            r.k = logged;
            r.t_s = logged as f64 * 1e-3;
            match w.frame(&r) {
                Ok(()) => logged += 1,
                Err(e) => break e,
            }
            assert!(logged < 10_000_000, "{kind}: a 1 MiB disk never filled");
        };
        assert!(
            matches!(&error, LogError::NoSpace { dir, .. } if dir == disk.path()),
            "{kind}: {error}"
        );
        assert!(
            error
                .to_string()
                .starts_with(&format!("no space left on {}", disk.path().display())),
            "{error}"
        );
        assert!(matches!(
            w.finish(StopKind::Completed, "done"),
            Err(LogError::Closed { .. })
        ));
        let run = heli::log::read_run(&path).unwrap();
        assert!(!run.truncated, "{kind}: {:?}", run.truncation);
        let stop = run
            .stop_event()
            .expect("a sealed log ends with its stop event");
        assert_eq!(stop.data["reason"], "error", "{kind}");
        assert!(
            stop.message.contains("no space left on"),
            "{}",
            stop.message
        );
        // The stop event counts the frames the file holds whole.
        let whole = [
            &run.plant,
            &run.actuators,
            &run.controller,
            &run.prediction,
            &run.measured,
            &run.closed_loop,
        ]
        .iter()
        .map(|s| s.len())
        .min()
        .unwrap();
        assert_eq!(stop.data["frames"], whole as u64, "{kind}");
        assert_eq!(stop.k + 1, whole as u64, "{kind}");
        let lost = logged - run.plant.len() as u64;
        let bound = loss_bound(options);
        assert!(
            lost <= bound as u64,
            "{kind}: {lost} frames lost, more than one chunk ({bound})"
        );
        // The mcap crate reads it too, front to back.
        let bytes = std::fs::read(&path).unwrap();
        let messages = mcap::MessageStream::new(&bytes).unwrap().count();
        assert!(messages > 4 * whole, "{kind}: {messages} messages");
        println!("{kind} log on a full 1 MiB disk: {logged} frames logged, {} in the file, {lost} lost (bound {bound})", run.plant.len());

        // The disk already full: the log is not created.
        let filler = disk.path().join("filler");
        let mut f = std::fs::File::create(&filler).unwrap();
        while std::io::Write::write_all(&mut f, &[0u8; 4096]).is_ok() {}
        drop(f);
        let second = disk.path().join("second.mcap");
        let e = RunLogWriter::create_with(&second, &header(), options)
            .err()
            .unwrap();
        assert!(matches!(e, LogError::NoSpace { .. }), "{kind}: {e}");
        assert!(!second.exists(), "{kind}: an empty log was left behind");
    }
}

/// What a re-chunked log holds right after its first chunk.
#[derive(Debug, Clone, Copy)]
enum AfterFirstChunk {
    Nothing,
    /// An `/events` message that is not JSON, last in the first chunk.
    BadEvent,
    /// A second `heli.run` metadata record, between the chunks.
    RunMetadata,
}

/// The synthetic run of `frames` frames re-written by the `mcap` crate's
/// writer (not ours) without the frame messages of frame `gap` (its events
/// kept), its first chunk
/// ending after frame `first_chunk - 1` and followed by `after`; the rest
/// in a second chunk.
fn rechunked(frames: u64, gap: Option<u64>, first_chunk: u64, after: AfterFirstChunk) -> Vec<u8> {
    use mcap::records::{MessageHeader, Metadata};
    use std::collections::{BTreeMap, HashMap};
    let full = log_bytes(frames, LogOptions::default());
    let summary = mcap::Summary::read(&full).unwrap().unwrap();
    let mut out = std::io::Cursor::new(Vec::new());
    let mut w = mcap::WriteOptions::new()
        .chunk_size(None)
        .create(&mut out)
        .unwrap();
    let mut run_metadata = None;
    for index in &summary.metadata_indexes {
        let m = mcap::read::metadata(&full, index).unwrap();
        if m.name == "heli.run" {
            run_metadata = Some(m.clone());
        }
        w.write_metadata(&m).unwrap();
    }
    let mut channels = HashMap::new();
    let mut events = None;
    let mut first_chunk_done = false;
    for m in mcap::MessageStream::new(&full).unwrap() {
        let m = m.unwrap();
        let c = &m.channel;
        let id = *channels.entry(c.id).or_insert_with(|| {
            let schema = c
                .schema
                .as_ref()
                .map_or(0, |s| w.add_schema(&s.name, &s.encoding, &s.data).unwrap());
            w.add_channel(schema, &c.topic, &c.message_encoding, &BTreeMap::new())
                .unwrap()
        });
        if c.topic == "/events" {
            events = Some(id);
        }
        let k = serde_json::from_slice::<serde_json::Value>(&m.data)
            .ok()
            .and_then(|v| v["k"].as_u64());
        if !first_chunk_done && k.is_some_and(|k| k >= first_chunk) {
            first_chunk_done = true;
            if let AfterFirstChunk::BadEvent = after {
                let header = MessageHeader {
                    channel_id: events.unwrap(),
                    sequence: 0,
                    log_time: m.log_time,
                    publish_time: m.publish_time,
                };
                w.write_to_known_channel(&header, b"not an event").unwrap();
            }
            w.flush().unwrap();
            if let AfterFirstChunk::RunMetadata = after {
                let m: &Metadata = run_metadata.as_ref().unwrap();
                w.write_metadata(m).unwrap();
            }
        }
        if k.is_some() && k == gap && c.topic != "/events" {
            continue;
        }
        let header = MessageHeader {
            channel_id: id,
            sequence: m.sequence,
            log_time: m.log_time,
            publish_time: m.publish_time,
        };
        w.write_to_known_channel(&header, &m.data).unwrap();
    }
    w.finish().unwrap();
    drop(w);
    out.into_inner()
}

/// A bad frame is reported before whatever follows it in the file, also
/// when its decoded result still waits to be handed over (the helper's
/// part of a batch waits for the next one, module `frame_batch`): a gap in
/// the last frames of the first chunk, followed by a bad event in the same
/// chunk or by a `heli.run` record out of place after it, is reported as
/// the gap.
#[test]
fn a_bad_frame_is_reported_before_what_follows_it() {
    // 600 frames: the first chunk's 500 frames are thousands of messages,
    // enough for the reader's helper, which decodes the last of them.
    let (frames, first_chunk, gap) = (600, 500, 497);
    let read_err = |bytes: Vec<u8>| read(&bytes).err().map(|e| e.to_string());
    for after in [
        AfterFirstChunk::Nothing,
        AfterFirstChunk::BadEvent,
        AfterFirstChunk::RunMetadata,
    ] {
        let err = read_err(rechunked(frames, Some(gap), first_chunk, after))
            .unwrap_or_else(|| panic!("{after:?}: a log with a gap read as whole"));
        assert!(
            err.contains(&format!("frame k = {gap} was due")),
            "{after:?}: {err}"
        );
        // Without the gap, what follows is an error of its own.
        let other = read_err(rechunked(frames, None, first_chunk, after));
        match after {
            AfterFirstChunk::Nothing => assert_eq!(other, None),
            AfterFirstChunk::BadEvent => {
                let e = other.unwrap();
                assert!(e.contains("/events"), "{e}");
            }
            AfterFirstChunk::RunMetadata => {
                let e = other.unwrap();
                assert!(e.contains("follows the first frame"), "{e}");
            }
        }
    }
}

/// A chunk damaged in place (the file goes on after it) is damage, not the
/// end of a log cut short; frames missing after the last one read, which
/// no gap shows, are damage too: the stop event counts the frames flown.
#[test]
fn damage_that_no_gap_shows_is_damage() {
    let full = log_bytes(600, zstd_chunks(16 * 1024));
    let chunks = mcap::Summary::read(&full).unwrap().unwrap().chunk_indexes;
    assert!(chunks.len() >= 3, "{} chunks", chunks.len());
    for (i, chunk) in chunks.iter().enumerate().take(2) {
        let mut bytes = full.clone();
        // The middle of the chunk: its compressed records.
        bytes[(chunk.chunk_start_offset + chunk.chunk_length / 2) as usize] ^= 0x5a;
        let got = read(&bytes);
        let e = match got {
            Err(e) => e.to_string(),
            Ok(r) => panic!(
                "a damaged chunk {} read: {:?} {}",
                i + 1,
                r.truncation,
                r.plant.len()
            ),
        };
        assert!(
            e.contains(&format!("chunk {} is damaged", i + 1)) && e.contains("goes on after it"),
            "{e}"
        );
    }
    // A record stream that fails other than by ending: the end magic.
    let mut bytes = full.clone();
    *bytes.last_mut().unwrap() ^= 0x01;
    let e = read(&bytes)
        .expect_err("a bad end magic read as whole")
        .to_string();
    assert!(e.contains("its records are damaged"), "{e}");
    let e = read(&rechunked(600, Some(599), 500, AfterFirstChunk::Nothing))
        .expect_err("a log without its last frame read as whole")
        .to_string();
    assert!(
        e.contains("/plant/state has 599 frames, but its stop event says 600 were flown"),
        "{e}"
    );
    let whole = read(&rechunked(600, None, 500, AfterFirstChunk::Nothing)).unwrap();
    assert!(!whole.truncated);
    assert_eq!(whole.plant.len(), 600);
}
