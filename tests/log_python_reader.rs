//! The official Python `mcap` reader reads our logs, in both encodings:
//! every JSON message validates against its channel's JSON Schema, every
//! CDR message decodes with the reference ROS 2 decoder against its
//! `ros2msg` schema (`scripts/check_mcap.py`, run in the project venv from
//! `heli::pyenv::ensure()`).

mod log_support;

use heli::log::{Level, LogEncoding, LogOptions, RunLogWriter, StopKind};
use log_support::{event, header, Frame};
use serde_json::Value;
use std::process::Command;

const FRAMES: u64 = 2000;

#[test]
fn python_mcap_reader_validates_every_message() {
    let summary = python_mcap_reader_validates_every_message_in(LogEncoding::Json);
    assert_eq!(
        summary["first"].as_object().map(|o| o.len()),
        Some(6),
        "{summary}"
    );
}

/// Every CDR message decodes, and the first frame of each channel decodes
/// to what the JSON log of the same run holds (Python's reading of both).
#[test]
fn python_mcap_reader_decodes_every_cdr_message() {
    let cdr = python_mcap_reader_validates_every_message_in(LogEncoding::Cdr);
    let json = python_mcap_reader_validates_every_message_in(LogEncoding::Json);
    assert_eq!(cdr["first"].as_object().map(|o| o.len()), Some(6), "{cdr}");
    assert_eq!(cdr["first"], json["first"]);
}

/// Writes the synthetic run in `encoding`, checks it with
/// `check_mcap.py`, and returns its summary.
fn python_mcap_reader_validates_every_message_in(encoding: LogEncoding) -> Value {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let options = LogOptions {
        encoding,
        ..LogOptions::default()
    };
    let mut w = RunLogWriter::create_with(&path, &header(), options).unwrap();
    w.event(event(0, Level::Info, "trim")).unwrap();
    for k in 0..FRAMES {
        w.frame(&Frame::new(k).record()).unwrap();
    }
    w.event(event(FRAMES - 1, Level::Error, "error")).unwrap();
    w.finish(StopKind::Diverged, "diverged: |theta| > 1 rad")
        .unwrap();

    let env = heli::pyenv::ensure().expect("the project venv (heli setup)");
    let out = Command::new(env.python())
        .arg(env.script("check_mcap.py"))
        .arg(&path)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "check_mcap.py failed ({}):\n{stdout}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    println!("check_mcap.py: {stdout}");
    let summary: Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(summary["failure_count"], 0, "{stdout}");
    for topic in [
        "/plant/state",
        "/actuators",
        "/controller",
        "/linear/prediction",
        "/plant/measured",
        "/linear/closed_loop",
    ] {
        assert_eq!(summary["messages"][topic], FRAMES, "{topic}: {stdout}");
    }
    assert_eq!(summary["messages"]["/events"], 3, "{stdout}");
    // The events again as foxglove.Log, and a foxglove.FrameTransform per
    // frame with a pose, each checked against its schema above.
    assert_eq!(summary["messages"]["/log"], 3, "{stdout}");
    let poses = (0..FRAMES)
        .filter(|&k| Frame::new(k).pose.is_some())
        .count();
    assert_eq!(summary["messages"]["/tf"], poses, "{stdout}");
    assert_eq!(summary["stop"]["data"]["reason"], "diverged", "{stdout}");
    assert_eq!(summary["stop"]["level"], "error", "{stdout}");
    summary
}
