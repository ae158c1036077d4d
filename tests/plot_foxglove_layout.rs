//! `scripts/foxglove/heli-run-layout.json` is a well-formed Foxglove layout
//! that only refers to channels and fields a heli run log has.

use std::collections::BTreeSet;

use serde_json::Value;

use heli::log::pose::{FRAME_BODY, FRAME_WORLD};
use heli::log::schema::{
    TOPICS, TOPIC_ACTUATORS, TOPIC_CLOSED_LOOP, TOPIC_CONTROLLER, TOPIC_EVENTS, TOPIC_LOG,
    TOPIC_PREDICTION, TOPIC_TF,
};

/// The run log's channels (specified in `heli::log::schema`).
const CHANNELS: [&str; TOPICS.len()] = TOPICS;

/// The design model's states, as named in `x_err` and the prediction's `x`.
const STATES: [&str; 5] = heli::design::paper::PAPER_STATES;

/// The two rotor commands of the paper's longitudinal model.
const COMMANDS: [&str; 2] = ["delta_coll_rad", "delta_lon_rad"];

fn layout() -> Value {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scripts/foxglove/heli-run-layout.json"
    );
    let text = std::fs::read_to_string(path).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// Splits a Foxglove message path `/topic.field.sub` into its topic (one of
/// [`CHANNELS`]) and field path.
fn split_message_path(path: &str) -> (&'static str, &str) {
    let topic = CHANNELS
        .iter()
        .copied()
        .filter(|c| path == *c || path.starts_with(&format!("{c}.")))
        .max_by_key(|c| c.len())
        .unwrap_or_else(|| panic!("{path:?} names no heli log channel"));
    (topic, path[topic.len()..].trim_start_matches('.'))
}

fn plot_paths(layout: &Value) -> Vec<(String, Value)> {
    let configs = layout["configById"].as_object().unwrap();
    configs
        .iter()
        .filter(|(id, _)| id.starts_with("Plot!"))
        .flat_map(|(id, config)| {
            config["paths"]
                .as_array()
                .unwrap()
                .iter()
                .map(move |p| (id.clone(), p.clone()))
        })
        .collect()
}

/// Collects the panel ids at the leaves of the react-mosaic layout tree.
fn leaves(node: &Value, out: &mut BTreeSet<String>) {
    match node {
        Value::String(id) => {
            assert!(
                out.insert(id.clone()),
                "panel {id} appears twice in the layout tree"
            );
        }
        Value::Object(split) => {
            let direction = split["direction"].as_str().unwrap();
            assert!(
                direction == "row" || direction == "column",
                "bad direction {direction}"
            );
            let percent = split["splitPercentage"].as_f64().unwrap();
            assert!(
                percent > 0.0 && percent < 100.0,
                "bad splitPercentage {percent}"
            );
            leaves(&split["first"], out);
            leaves(&split["second"], out);
        }
        other => panic!("unexpected layout node {other}"),
    }
}

#[test]
fn layout_tree_and_panel_configs_match_one_to_one() {
    let layout = layout();
    let mut in_tree = BTreeSet::new();
    leaves(&layout["layout"], &mut in_tree);
    let configured: BTreeSet<String> = layout["configById"]
        .as_object()
        .unwrap()
        .keys()
        .cloned()
        .collect();
    assert_eq!(in_tree, configured);
    for id in &configured {
        let (kind, name) = id
            .split_once('!')
            .unwrap_or_else(|| panic!("panel id {id} lacks the Type!name form"));
        assert!(
            ["Plot", "RawMessages", "RosOut", "3D"].contains(&kind),
            "{id}: unexpected panel type"
        );
        assert!(!name.is_empty());
    }
}

#[test]
fn every_plotted_path_is_a_field_of_a_log_channel_on_sim_time() {
    let layout = layout();
    let paths = plot_paths(&layout);
    assert!(!paths.is_empty());
    for (panel, path) in &paths {
        let value = path["value"].as_str().unwrap();
        let (topic, field) = split_message_path(value);
        let known = match topic {
            TOPIC_CONTROLLER => field
                .strip_prefix("x_err.")
                .is_some_and(|s| STATES.contains(&s)),
            TOPIC_PREDICTION | TOPIC_CLOSED_LOOP => field
                .strip_prefix("x.")
                .is_some_and(|s| STATES.contains(&s)),
            TOPIC_ACTUATORS => COMMANDS.contains(&field),
            _ => false,
        };
        assert!(
            known,
            "{panel}: {value:?} is not a plotted field of {topic}"
        );
        // receiveTime is the MCAP log_time, which the log sets to sim time.
        assert_eq!(path["timestampMethod"], "receiveTime", "{panel}: {value}");
        assert_eq!(path["enabled"], true, "{panel}: {value}");
    }
}

#[test]
fn each_state_pairs_jsbsim_with_the_linear_prediction_and_commands_and_events_are_shown() {
    let layout = layout();
    let paths = plot_paths(&layout);
    let panel_of = |value: &str| {
        paths
            .iter()
            .find(|(_, p)| p["value"] == value)
            .map(|(id, _)| id.clone())
    };
    for state in STATES {
        let jsbsim = panel_of(&format!("{TOPIC_CONTROLLER}.x_err.{state}"));
        let linear = panel_of(&format!("{TOPIC_PREDICTION}.x.{state}"));
        let closed = panel_of(&format!("{TOPIC_CLOSED_LOOP}.x.{state}"));
        assert!(
            jsbsim.is_some() && jsbsim == linear && jsbsim == closed,
            "{state}: JSBSim in {jsbsim:?}, prediction in {linear:?}, closed loop in {closed:?}"
        );
    }
    for command in COMMANDS {
        assert!(
            panel_of(&format!("{TOPIC_ACTUATORS}.{command}")).is_some(),
            "{command} not plotted"
        );
    }
    let events = layout["configById"]
        .as_object()
        .unwrap()
        .iter()
        .filter(|(id, _)| id.starts_with("RawMessages!"))
        .map(|(_, config)| config["topicPath"].as_str().unwrap())
        .collect::<Vec<_>>();
    assert_eq!(events, [TOPIC_EVENTS]);
}

/// The panels of one type (`RosOut` is Foxglove's Log panel).
fn panels<'a>(layout: &'a Value, kind: &str) -> Vec<&'a Value> {
    layout["configById"]
        .as_object()
        .unwrap()
        .iter()
        .filter(|(id, _)| id.split_once('!').is_some_and(|(k, _)| k == kind))
        .map(|(_, config)| config)
        .collect()
}

#[test]
fn the_log_panel_shows_the_foxglove_log_and_the_3d_panel_follows_the_aircraft() {
    let layout = layout();
    let logs = panels(&layout, "RosOut");
    assert_eq!(logs.len(), 1);
    assert_eq!(logs[0]["topicToRender"], TOPIC_LOG);
    let scenes = panels(&layout, "3D");
    assert_eq!(scenes.len(), 1);
    let scene = scenes[0];
    assert_eq!(scene["followTf"], FRAME_BODY);
    assert_eq!(scene["topics"][TOPIC_TF]["visible"], true);
    assert_eq!(scene["layers"]["grid"]["frameId"], FRAME_WORLD);
    for frame in [FRAME_BODY, FRAME_WORLD] {
        assert_eq!(
            scene["transforms"][format!("frame:{frame}")]["visible"],
            true,
            "{frame}"
        );
    }
}
