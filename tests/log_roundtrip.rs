//! Run logs written by `RunLogWriter` read back identically with `read_run`,
//! in either encoding of the frame channels (JSON and CDR): every number
//! bit for bit (non-finite ↔ NaN), every event, every metadata record; and
//! the writer and reader refuse what they must.

mod log_support;

use heli::log::{
    read_run, read_run_bytes, FrameChannel, Level, LogEncoding, LogError, LogOptions, RunData,
    RunLogWriter, StopKind, Versions, LOG_SCHEMA_VERSION,
};
use log_support::{event, header, same, Frame, MODEL_INPUTS, MODEL_STATES};
use std::path::Path;

const FRAMES: u64 = 3000;

/// Writes the synthetic run with `options`: frames 0..n, events at a few
/// frames.
fn write_run(path: &Path, n: u64, options: LogOptions) -> (Vec<Frame>, Vec<heli::log::Event>) {
    let mut w = RunLogWriter::create_with(path, &header(), options).unwrap();
    let mut frames = Vec::new();
    let mut events = vec![event(0, Level::Info, "trim")];
    w.event(events[0].clone()).unwrap();
    for k in 0..n {
        let f = Frame::new(k);
        w.frame(&f.record()).unwrap();
        frames.push(f);
        if k == n / 3 {
            events.push(event(k, Level::Warning, "saturation_begin"));
            w.event(events.last().unwrap().clone()).unwrap();
        }
    }
    let summary = w
        .finish(StopKind::Completed, "completed: reached duration_s")
        .unwrap();
    assert_eq!(summary.frames, n);
    // 6 frame channels (with `/plant/measured` and `/linear/closed_loop`), `/tf` for the frames with
    // a pose, and the events above and the stop event each on `/events` and
    // `/log`.
    let poses = frames.iter().filter(|f| f.pose.is_some()).count() as u64;
    assert_eq!(
        summary.messages,
        6 * n + poses + 2 * (events.len() as u64 + 1)
    );
    assert_eq!(summary.events, events.len() as u64 + 1);
    (frames, events)
}

fn assert_column(
    run: &RunData,
    series: &heli::log::Series,
    name: &str,
    want: impl Fn(&Frame) -> f64,
    frames: &[Frame],
) {
    let col = series
        .column(name)
        .unwrap_or_else(|| panic!("no column {name} in {:?}", series.names));
    assert_eq!(col.len(), frames.len(), "{name}");
    for (f, &got) in frames.iter().zip(col) {
        let exp = want(f);
        assert!(
            same(exp, got),
            "{name} at k = {}: wrote {exp:e} ({:#x}), read {got:e} ({:#x}) from {}",
            f.k,
            exp.to_bits(),
            got.to_bits(),
            run.path.display()
        );
    }
}

#[test]
fn round_trip_is_exact() {
    round_trip_is_exact_in(LogEncoding::Json);
}

#[test]
fn cdr_round_trip_is_exact() {
    round_trip_is_exact_in(LogEncoding::Cdr);
}

/// The two encodings of one run read back as the same run, but for the
/// schema version each states.
#[test]
fn both_encodings_read_back_the_same_run() {
    let dir = tempfile::tempdir().unwrap();
    let [json, cdr] = [LogEncoding::Json, LogEncoding::Cdr].map(|encoding| {
        let path = dir.path().join(format!("{encoding:?}.mcap"));
        write_run(&path, FRAMES, options(encoding));
        read_run(&path).unwrap()
    });
    assert_eq!((json.versions.log_schema, cdr.versions.log_schema), (1, 2));
    let bits = |s: &heli::log::Series| -> Vec<Vec<u64>> {
        std::iter::once(&s.t_s)
            .chain(&s.columns)
            .map(|c| c.iter().map(|x| x.to_bits()).collect())
            .collect()
    };
    for (a, b) in FrameChannel::ALL.map(|c| (json.series(c), cdr.series(c))) {
        assert_eq!((&a.names, &a.k), (&b.names, &b.k));
        assert_eq!(bits(a), bits(b), "{:?}", a.names);
    }
    assert_eq!(json.saturated, cdr.saturated);
    assert_eq!(json.events, cdr.events);
    assert_eq!(json.frames, cdr.frames);
}

fn options(encoding: LogEncoding) -> LogOptions {
    LogOptions {
        encoding,
        ..LogOptions::default()
    }
}

fn round_trip_is_exact_in(encoding: LogEncoding) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let (frames, events) = write_run(&path, FRAMES, options(encoding));
    let run = read_run(&path).unwrap();

    assert!(!run.truncated, "{:?}", run.truncation);
    let h = header();
    assert_eq!(run.setup, h.setup);
    let expected_schema = match encoding {
        LogEncoding::Json => h.versions.log_schema,
        LogEncoding::Cdr => LOG_SCHEMA_VERSION,
    };
    assert_eq!(
        run.versions,
        Versions {
            log_schema: expected_schema,
            ..h.versions.clone()
        }
    );
    assert_eq!(run.scenario.as_ref(), Some(&h.scenario));
    assert_eq!(
        run.controller_json.as_deref(),
        Some(h.controller_json.as_str())
    );
    assert_eq!(run.models, h.models);

    for series in [
        &run.plant,
        &run.actuators,
        &run.controller,
        &run.prediction,
        &run.measured,
        &run.closed_loop,
    ] {
        assert_eq!(series.k, frames.iter().map(|f| f.k).collect::<Vec<_>>());
        assert!(series.t_s.iter().zip(&frames).all(|(&t, f)| same(f.t_s, t)));
    }
    for (i, name) in h.setup.state_fields.iter().enumerate() {
        assert_column(&run, &run.plant, name, |f| f.plant[i], &frames);
        assert_column(&run, &run.measured, name, |f| f.measured[i], &frames);
    }
    for (i, name) in h.setup.command_fields.iter().enumerate() {
        assert_column(&run, &run.actuators, name, |f| f.commands[i], &frames);
        let flags: Vec<bool> = frames.iter().map(|f| f.saturated[i]).collect();
        assert_eq!(run.saturated[i], flags, "saturated.{name}");
    }
    assert_column(
        &run,
        &run.controller,
        "airspeed_mps",
        |f| f.airspeed_mps,
        &frames,
    );
    for (j, s) in MODEL_STATES.iter().enumerate() {
        assert_column(
            &run,
            &run.controller,
            &format!("x_err.{s}"),
            |f| f.x_err[j],
            &frames,
        );
        assert_column(&run, &run.prediction, s, |f| f.prediction[j], &frames);
        assert_column(&run, &run.closed_loop, s, |f| f.closed_loop[j], &frames);
        for (i, u) in MODEL_INPUTS.iter().enumerate() {
            let name = format!("gains.k_{u}_{s}");
            assert_column(
                &run,
                &run.controller,
                &name,
                |f| f.gains[i * MODEL_STATES.len() + j],
                &frames,
            );
        }
    }
    for (i, u) in MODEL_INPUTS.iter().enumerate() {
        assert_column(
            &run,
            &run.controller,
            &format!("u_cmd.{u}"),
            |f| f.u_cmd[i],
            &frames,
        );
        assert_column(
            &run,
            &run.controller,
            &format!("u_trim.{u}"),
            |f| f.u_trim[i],
            &frames,
        );
    }

    assert_eq!(&run.events[..events.len()], &events[..]);
    let stop = run.stop_event().expect("a finished log has a stop event");
    assert_eq!(run.events.len(), events.len() + 1);
    assert_eq!(stop.level, Level::Info);
    assert_eq!(stop.k, FRAMES - 1);
    assert_eq!(stop.data["reason"], "completed");
    assert_eq!(stop.message, "completed: reached duration_s");
}

#[test]
fn dropped_writer_still_leaves_a_complete_log_with_an_interrupted_stop() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("dropped.mcap");
    {
        let mut w = RunLogWriter::create(&path, &header()).unwrap();
        for k in 0..100 {
            w.frame(&Frame::new(k).record()).unwrap();
        }
    }
    let run = read_run(&path).unwrap();
    assert!(!run.truncated, "{:?}", run.truncation);
    assert_eq!(run.plant.len(), 100);
    let stop = run.stop_event().unwrap();
    assert_eq!(stop.data["reason"], "interrupted");
    assert_eq!(stop.level, Level::Warning);
}

#[test]
fn newer_log_schema_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("future.mcap");
    let mut h = header();
    h.versions = Versions {
        log_schema: LOG_SCHEMA_VERSION + 1,
        ..Versions::current(None, None)
    };
    let w = RunLogWriter::create(&path, &h).unwrap();
    w.finish(StopKind::Completed, "done").unwrap();
    match read_run(&path) {
        Err(LogError::NewerSchema {
            found, supported, ..
        }) => {
            assert_eq!(
                (found, supported),
                (LOG_SCHEMA_VERSION + 1, LOG_SCHEMA_VERSION)
            );
        }
        other => panic!("expected NewerSchema, got {other:?}"),
    }
    let message = read_run(&path).unwrap_err().to_string();
    assert!(
        message.contains(&format!("version {}", LOG_SCHEMA_VERSION + 1))
            && message.contains(&format!("up to version {LOG_SCHEMA_VERSION}")),
        "{message}"
    );
}

#[test]
fn not_an_mcap_is_a_clear_error() {
    for bytes in [&b""[..], b"{\"json\": true}", b"\x89MCAP"] {
        match read_run_bytes(Path::new("x.mcap"), bytes) {
            Err(LogError::NotMcap { .. }) => {}
            other => panic!("{bytes:?}: expected NotMcap, got {other:?}"),
        }
    }
    let missing = read_run("/nonexistent/run.mcap").unwrap_err();
    assert!(matches!(missing, LogError::Io { .. }), "{missing:?}");
}

#[test]
fn writer_refuses_frames_that_do_not_match_the_header() {
    let dir = tempfile::tempdir().unwrap();
    let mut w = RunLogWriter::create(dir.path().join("bad.mcap"), &header()).unwrap();
    let f = Frame::new(0);
    let mut r = f.record();
    r.commands = &f.commands[..3];
    match w.frame(&r) {
        Err(LogError::FieldCount {
            what: "commands",
            expected: 4,
            found: 3,
        }) => {}
        other => panic!("expected FieldCount, got {other:?}"),
    }
    let mut r = f.record();
    r.t_s = f64::NAN;
    assert!(matches!(w.frame(&r), Err(LogError::BadTime { .. })));
    // The refused frames left the log usable.
    w.frame(&f.record()).unwrap();
    w.finish(StopKind::Completed, "done").unwrap();
}

#[test]
fn writer_refuses_bad_field_names_and_setups() {
    let dir = tempfile::tempdir().unwrap();
    type Spoil = fn(&mut heli::log::RunHeader);
    let cases: [(&str, Spoil); 5] = [
        ("empty", |h| h.setup.state_fields[0].clear()),
        ("quote", |h| h.setup.state_fields[0] = "u\"mps".into()),
        ("reserved", |h| h.setup.model_states[0] = "t_s".into()),
        ("duplicate", |h| {
            h.setup.command_fields[1] = h.setup.command_fields[0].clone()
        }),
        ("nan dt", |h| h.setup.dt_s = f64::NAN),
    ];
    for (what, spoil) in cases {
        let mut h = header();
        spoil(&mut h);
        let err = RunLogWriter::create(dir.path().join("x.mcap"), &h).err();
        assert!(
            matches!(
                err,
                Some(LogError::BadFieldName { .. } | LogError::BadSetup { .. })
            ),
            "{what}: {err:?}"
        );
    }
}

#[test]
fn unwritable_paths_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    // A directory cannot be created as a file; /dev/full refuses every write.
    for path in [dir.path().to_path_buf(), "/dev/full".into()] {
        match RunLogWriter::create(&path, &header()) {
            Err(LogError::Io { .. } | LogError::Mcap { .. } | LogError::NoSpace { .. }) => {}
            Err(other) => panic!("{}: unexpected error {other}", path.display()),
            Ok(_) => panic!("{}: writing a log there should fail", path.display()),
        }
    }
}

/// A hand-made log (the `mcap` crate's writer, not ours): `heli.versions`
/// saying `log_schema`, the synthetic setup, and one `/plant/state`
/// message `data` on a channel of `encoding`.
fn hand_made_log(path: &Path, log_schema: &str, encoding: &str, data: &[u8]) {
    use mcap::records::{MessageHeader, Metadata};
    use std::collections::BTreeMap;
    let mut w = mcap::Writer::new(std::fs::File::create(path).unwrap()).unwrap();
    let meta = |name: &str, pairs: &[(&str, String)]| Metadata {
        name: name.into(),
        metadata: pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.clone()))
            .collect(),
    };
    w.write_metadata(&meta(
        "heli.versions",
        &[("software", "0".into()), ("log_schema", log_schema.into())],
    ))
    .unwrap();
    let setup = serde_json::to_string(&header().setup).unwrap();
    w.write_metadata(&meta("heli.run", &[("json", setup)]))
        .unwrap();
    let schema = w
        .add_schema("heli_msgs/msg/PlantState", "ros2msg", b"")
        .unwrap();
    let channel = w
        .add_channel(schema, "/plant/state", encoding, &BTreeMap::new())
        .unwrap();
    let header = MessageHeader {
        channel_id: channel,
        sequence: 0,
        log_time: 0,
        publish_time: 0,
    };
    w.write_to_known_channel(&header, data).unwrap();
    w.finish().unwrap();
}

/// One well-formed CDR `/plant/state` frame of the synthetic setup.
fn cdr_plant_frame() -> Vec<u8> {
    let mut data = vec![0x00, 0x01, 0x00, 0x00];
    data.extend(0u64.to_le_bytes());
    data.extend(0f64.to_le_bytes());
    for _ in 0..header().setup.state_fields.len() {
        data.extend(1.5f64.to_le_bytes());
    }
    data
}

/// A frame channel in CDR reads in a log of schema 2; the same bytes in a
/// log that says schema 1, or a channel in an encoding heli does not read,
/// are errors that say so; a CDR message of the wrong length names both
/// lengths.
#[test]
fn a_frame_channels_encoding_must_be_one_its_schema_version_has() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("hand.mcap");
    hand_made_log(&path, "2", "cdr", &cdr_plant_frame());
    let run = read_run(&path).unwrap();
    assert_eq!(run.plant.column("u_mps").unwrap(), [1.5]);

    let bad = |log_schema: &str, encoding: &str, data: &[u8]| {
        hand_made_log(&path, log_schema, encoding, data);
        match read_run(&path) {
            Err(e @ LogError::BadMessage { .. }) => e.to_string(),
            other => panic!("expected BadMessage, got {other:?}"),
        }
    };
    let older = bad("1", "cdr", &cdr_plant_frame());
    assert!(
        older.contains("log schema 1") && older.contains("CDR"),
        "{older}"
    );
    let foreign = bad("2", "protobuf", &cdr_plant_frame());
    assert!(foreign.contains("`protobuf`"), "{foreign}");
    let frame = cdr_plant_frame();
    let short = bad("2", "cdr", &frame[..frame.len() - 3]);
    let want = format!("{} bytes", frame.len());
    assert!(short.contains(&want), "{short}");
}

/// A CDR log refuses, before writing anything, a field name ROS 2 (and so
/// Foxglove) would refuse, naming it; a JSON log takes it.
#[test]
fn a_cdr_log_refuses_names_ros2_does_not_allow() {
    let dir = tempfile::tempdir().unwrap();
    let mut h = header();
    h.setup.state_fields[0] = "Vx_mps".into();
    let path = dir.path().join("upper.mcap");
    match RunLogWriter::create_with(&path, &h, options(LogEncoding::Cdr)) {
        Err(e @ LogError::NotCdr { .. }) => {
            let m = e.to_string();
            assert!(
                m.contains("\"Vx_mps\"") && m.contains("/plant/state"),
                "{m}"
            );
        }
        Err(e) => panic!("expected NotCdr, got {e}"),
        Ok(_) => panic!("a CDR log took the field name Vx_mps"),
    }
    assert!(!path.exists(), "a refused log leaves no file");
    let w = RunLogWriter::create_with(&path, &h, options(LogEncoding::Json)).unwrap();
    w.finish(StopKind::Completed, "done").unwrap();
}
