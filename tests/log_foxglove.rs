//! The run log's Foxglove channels (log schema 1.2): `/log` and `/tf`
//! messages have exactly the fields Foxglove's own `foxglove.Log` and
//! `foxglove.FrameTransform` require, and every number on every channel's
//! JSON Schema states its unit.
//!
//! The field lists are Foxglove's, from the foxglove-sdk schema files
//! `schemas/jsonschema/Log.json` and `FrameTransform.json` (`time` is
//! `{sec, nsec}`, `LogLevel` 0 UNKNOWN .. 5 FATAL), typed here independently
//! of `heli::log::schema` so that a drift of ours from theirs fails.

mod log_support;

use heli::log::schema::{
    SCHEMA_FOXGLOVE_LOG, SCHEMA_FOXGLOVE_TF, TOPICS, TOPIC_EVENTS, TOPIC_LOG, TOPIC_TF,
};
use heli::log::{Level, RunLogWriter, StopKind};
use log_support::{event, header, Frame};
use serde_json::Value;
use std::collections::BTreeMap;

const FRAMES: u64 = 300;

/// A quaternion is unit up to the rounding of its four components.
const UNIT_TOL: f64 = 1e-12;

struct Message {
    log_time: u64,
    json: Value,
}

/// Writes the synthetic run and reads it back with the `mcap` crate: per
/// topic, its schema (name, JSON) and messages.
fn written() -> BTreeMap<String, (String, Value, Vec<Message>)> {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mcap");
    let mut w = RunLogWriter::create(&path, &header()).unwrap();
    w.event(event(0, Level::Info, "trim")).unwrap();
    for k in 0..FRAMES {
        w.frame(&Frame::new(k).record()).unwrap();
        if k == 100 {
            w.event(event(k, Level::Warning, "saturation_begin"))
                .unwrap();
        }
    }
    w.event(event(FRAMES - 1, Level::Error, "error")).unwrap();
    w.finish(StopKind::Diverged, "diverged: |theta| > 1 rad")
        .unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let mut out = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let schema = m.channel.schema.as_ref().unwrap();
        let entry = out.entry(m.channel.topic.clone()).or_insert_with(|| {
            (
                schema.name.clone(),
                serde_json::from_slice(&schema.data).unwrap(),
                Vec::new(),
            )
        });
        entry.2.push(Message {
            log_time: m.log_time,
            json: serde_json::from_slice(&m.data).unwrap(),
        });
    }
    out
}

/// The keys of a JSON object, sorted.
fn keys(v: &Value) -> Vec<&str> {
    let mut k: Vec<&str> = v
        .as_object()
        .unwrap_or_else(|| panic!("{v} is not an object"))
        .keys()
        .map(String::as_str)
        .collect();
    k.sort_unstable();
    k
}

fn assert_time(t: &Value, log_time: u64) {
    assert_eq!(keys(t), ["nsec", "sec"]);
    let (sec, nsec) = (t["sec"].as_u64().unwrap(), t["nsec"].as_u64().unwrap());
    assert!(nsec < 1_000_000_000, "{t}");
    assert_eq!(sec * 1_000_000_000 + nsec, log_time, "{t}");
}

#[test]
fn events_are_also_foxglove_logs_with_their_levels() {
    let topics = written();
    let (schema_name, _, logs) = &topics[TOPIC_LOG];
    assert_eq!(schema_name, SCHEMA_FOXGLOVE_LOG);
    let events = &topics[TOPIC_EVENTS].2;
    // The three events above and the stop event, one log each.
    assert_eq!(logs.len(), 4);
    assert_eq!(events.len(), logs.len());
    for (log, ev) in logs.iter().zip(events) {
        let j = &log.json;
        assert_eq!(
            keys(j),
            ["file", "level", "line", "message", "name", "timestamp"]
        );
        assert_time(&j["timestamp"], log.log_time);
        assert_eq!(log.log_time, ev.log_time);
        let want_level = match ev.json["level"].as_str().unwrap() {
            "info" => 2,
            "warning" => 3,
            "error" => 4,
            other => panic!("event level {other}"),
        };
        assert_eq!(j["level"], want_level, "{j}");
        assert_eq!(j["message"], ev.json["message"]);
        assert_eq!(j["name"], ev.json["kind"]);
        assert!(j["file"].is_string() && j["line"].is_u64(), "{j}");
    }
}

#[test]
fn frames_with_a_pose_have_a_foxglove_frame_transform() {
    let topics = written();
    let (schema_name, _, tfs) = &topics[TOPIC_TF];
    assert_eq!(schema_name, SCHEMA_FOXGLOVE_TF);
    let with_pose: Vec<Frame> = (0..FRAMES)
        .map(Frame::new)
        .filter(|f| f.pose.is_some())
        .collect();
    assert_eq!(tfs.len(), with_pose.len());
    for (tf, frame) in tfs.iter().zip(&with_pose) {
        let j = &tf.json;
        assert_eq!(
            keys(j),
            [
                "child_frame_id",
                "parent_frame_id",
                "rotation",
                "timestamp",
                "translation"
            ]
        );
        assert_time(&j["timestamp"], tf.log_time);
        assert_eq!(tf.log_time, (frame.t_s * 1e9).round() as u64);
        assert_eq!(j["parent_frame_id"], "world");
        assert_eq!(j["child_frame_id"], "base_link");
        assert_eq!(keys(&j["translation"]), ["x", "y", "z"]);
        assert_eq!(keys(&j["rotation"]), ["w", "x", "y", "z"]);
        let pose = frame.pose.unwrap();
        for (key, want) in ["x", "y", "z"].iter().zip(pose.translation_m) {
            assert_eq!(j["translation"][key].as_f64().unwrap(), want);
        }
        let q: Vec<f64> = ["x", "y", "z", "w"]
            .iter()
            .map(|k| j["rotation"][k].as_f64().unwrap())
            .collect();
        assert_eq!(q, pose.rotation_xyzw);
        let norm: f64 = q.iter().map(|c| c * c).sum();
        assert!((norm - 1.0).abs() < UNIT_TOL, "{q:?}");
    }
}

/// Every property of type number (or number-or-null) in `schema`, with its
/// path.
fn numbers<'a>(schema: &'a Value, path: String, out: &mut Vec<(String, &'a Value)>) {
    let is_number = match &schema["type"] {
        Value::String(t) => t == "number",
        Value::Array(ts) => ts.iter().any(|t| t == "number"),
        _ => false,
    };
    if is_number {
        out.push((path.clone(), schema));
    }
    if let Some(props) = schema["properties"].as_object() {
        for (k, v) in props {
            numbers(v, format!("{path}.{k}"), out);
        }
    }
}

#[test]
fn every_number_on_every_channel_states_its_unit() {
    let topics = written();
    assert_eq!(
        topics.keys().map(String::as_str).collect::<Vec<_>>().len(),
        TOPICS.len()
    );
    let mut units = BTreeMap::new();
    for (topic, (_, schema, _)) in &topics {
        let mut found = Vec::new();
        numbers(schema, topic.clone(), &mut found);
        for (path, property) in found {
            let unit = property["unit"]
                .as_str()
                .unwrap_or_else(|| panic!("{path} has no unit: {property}"));
            let description = property["description"].as_str().unwrap();
            assert!(
                description.ends_with(&format!("[{unit}]")),
                "{path}: description {description:?} does not end in [{unit}]"
            );
            units.insert(path, unit.to_string());
        }
    }
    // The model's units, from the header, and the gains' from both.
    let expect = [
        ("/controller.x_err.q_radps", "rad/s"),
        ("/linear/prediction.x.u_mps", "m/s"),
        ("/linear/closed_loop.x.u_mps", "m/s"),
        ("/controller.u_cmd.delta_lon_rad", "rad"),
        ("/controller.gains.k_delta_lon_rad_u_mps", "rad/(m/s)"),
        ("/plant/state.altitude_m", "m"),
        ("/actuators.delta_coll_rad", "rad"),
        ("/tf.translation.z", "m"),
        ("/controller.t_s", "s"),
    ];
    for (path, unit) in expect {
        assert_eq!(units.get(path).map(String::as_str), Some(unit), "{path}");
    }
}
