//! `heli replay` on damaged and foreign files: a log cut short replays its
//! prefix and says so; a newer schema, a run setup the writer refuses, a
//! non-MCAP file and a missing file are input errors (exit 2) with clear
//! messages.

mod replay_support;

use heli::log::{RunLogWriter, StopKind, Versions, LOG_SCHEMA_VERSION};
use replay_support::{heli, json_of, small_header, write_frames, write_linear_run};

#[test]
fn truncated_logs_replay_their_prefix_and_say_so() {
    let dir = tempfile::tempdir().unwrap();
    let full = dir.path().join("full.mcap");
    write_linear_run(&full, 3000);
    let bytes = std::fs::read(&full).unwrap();
    let whole = json_of(&heli(&["replay", full.to_str().unwrap(), "--json"]));
    assert_eq!(whole["truncated"], false);
    assert_eq!(whole["frames"], 3001);
    let mut frames_seen = vec![];
    for percent in [35, 60, 85, 99] {
        let cut = dir.path().join(format!("cut{percent}.mcap"));
        std::fs::write(&cut, &bytes[..bytes.len() * percent / 100]).unwrap();
        let out = heli(&["replay", cut.to_str().unwrap(), "--json"]);
        assert!(
            out.status.success(),
            "{percent}%: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v = json_of(&out);
        assert_eq!(v["truncated"], true, "{percent}%");
        let why = v["truncation"].as_str().unwrap();
        assert!(
            why.contains("ends early") && why.contains("frame k = "),
            "{why}"
        );
        let frames = v["frames"].as_u64().unwrap();
        // A cut inside the data loses frames and the stop event; a cut in
        // the summary (the last percent) loses neither, but is still told.
        let lost_data = frames < 3001;
        assert!(
            frames > 0 && (lost_data || percent == 99),
            "{percent}%: {frames}"
        );
        assert_eq!(v["stop"].is_null(), lost_data, "{percent}%");
        let c = &v["comparisons"][0];
        assert!(c["frames"].as_u64().unwrap() <= frames);
        // Same model, same delay: the prefix still compares exactly.
        for s in c["states"].as_array().unwrap() {
            assert!(s["rms"].as_f64().unwrap() < 1e-9, "{s}");
        }
        frames_seen.push(frames);
        let text = heli(&["replay", cut.to_str().unwrap()]);
        assert!(text.status.success());
        let text = String::from_utf8_lossy(&text.stdout);
        assert!(text.contains("TRUNCATED"), "{text}");
        assert_eq!(text.contains("no stop event"), lost_data, "{text}");
    }
    assert!(
        frames_seen.windows(2).all(|w| w[0] <= w[1]),
        "{frames_seen:?}"
    );
    // Cut inside the header: not a run log, said so.
    let head = dir.path().join("head.mcap");
    std::fs::write(&head, &bytes[..40]).unwrap();
    let out = heli(&["replay", head.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("metadata"));
}

#[test]
fn newer_schema_is_a_clear_input_error() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("future.mcap");
    let mut h = small_header(&["u_mps"], 0.01, 1.0);
    h.versions = Versions {
        log_schema: LOG_SCHEMA_VERSION + 1,
        ..Versions::current(None, None)
    };
    RunLogWriter::create(&path, &h)
        .unwrap()
        .finish(StopKind::Completed, "done")
        .unwrap();
    let out = heli(&["replay", path.to_str().unwrap(), "--json"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(out.stdout.is_empty());
    let err = String::from_utf8_lossy(&out.stderr);
    let found = format!("version {}", LOG_SCHEMA_VERSION + 1);
    let supported = format!("up to version {LOG_SCHEMA_VERSION}");
    assert!(err.contains(&found) && err.contains(&supported), "{err}");
}

/// A run setup the writer would refuse (here a negative `dt_s`, patched
/// into a log's metadata in place) is an input error when read, naming the
/// field, not a replay with every time scaled by it.
#[test]
fn a_setup_the_writer_refuses_is_refused_when_read() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad-dt.mcap");
    let frames = vec![vec![0.1]; 20];
    write_frames(
        &path,
        &small_header(&["u_mps"], 0.01, 1.0),
        &frames,
        &frames,
    );
    let mut bytes = std::fs::read(&path).unwrap();
    let (good, bad) = (&b"\"dt_s\":0.01"[..], &b"\"dt_s\":-0.1"[..]);
    let at = bytes
        .windows(good.len())
        .position(|w| w == good)
        .expect("the setup's dt_s in the metadata");
    bytes[at..at + bad.len()].copy_from_slice(bad);
    std::fs::write(&path, &bytes).unwrap();
    let out = heli(&["replay", path.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("dt_s") && err.contains("-0.1"), "{err}");
}

#[test]
fn foreign_and_missing_files_are_input_errors() {
    let dir = tempfile::tempdir().unwrap();
    let text = dir.path().join("notes.mcap");
    std::fs::write(&text, "not a log\n").unwrap();
    let out = heli(&["replay", text.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not an MCAP file"));
    let missing = dir.path().join("missing.mcap");
    let out = heli(&["replay", missing.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("missing.mcap"));
    // --delay-frames only means something with --model.
    let out = heli(&["replay", text.to_str().unwrap(), "--delay-frames", "1"]);
    assert_eq!(out.status.code(), Some(2));
}
