//! The run-log format, versions 1.4 ([`JSON_LOG_SCHEMA_VERSION`] and
//! [`LOG_SCHEMA_MINOR`]) and 2.0 ([`LOG_SCHEMA_VERSION`] and
//! [`CDR_LOG_SCHEMA_MINOR`]): the one place it is specified. The writer
//! ([`super::writer`]) produces exactly this, the reader
//! ([`super::reader`]) and `scripts/check_mcap.py` check it.
//!
//! # File
//!
//! One MCAP file per closed-loop run, chunked, the chunks zstd-compressed or
//! not (see the writer for the chunk size and when it compresses). Messages are JSON (message encoding
//! `json`) described by JSON Schemas (schema encoding `jsonschema`, draft
//! 2020-12), following Foxglove conventions so every numeric field plots;
//! in a 2.0 log the frame channels are CDR instead ("Encodings" below).
//! `log_time = publish_time` = simulation time in nanoseconds since the run's
//! start (`round(t_s · 1e9)`). The message `sequence` is the frame number `k`
//! (for events, the event's index in the log).
//!
//! Numbers are `f64` written with the shortest representation that parses
//! back to the same bits (`-0.0` keeps its sign); a non-finite number (NaN,
//! ±∞) is written as `null`, and read back as NaN.
//!
//! Field names (plant states, commands, model states and inputs) are given
//! by the run header and carry their SI unit in the name (`u_mps`,
//! `theta_rad`, `delta_coll_rad`). They are ASCII letters, digits and `_`,
//! start with a letter or `_`, are at most 64 bytes
//! ([`MAX_FIELD_NAME_BYTES`]) and are unique within their list; `k` and
//! `t_s` are reserved. Each channel's JSON Schema is generated at run start
//! from these lists, so its `properties` name every field of the run.
//!
//! Units (1.2): every number of a frame channel's JSON Schema carries its
//! unit twice: as a `unit` keyword (a unit symbol: `m/s`, `rad`, `rad/s`,
//! `1` for a pure number; Foxglove and JSON Schema ignore keywords they do
//! not know) and at the end of its `description` (`[m/s]`). A plant field's
//! unit is its name's suffix; a design-model state's or input's unit is the
//! model's (`heli.run`'s `model_state_units` and `model_input_units`); a
//! gain `k_<input>_<state>` is in `<input unit>/(<state unit>)`. A field
//! whose name ends in no known suffix (the JSBSim host's `ct`) has no `unit`
//! keyword and its description says so.
//!
//! # Channels
//!
//! | topic | schema name | message |
//! |---|---|---|
//! | `/plant/state` | `heli.PlantState.v1` | `{"k", "t_s", <state field>: number\|null, ...}` |
//! | `/actuators` | `heli.Actuators.v1` | `{"k", "t_s", <command field>: number\|null, ..., "saturated": {<command field>: bool}}` |
//! | `/controller` | `heli.Controller.v1` | `{"k", "t_s", "airspeed_mps", "x_err": {<model state>: ..}, "u_cmd": {<model input>: ..}, "u_trim": {<model input>: ..}, "gains": {"k_<input>_<state>": ..}}` |
//! | `/linear/prediction` | `heli.LinearPrediction.v1` | `{"k", "t_s", "x": {<model state>: ..}}` |
//! | `/linear/closed_loop` | `heli.LinearClosedLoop.v1` | `{"k", "t_s", "x": {<model state>: ..}}` (1.3) |
//! | `/events` | `heli.Event.v1` | `{"k", "t_s", "level", "kind", "message", "data"}` |
//! | `/plant/measured` | `heli.MeasuredState.v1` | `{"k", "t_s", <state field>: number\|null, ...}` (1.2) |
//! | `/log` | `foxglove.Log` | `{"timestamp": {"sec", "nsec"}, "level", "message", "name", "file", "line"}` (1.2) |
//! | `/tf` | `foxglove.FrameTransform` | `{"timestamp", "parent_frame_id", "child_frame_id", "translation": {"x", "y", "z"}, "rotation": {"x", "y", "z", "w"}}` (1.2) |
//!
//! Fields common to the frame channels:
//! - `k` (integer ≥ 0): the frame number, 0 at the run's start.
//! - `t_s` (number): simulation time of the frame, seconds since the start.
//!
//! `/plant/state`: the plant's state after the frame's step, one field per
//! state the plant announced (the JSBSim host's list, or a linear plant's
//! model states in absolute values).
//!
//! On a JSBSim plant the state fields are the host's list, in the order
//! the `hello` reply of heli-link protocol 2 gives (`src/link/protocol.rs`):
//! - `u_mps v_mps w_mps` (body velocity), `p_radps q_radps r_radps` (body
//!   rates), `phi_rad theta_rad psi_rad` (Euler angles), `a1_rad b1_rad`
//!   (tip-path-plane flapping), `vt_mps` (true airspeed), `alt_m`,
//!   `x_north_m y_east_m` (position from the start);
//! - `rotor_rpm`: the main rotor's speed, rpm;
//! - `power_w`: on `realistic` the engine's output power, on `ideal` the
//!   rotors' shaft power, W;
//! - `ct`: the main rotor's applied thrust coefficient T/(ρ π R² (Ω R)²)
//!   (on `realistic` after the C_T bound);
//! - `servo_<ch>_cmd_rad` and `servo_<ch>_rad` for `ch` = `coll lon lat
//!   ped`: the servo's command (what the law sent) and its actual position
//!   (on `ideal` the two are equal: no servo);
//! - `omega_radps` (the rotor speed in rad/s) and `gov_int_nd` (the
//!   governor's integral, throttle fraction): the realistic linearization's
//!   `omega` and `gov_int` states under the names model states map by.
//!
//! `/plant/measured` (1.2): what the control law saw of the same frame, the
//! sensor model's measurement of `/plant/state` (`crate::sim::runner::sensor`:
//! latency, bias and noise per field; a field without a sensor equals its
//! true value), with the same fields. The law's `x_err` is computed from it.
//!
//! `/actuators`: the commands sent to the plant in this frame (absolute
//! values, after saturation), and per command whether it was saturated.
//!
//! `/controller`: the control law's view of the frame.
//! - `airspeed_mps`: the scheduling airspeed.
//! - `x_err`: the error state `x − x_trim(V)` in the design model's states
//!   and units.
//! - `u_cmd`: the commanded deviation from trim, per model input, before
//!   saturation (`u = u_trim + u_cmd` is sent, then clipped).
//! - `u_trim`: the trim inputs at the scheduling airspeed.
//! - `gains`: the active (scheduled) state-feedback gain matrix `K`
//!   (`u_cmd = −K x_err`), element `K[i][j]` named `k_<input i>_<state j>`.
//! - Integral action (1.4): a controller with integrators has the model
//!   states `int_<x>` (e.g. `int_u`, in m) after its design states
//!   (`crate::design::integral`); their `x_err` entry is the law's
//!   integrator value of the frame, before its update
//!   (`crate::sim::integrator`), and their gains are named as any other
//!   (`k_delta_coll_int_u`). The predictions' `x` has `null` for them (no
//!   plant model has them).
//!
//! `/linear/prediction`: `x` is the design model stepped alongside the plant
//! from the same initial offset with the same commands — a deviation from
//! trim in the units of `x_err` — so replay compares without re-running.
//!
//! `/linear/closed_loop` (1.3): `x` is the closed-loop prediction of the
//! same frame (`crate::sim::closed_loop`): the prediction model flown by
//! the run's own control law from the same offset, at the same frame (ZOH),
//! input delay, actuator limits, reference speed, doublets and wind, with
//! the model's servo states when it has them; in the same states, units
//! and deviation from trim as `/linear/prediction`. The open-loop
//! prediction answers "what does the model do with these commands", this
//! one "what does the design do on the model"; their difference from
//! `/plant/state` is drift plus model error, and model error alone. A
//! state the prediction model does not have, and every state once the
//! predicted loop has diverged, is `null`. A run without a prediction
//! model logs the channel with `null`s, as `/linear/prediction`.
//!
//! `/events`: things that happen once.
//! - `level`: `"info"`, `"warning"` or `"error"`.
//! - `kind`: a short machine-readable tag: `trim`, `saturation_begin`,
//!   `saturation_end`, `warning`, `error`, ..., and `stop`, which is the last
//!   message of every complete log.
//! - `message`: a human-readable sentence.
//! - `data`: an object with the event's details (any JSON).
//! - The `stop` event's `data.reason` is one of [`StopKind`]'s names
//!   (`completed`, `host_exited`, `timeout`, `diverged`, `limit_cycle`,
//!   `interrupted`, `error`) and its `message` says why the run ended.
//!
//! `/log` (1.2): every `/events` message again as a Foxglove `foxglove.Log`,
//! so Foxglove's Log panel lists them; `/events` stays as it was, with the
//! event's `kind` and `data`.
//! - `timestamp`: the event's `log_time` as `{sec, nsec}`.
//! - `level`: Foxglove's `LogLevel`: 2 (INFO) for `info`, 3 (WARNING) for
//!   `warning`, 4 (ERROR) for `error` ([`foxglove_level`]).
//! - `message`: the event's message; `name`: its `kind` (the Log panel
//!   filters by name); `file` `""` and `line` 0: an event has no source
//!   location.
//!
//! `/tf` (1.2): one `foxglove.FrameTransform` per frame, the pose of the
//! aircraft's frame `base_link` in `world`, so Foxglove's 3D panel shows the
//! aircraft flying. The axes (z up) and the conversion from the plant's
//! north-east-down and Euler angles are in [`super::pose`]. The position is
//! the plant's (`x_north_m`, `y_east_m`, `alt_m`) when it has all three;
//! otherwise the recorder integrates the body velocities (`u_mps`, `v_mps`,
//! `w_mps`, an absent one 0) through the attitude (`phi_rad`, `theta_rad`,
//! `psi_rad`, an absent one 0) with the trapezoidal rule, from the origin
//! at the first frame. A plant with neither position nor body velocities
//! has no `/tf` messages.
//!
//! # Encodings (2.0)
//!
//! [`LogEncoding`] (`heli run --log-encoding json|cdr`) chooses how the
//! frame channels (`/plant/state`, `/actuators`, `/controller`,
//! `/linear/prediction`, `/linear/closed_loop`, `/plant/measured`) are
//! encoded. `json` is everything above, written as version 1.4. `cdr` is
//! version 2.0: the same file, channels, fields, times and metadata, but
//! those six channels have message encoding `cdr` and schema encoding
//! `ros2msg`, the encoding of ROS 2 bags, which Foxglove and the `mcap`
//! libraries' ROS 2 decoders read; `/events`, `/log` and `/tf` stay JSON.
//! A 1.x reader refuses a 2.0 log by its version; a reader knows each
//! channel's encoding from its channel record. What it is for: a frame of
//! numbers is fixed-offset binary instead of text to parse, so a long log
//! replays and plots several times faster (`heli bench replay
//! --log-encoding`, figures in the README).
//!
//! - Schema: named `heli_msgs/msg/<T>` for the JSON Schema title
//!   `heli.<T>.v1` (`heli_msgs/msg/PlantState`, ...). The text is a
//!   `ros2msg` definition: a comment line with the channel's description,
//!   `uint64 k`, `float64 t_s`, then a `float64` per number field in the
//!   message order below, each with its unit as a comment (`# [m/s]`)
//!   when the JSON Schema has one; an object (`x_err`, `u_cmd`, `u_trim`,
//!   `gains`, `x`, `saturated`) is a field of the type
//!   `heli_msgs/<T><Object>` (`heli_msgs/ControllerXErr x_err`), defined
//!   after a line of 80 `=` by `MSG: heli_msgs/<T><Object>` and its own
//!   fields (`bool` for the `saturated` flags).
//! - Message order: `/plant/state` and `/plant/measured`: the state
//!   fields in `state_fields` order; `/actuators`: the commands in
//!   `command_fields` order, then `saturated` with one flag each;
//!   `/controller`: `airspeed_mps`, `x_err` (`model_states`), `u_cmd`
//!   and `u_trim` (`model_inputs`), `gains` ([`gain_names`] order);
//!   the predictions: `x` (`model_states`).
//! - Message: CDR's encapsulation header `00 01 00 00` (plain CDR, little
//!   endian), then the fields in that order with no padding (every
//!   `float64` falls on a multiple of 8 after the header), `k` as a
//!   `uint64`, each flag one byte 0 or 1. Every message of a channel has
//!   the same length, `4 + 8·(2 + numbers) + flags` bytes; any other
//!   length, header or flag byte is damage. A non-finite number is written
//!   as NaN, so both encodings of a run read back the same values.
//!
//! # Metadata records (MCAP metadata, string → string)
//!
//! | name | keys |
//! |---|---|
//! | `heli.versions` | `software` (heli version), `log_schema` (this version, decimal), `link_protocol`, `jsbsim` (the latter two only when known) |
//! | `heli.scenario` | `name` (the scenario file name), `text` (its full text) |
//! | `heli.controller` | `json`: the gains / gain schedule JSON |
//! | `heli.models` | model name → the model's JSON text (the `heli-linear-model/1` format) |
//! | `heli.run` | `json`: [`RunMetadata`] as JSON: `plant_kind`, `dt_s`, `duration_s`, `trim`, `initial_offsets`, `state_fields`, `command_fields`, `model_states`, `model_inputs`, and (1.2) `model_state_units`, `model_input_units` |
//!
//! A reader rejects a file whose `heli.versions.log_schema` is newer than
//! the version it knows; older versions stay readable. This build writes
//! a JSON log as 1.4 and a CDR log as 2.0 and reads both.
//!
//! # Minor versions
//!
//! A minor version only adds: a reader of the same major version reads the
//! file and may ignore what it does not know. `heli.versions` carries it as
//! `log_schema_minor` (absent: 0).
//!
//! - 1.1: the stop reason `limit_cycle` (the run kept chattering between
//!   its actuator stops or kept a state oscillating, see
//!   [`crate::sim::limit_cycle`]; its `message` names the command or state).
//! - 1.2: the channel `/plant/measured` (the measured state beside the
//!   true one; a 1.0/1.1 log has none, and its law saw the true state);
//!   the channels `/log` (`foxglove.Log`) and `/tf`
//!   (`foxglove.FrameTransform`); a `unit` on every number of the frame
//!   channels' schemas; `model_state_units` and `model_input_units` in
//!   `heli.run` (absent in older logs: read as empty, units unknown).
//! - 1.3: the channel `/linear/closed_loop` (the closed-loop prediction;
//!   an older log has none).
//! - 1.4: the integrator states `int_<x>` of integral action among the
//!   model states (`x_err`, gain names, `model_states` in `heli.run`); an
//!   older log's controller has none.

use super::cdr;
use super::error::LogError;
use super::frame_decode::Key;
use crate::sim::fields::field_unit_symbol;
use serde::{Deserialize, Serialize};
use serde_json::{json, Map, Value};
use std::collections::BTreeMap;

/// The newest log format version this build reads, and the one it writes
/// a CDR log as (module doc, "Encodings").
pub const LOG_SCHEMA_VERSION: u32 = 2;

/// The version a JSON log is written as: it is exactly that format, so
/// every reader of 1.x reads it.
pub const JSON_LOG_SCHEMA_VERSION: u32 = 1;

/// The additive revision this build writes of [`JSON_LOG_SCHEMA_VERSION`]
/// (module doc, "Minor versions").
pub const LOG_SCHEMA_MINOR: u32 = 4;

/// The additive revision this build writes of [`LOG_SCHEMA_VERSION`].
pub const CDR_LOG_SCHEMA_MINOR: u32 = 0;

/// How the frame channels' messages are encoded (module doc,
/// "Encodings"); `heli run --log-encoding` names them.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum LogEncoding {
    /// JSON with JSON Schemas: log schema 1.4.
    #[default]
    Json,
    /// CDR with `ros2msg` schemas: log schema 2.0.
    Cdr,
}

impl LogEncoding {
    pub fn as_str(self) -> &'static str {
        match self {
            LogEncoding::Json => "json",
            LogEncoding::Cdr => "cdr",
        }
    }

    /// The lowest log schema version and the minor a log of this encoding
    /// is written as.
    pub(crate) fn schema_version(self) -> (u32, u32) {
        match self {
            LogEncoding::Json => (JSON_LOG_SCHEMA_VERSION, LOG_SCHEMA_MINOR),
            LogEncoding::Cdr => (LOG_SCHEMA_VERSION, CDR_LOG_SCHEMA_MINOR),
        }
    }
}

pub const TOPIC_PLANT: &str = "/plant/state";
pub const TOPIC_ACTUATORS: &str = "/actuators";
pub const TOPIC_CONTROLLER: &str = "/controller";
pub const TOPIC_PREDICTION: &str = "/linear/prediction";
/// The closed-loop prediction (1.3).
pub const TOPIC_CLOSED_LOOP: &str = "/linear/closed_loop";
pub const TOPIC_EVENTS: &str = "/events";
pub const TOPIC_MEASURED: &str = "/plant/measured";
/// The events as `foxglove.Log` (1.2).
pub const TOPIC_LOG: &str = "/log";
/// The aircraft's pose as `foxglove.FrameTransform` (1.2).
pub const TOPIC_TF: &str = "/tf";
/// Every channel of a run log, in the order the writer registers them.
pub const TOPICS: [&str; 9] = [
    TOPIC_PLANT,
    TOPIC_ACTUATORS,
    TOPIC_CONTROLLER,
    TOPIC_PREDICTION,
    TOPIC_EVENTS,
    TOPIC_MEASURED,
    TOPIC_LOG,
    TOPIC_TF,
    TOPIC_CLOSED_LOOP,
];
/// The schema name of `/log`, Foxglove's.
pub const SCHEMA_FOXGLOVE_LOG: &str = "foxglove.Log";
/// The schema name of `/tf`, Foxglove's.
pub const SCHEMA_FOXGLOVE_TF: &str = "foxglove.FrameTransform";

pub const MESSAGE_ENCODING: &str = "json";
pub const SCHEMA_ENCODING: &str = "jsonschema";
/// The frame channels' message and schema encodings in a CDR log (2.0).
pub const CDR_MESSAGE_ENCODING: &str = "cdr";
pub const CDR_SCHEMA_ENCODING: &str = "ros2msg";

pub const META_VERSIONS: &str = "heli.versions";
pub const META_SCENARIO: &str = "heli.scenario";
pub const META_CONTROLLER: &str = "heli.controller";
pub const META_MODELS: &str = "heli.models";
pub const META_RUN: &str = "heli.run";

/// The event `kind` of the last message of a complete log.
pub const STOP_KIND: &str = "stop";

/// Which plant the run drove.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlantKind {
    Jsbsim,
    Linear,
}

/// The trim point the run started from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrimPoint {
    pub airspeed_mps: f64,
    /// Trim state per model state name, in the model's units.
    pub x: BTreeMap<String, f64>,
    /// Trim input per model input name, in the model's units.
    pub u: BTreeMap<String, f64>,
}

/// The run setup, stored as the `heli.run` metadata record.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunMetadata {
    pub plant_kind: PlantKind,
    pub dt_s: f64,
    pub duration_s: f64,
    pub trim: TrimPoint,
    /// The initial offset from trim per model state name.
    pub initial_offsets: BTreeMap<String, f64>,
    /// The plant's state fields, in `/plant/state` order.
    pub state_fields: Vec<String>,
    /// The commands sent to the plant, in `/actuators` order.
    pub command_fields: Vec<String>,
    /// The design model's states (`x_err`, prediction `x`, gain columns).
    pub model_states: Vec<String>,
    /// The design model's inputs (`u_cmd`, `u_trim`, gain rows).
    pub model_inputs: Vec<String>,
    /// The unit of each model state (`m/s`), as the model file states it;
    /// empty: unknown (a log older than 1.2).
    #[serde(default)]
    pub model_state_units: Vec<String>,
    /// The unit of each model input, as [`RunMetadata::model_state_units`].
    #[serde(default)]
    pub model_input_units: Vec<String>,
}

/// Versions of what produced the log (`heli.versions`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Versions {
    pub software: String,
    pub log_schema: u32,
    pub link_protocol: Option<String>,
    pub jsbsim: Option<String>,
}

impl Versions {
    /// This build's versions, with the link protocol and JSBSim version
    /// when the run has them.
    pub fn current(link_protocol: Option<String>, jsbsim: Option<String>) -> Self {
        Versions {
            software: env!("CARGO_PKG_VERSION").to_string(),
            log_schema: JSON_LOG_SCHEMA_VERSION,
            link_protocol,
            jsbsim,
        }
    }

    /// The `heli.versions` record of a log in `encoding`: the version and
    /// minor that encoding is written as, whatever `log_schema` says, but
    /// for a `log_schema` newer than this build knows, which is written as
    /// it is (minor 0): that is how a test makes a log from the future.
    pub(crate) fn to_metadata(&self, encoding: LogEncoding) -> BTreeMap<String, String> {
        let (version, minor) = if self.log_schema > LOG_SCHEMA_VERSION {
            (self.log_schema, 0)
        } else {
            encoding.schema_version()
        };
        let mut m = BTreeMap::new();
        m.insert("software".into(), self.software.clone());
        m.insert("log_schema".into(), version.to_string());
        m.insert("log_schema_minor".into(), minor.to_string());
        if let Some(p) = &self.link_protocol {
            m.insert("link_protocol".into(), p.clone());
        }
        if let Some(j) = &self.jsbsim {
            m.insert("jsbsim".into(), j.clone());
        }
        m
    }

    /// Parses `heli.versions`; the error is a description of what is wrong.
    pub(crate) fn from_metadata(m: &BTreeMap<String, String>) -> Result<Self, String> {
        let software = m.get("software").ok_or("no `software` key")?.clone();
        let raw = m.get("log_schema").ok_or("no `log_schema` key")?;
        let log_schema = raw
            .parse()
            .map_err(|_| format!("`log_schema` = {raw:?} is not a version number"))?;
        Ok(Versions {
            software,
            log_schema,
            link_protocol: m.get("link_protocol").cloned(),
            jsbsim: m.get("jsbsim").cloned(),
        })
    }
}

/// The scenario the run executed (`heli.scenario`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ScenarioText {
    pub name: String,
    pub text: String,
}

/// Everything known at run start: the setup and the metadata records.
#[derive(Debug, Clone)]
pub struct RunHeader {
    pub setup: RunMetadata,
    pub versions: Versions,
    pub scenario: ScenarioText,
    /// The gains / gain-schedule JSON text (`heli.controller`).
    pub controller_json: String,
    /// Model name → model JSON text (`heli.models`).
    pub models: BTreeMap<String, String>,
}

/// Severity of an event.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Level {
    Info,
    Warning,
    Error,
}

/// Why a run ended: the `data.reason` of the final `stop` event.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopKind {
    Completed,
    HostExited,
    Timeout,
    Diverged,
    /// A sustained limit cycle (log schema 1.1).
    LimitCycle,
    Interrupted,
    Error,
}

impl StopKind {
    /// The stop event's level: only a completed run stops without a problem.
    pub fn level(self) -> Level {
        match self {
            StopKind::Completed => Level::Info,
            StopKind::Interrupted => Level::Warning,
            StopKind::HostExited
            | StopKind::Timeout
            | StopKind::Diverged
            | StopKind::LimitCycle
            | StopKind::Error => Level::Error,
        }
    }

    /// The name the log writes (`data.reason`), e.g. `host_exited`.
    pub fn as_str(self) -> &'static str {
        match self {
            StopKind::Completed => "completed",
            StopKind::HostExited => "host_exited",
            StopKind::Timeout => "timeout",
            StopKind::Diverged => "diverged",
            StopKind::LimitCycle => "limit_cycle",
            StopKind::Interrupted => "interrupted",
            StopKind::Error => "error",
        }
    }
}

/// One `/events` message.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Event {
    pub k: u64,
    pub t_s: f64,
    pub level: Level,
    pub kind: String,
    pub message: String,
    pub data: Map<String, Value>,
}

/// Foxglove's `LogLevel` for an event level (module doc, `/log`).
pub fn foxglove_level(level: Level) -> u8 {
    match level {
        Level::Info => 2,
        Level::Warning => 3,
        Level::Error => 4,
    }
}

/// The gain names `k_<input>_<state>`, input-major (row-major `K`).
pub fn gain_names(model_inputs: &[String], model_states: &[String]) -> Vec<String> {
    model_inputs
        .iter()
        .flat_map(|i| model_states.iter().map(move |s| format!("k_{i}_{s}")))
        .collect()
}

/// Log time of a frame or event: simulation time in integer nanoseconds.
pub(crate) fn time_ns(k: u64, t_s: f64) -> Result<u64, LogError> {
    // u64 nanoseconds reach 584 years; anything beyond is not a run time.
    const MAX_T_S: f64 = 1.0e10;
    if t_s.is_finite() && (0.0..MAX_T_S).contains(&t_s) {
        Ok((t_s * 1e9).round() as u64)
    } else {
        Err(LogError::BadTime { k, t_s })
    }
}

/// Checks a setup: the field lists against the naming rules above, and
/// every number finite (JSON has no NaN, and `heli.run` must read back).
pub(crate) fn validate_setup(setup: &RunMetadata) -> Result<(), LogError> {
    let numbers = [
        ("dt_s", setup.dt_s),
        ("duration_s", setup.duration_s),
        ("trim.airspeed_mps", setup.trim.airspeed_mps),
    ];
    let maps = [
        ("trim.x", &setup.trim.x),
        ("trim.u", &setup.trim.u),
        ("initial_offsets", &setup.initial_offsets),
    ];
    let bad_number = numbers
        .iter()
        .map(|&(f, v)| (f.to_string(), v))
        .chain(
            maps.iter()
                .flat_map(|(m, vals)| vals.iter().map(move |(n, &v)| (format!("{m}.{n}"), v))),
        )
        .find(|(_, v)| !v.is_finite());
    if let Some((field, value)) = bad_number {
        return Err(LogError::BadSetup { field, value });
    }
    // NaN was refused above.
    if setup.dt_s <= 0.0 {
        return Err(LogError::BadSetup {
            field: "dt_s".into(),
            value: setup.dt_s,
        });
    }
    let lists: [(&'static str, &[String]); 4] = [
        ("state_fields", &setup.state_fields),
        ("command_fields", &setup.command_fields),
        ("model_states", &setup.model_states),
        ("model_inputs", &setup.model_inputs),
    ];
    for (list, names) in lists {
        for (i, name) in names.iter().enumerate() {
            let bad = |problem| LogError::BadFieldName {
                list,
                name: name.clone(),
                problem,
            };
            if let Some(problem) = field_name_problem(name) {
                return Err(bad(problem));
            }
            if names[..i].contains(name) {
                return Err(bad("it appears twice"));
            }
        }
    }
    let units = [
        (
            "model_state_units",
            &setup.model_state_units,
            &setup.model_states,
        ),
        (
            "model_input_units",
            &setup.model_input_units,
            &setup.model_inputs,
        ),
    ];
    for (list, units, names) in units {
        if !units.is_empty() && units.len() != names.len() {
            return Err(LogError::FieldCount {
                what: list,
                expected: names.len(),
                found: units.len(),
            });
        }
    }
    // `saturated` is a key of its own on /actuators.
    if setup.command_fields.iter().any(|c| c == "saturated") {
        return Err(LogError::BadFieldName {
            list: "command_fields",
            name: "saturated".into(),
            problem: "`saturated` is reserved on /actuators",
        });
    }
    Ok(())
}

/// The longest field name a log takes, bytes (module doc, "File"): ample
/// for a signal name and its unit suffix, short enough to print.
pub const MAX_FIELD_NAME_BYTES: usize = 64;

/// What is wrong with a field name under the rule of the module doc
/// ("File"), uniqueness aside; `None` when it is a good name.
pub fn field_name_problem(name: &str) -> Option<&'static str> {
    let mut chars = name.chars();
    match chars.next() {
        None => return Some("it is empty"),
        Some(c) if !(c.is_ascii_alphabetic() || c == '_') => {
            return Some("it must start with an ASCII letter or `_`")
        }
        _ => {}
    }
    if !chars.all(|c| c.is_ascii_alphanumeric() || c == '_') {
        return Some("only ASCII letters, digits and `_` are allowed");
    }
    if name.len() > MAX_FIELD_NAME_BYTES {
        return Some("it is longer than the 64 bytes a field name may have");
    }
    if name == "k" || name == "t_s" {
        return Some("`k` and `t_s` are reserved");
    }
    None
}

/// A channel to register: topic, schema name, JSON Schema text.
pub(crate) struct ChannelSpec {
    pub topic: &'static str,
    pub schema_name: &'static str,
    pub schema: Value,
}

const NUMBER_OR_NULL: &str = "number or null (null: not finite)";

fn frame_props(extra: Map<String, Value>) -> Map<String, Value> {
    let mut p = Map::new();
    p.insert(
        "k".into(),
        json!({"type": "integer", "minimum": 0, "description": "frame number, 0 at the run's start"}),
    );
    p.insert(
        "t_s".into(),
        json!({"type": "number", "unit": "s", "description": "simulation time of the frame since the run's start [s]"}),
    );
    p.extend(extra);
    p
}

/// One number-or-null property per name, with its unit (module doc,
/// "Units"); `units` is parallel to `names`.
fn numbers(names: &[String], units: &[Option<String>], what: &str) -> Map<String, Value> {
    names
        .iter()
        .zip(units)
        .map(|(n, unit)| {
            let property = match unit {
                Some(u) => json!({
                    "type": ["number", "null"],
                    "unit": u,
                    "description": format!("{what} `{n}`; {NUMBER_OR_NULL} [{u}]"),
                }),
                None => json!({
                    "type": ["number", "null"],
                    "description": format!("{what} `{n}`; {NUMBER_OR_NULL}; unit not stated by the name"),
                }),
            };
            (n.clone(), property)
        })
        .collect()
}

/// The units plant field names state by their suffix.
fn field_units(names: &[String]) -> Vec<Option<String>> {
    names
        .iter()
        .map(|n| field_unit_symbol(n).map(str::to_string))
        .collect()
}

/// A model's units, one per signal (unknown for a log older than 1.2).
fn model_units(units: &[String], n: usize) -> Vec<Option<String>> {
    if units.is_empty() {
        vec![None; n]
    } else {
        units.iter().cloned().map(Some).collect()
    }
}

/// The unit of `K[i][j]`: `u_cmd` per `x_err`, in [`gain_names`] order.
fn gain_units(inputs: &[Option<String>], states: &[Option<String>]) -> Vec<Option<String>> {
    inputs
        .iter()
        .flat_map(|i| {
            states.iter().map(move |s| match (i, s) {
                (Some(i), Some(s)) if s == "1" => Some(i.clone()),
                (Some(i), Some(s)) => Some(format!("{i}/({s})")),
                _ => None,
            })
        })
        .collect()
}

fn object(description: &str, properties: Map<String, Value>) -> Value {
    let required: Vec<&String> = properties.keys().collect();
    json!({
        "type": "object",
        "description": description,
        "properties": properties,
        "required": required,
        "additionalProperties": false,
    })
}

fn spec(
    topic: &'static str,
    schema_name: &'static str,
    description: &str,
    properties: Map<String, Value>,
) -> ChannelSpec {
    let mut schema = object(description, properties);
    schema["$schema"] = json!("https://json-schema.org/draft/2020-12/schema");
    schema["title"] = json!(schema_name);
    ChannelSpec {
        topic,
        schema_name,
        schema,
    }
}

/// The JSON Schemas of the channels for a run with these field lists, in
/// the order of [`TOPICS`].
pub(crate) fn channel_specs(setup: &RunMetadata) -> Vec<ChannelSpec> {
    let plant = spec(
        TOPIC_PLANT,
        "heli.PlantState.v1",
        "The plant's state after the frame's step, one field per announced state.",
        frame_props(numbers(
            &setup.state_fields,
            &field_units(&setup.state_fields),
            "plant state",
        )),
    );

    let mut act = numbers(
        &setup.command_fields,
        &field_units(&setup.command_fields),
        "command sent to the plant",
    );
    let sat: Map<String, Value> = setup
        .command_fields
        .iter()
        .map(|n| {
            (
                n.clone(),
                json!({"type": "boolean", "description": format!("whether `{n}` was saturated")}),
            )
        })
        .collect();
    act.insert(
        "saturated".into(),
        object("per command: whether it hit its limit in this frame", sat),
    );
    let actuators = spec(
        TOPIC_ACTUATORS,
        "heli.Actuators.v1",
        "The commands sent to the plant in this frame (absolute, after saturation).",
        frame_props(act),
    );

    let state_units = model_units(&setup.model_state_units, setup.model_states.len());
    let input_units = model_units(&setup.model_input_units, setup.model_inputs.len());
    let mut ctl = Map::new();
    ctl.insert(
        "airspeed_mps".into(),
        json!({"type": ["number", "null"], "unit": "m/s", "description": format!("scheduling airspeed; {NUMBER_OR_NULL} [m/s]")}),
    );
    ctl.insert(
        "x_err".into(),
        object(
            "error state x - x_trim(V) in the design model's states and units",
            numbers(&setup.model_states, &state_units, "error state"),
        ),
    );
    ctl.insert(
        "u_cmd".into(),
        object(
            "commanded deviation from trim per model input, before saturation",
            numbers(&setup.model_inputs, &input_units, "commanded deviation"),
        ),
    );
    ctl.insert(
        "u_trim".into(),
        object(
            "trim inputs at the scheduling airspeed",
            numbers(&setup.model_inputs, &input_units, "trim input"),
        ),
    );
    ctl.insert(
        "gains".into(),
        object(
            "active state-feedback gains K (u_cmd = -K x_err), k_<input>_<state>",
            numbers(
                &gain_names(&setup.model_inputs, &setup.model_states),
                &gain_units(&input_units, &state_units),
                "gain",
            ),
        ),
    );
    let controller = spec(
        TOPIC_CONTROLLER,
        "heli.Controller.v1",
        "The control law's view of the frame.",
        frame_props(ctl),
    );

    let predicted = |what: &str| {
        let mut x = Map::new();
        x.insert(
            "x".into(),
            object(
                &format!("{what} linear-model state, deviation from trim in the units of x_err"),
                numbers(&setup.model_states, &state_units, &format!("{what} state")),
            ),
        );
        frame_props(x)
    };
    let prediction = spec(
        TOPIC_PREDICTION,
        "heli.LinearPrediction.v1",
        "The design model stepped alongside the plant with the same commands.",
        predicted("predicted"),
    );
    let closed_loop = spec(
        TOPIC_CLOSED_LOOP,
        "heli.LinearClosedLoop.v1",
        "The prediction model flown by the same control law as the plant (closed-loop prediction).",
        predicted("closed-loop predicted"),
    );

    let mut ev = Map::new();
    ev.insert(
        "k".into(),
        json!({"type": "integer", "minimum": 0, "description": "frame number at which the event happened"}),
    );
    ev.insert(
        "t_s".into(),
        json!({"type": "number", "unit": "s", "description": "simulation time of the event [s]"}),
    );
    ev.insert(
        "level".into(),
        json!({"enum": ["info", "warning", "error"], "description": "severity"}),
    );
    ev.insert(
        "kind".into(),
        json!({"type": "string", "description": "machine-readable tag: trim, saturation_begin, saturation_end, warning, error, stop, ..."}),
    );
    ev.insert(
        "message".into(),
        json!({"type": "string", "description": "human-readable description"}),
    );
    ev.insert(
        "data".into(),
        json!({"type": "object", "description": "event details; for `stop`, `reason` says why the run ended"}),
    );
    let events = spec(
        TOPIC_EVENTS,
        "heli.Event.v1",
        "Something that happened once during the run.",
        ev,
    );
    let measured = spec(
        TOPIC_MEASURED,
        "heli.MeasuredState.v1",
        "What the control law saw of the plant's state in this frame (the sensor model's measurement).",
        frame_props(numbers(&setup.state_fields, &field_units(&setup.state_fields), "measured state")),
    );
    vec![
        plant,
        actuators,
        controller,
        prediction,
        events,
        measured,
        foxglove_log(),
        foxglove_frame_transform(),
        closed_loop,
    ]
}

/// One frame channel's fields in message order, which is the order the
/// JSON writer writes its keys in and the CDR layout: its numbers (the
/// top-level ones first, then each group's members), then its flags.
pub(crate) struct ChannelFields {
    pub numbers: Vec<Key>,
    /// The groups in message order, an empty one too: the JSON message
    /// has it as `{}`.
    pub groups: Vec<&'static str>,
    pub flags: Option<(&'static str, Vec<String>)>,
}

fn keys(group: Option<&'static str>, names: &[String]) -> Vec<Key> {
    names
        .iter()
        .map(|n| Key {
            group,
            key: n.clone(),
        })
        .collect()
}

/// The fields of the frame channel `topic` (module doc, "Channels"); None
/// for a topic that is not a frame channel.
pub(crate) fn frame_fields(setup: &RunMetadata, topic: &str) -> Option<ChannelFields> {
    let s = setup;
    let plain = |numbers, groups| ChannelFields {
        numbers,
        groups,
        flags: None,
    };
    Some(match topic {
        TOPIC_PLANT | TOPIC_MEASURED => plain(keys(None, &s.state_fields), vec![]),
        TOPIC_ACTUATORS => ChannelFields {
            numbers: keys(None, &s.command_fields),
            groups: vec![],
            flags: Some(("saturated", s.command_fields.clone())),
        },
        TOPIC_CONTROLLER => {
            let gains = gain_names(&s.model_inputs, &s.model_states);
            let groups = [
                ("x_err", &s.model_states),
                ("u_cmd", &s.model_inputs),
                ("u_trim", &s.model_inputs),
                ("gains", &gains),
            ];
            let mut ctl = keys(None, &["airspeed_mps".to_string()]);
            for (g, names) in groups {
                ctl.extend(keys(Some(g), names));
            }
            plain(ctl, groups.map(|(g, _)| g).to_vec())
        }
        TOPIC_PREDICTION | TOPIC_CLOSED_LOOP => plain(keys(Some("x"), &s.model_states), vec!["x"]),
        _ => return None,
    })
}

/// A channel as the writer registers it: its topic, schema and encodings.
pub(crate) struct Registration {
    pub topic: &'static str,
    pub schema_name: String,
    pub schema_encoding: &'static str,
    pub message_encoding: &'static str,
    pub schema: Vec<u8>,
}

/// The channels of a run log in `encoding`, in the order of [`TOPICS`]: in
/// a CDR log the frame channels are CDR with a `ros2msg` schema carrying
/// the JSON Schema's units and description, the others JSON as always. A
/// field name that ROS 2 does not allow makes a CDR log an error
/// ([`LogError::NotCdr`]).
pub(crate) fn registrations(
    setup: &RunMetadata,
    encoding: LogEncoding,
) -> Result<Vec<Registration>, LogError> {
    channel_specs(setup)
        .into_iter()
        .map(|spec| match (encoding, frame_fields(setup, spec.topic)) {
            (LogEncoding::Cdr, Some(fields)) => {
                let flags = fields.flags.iter().flat_map(|(_, names)| names);
                let names = fields.numbers.iter().map(|k| &k.key).chain(flags);
                for name in names {
                    if let Some(problem) = cdr::field_name_problem(name) {
                        return Err(LogError::NotCdr {
                            topic: spec.topic,
                            name: name.clone(),
                            problem,
                        });
                    }
                }
                let props = &spec.schema["properties"];
                let unit = |key: &Key| {
                    let p = match key.group {
                        Some(g) => &props[g]["properties"][&key.key],
                        None => &props[&key.key],
                    };
                    p["unit"].as_str().map(str::to_string)
                };
                // `heli.PlantState.v1` → `PlantState`.
                let type_name = spec
                    .schema_name
                    .trim_start_matches("heli.")
                    .split('.')
                    .next()
                    .unwrap_or(spec.schema_name);
                let description = spec.schema["description"].as_str().unwrap_or_default();
                Ok(Registration {
                    topic: spec.topic,
                    schema_name: cdr::schema_name(type_name),
                    schema_encoding: CDR_SCHEMA_ENCODING,
                    message_encoding: CDR_MESSAGE_ENCODING,
                    schema: cdr::ros2msg(type_name, description, &fields, unit).into_bytes(),
                })
            }
            _ => Ok(Registration {
                topic: spec.topic,
                schema_name: spec.schema_name.to_string(),
                schema_encoding: SCHEMA_ENCODING,
                message_encoding: MESSAGE_ENCODING,
                schema: serde_json::to_vec(&spec.schema).expect("a JSON value always serializes"),
            }),
        })
        .collect()
}

/// Foxglove's `time`: `{sec, nsec}` since the run's start.
fn foxglove_time(description: &str) -> Value {
    let mut p = Map::new();
    p.insert(
        "sec".into(),
        json!({"type": "integer", "minimum": 0, "unit": "s", "description": "whole seconds"}),
    );
    p.insert(
        "nsec".into(),
        json!({"type": "integer", "minimum": 0, "maximum": 999_999_999, "unit": "ns", "description": "nanoseconds within the second"}),
    );
    let mut t = object(description, p);
    t["title"] = json!("time");
    t
}

fn string(description: &str) -> Value {
    json!({"type": "string", "description": description})
}

/// `/log`: the fields of Foxglove's `foxglove.Log` (module doc).
fn foxglove_log() -> ChannelSpec {
    let levels: Vec<Value> = ["UNKNOWN", "DEBUG", "INFO", "WARNING", "ERROR", "FATAL"]
        .iter()
        .enumerate()
        .map(|(value, title)| json!({"title": title, "const": value}))
        .collect();
    let mut p = Map::new();
    p.insert("timestamp".into(), foxglove_time("time of the event"));
    p.insert(
        "level".into(),
        json!({"title": "foxglove.LogLevel", "description": "log level", "oneOf": levels}),
    );
    p.insert("message".into(), string("the event's message"));
    p.insert("name".into(), string("the event's kind"));
    p.insert("file".into(), string("empty: an event has no source file"));
    p.insert(
        "line".into(),
        json!({"type": "integer", "minimum": 0, "description": "0: an event has no source line"}),
    );
    spec(TOPIC_LOG, SCHEMA_FOXGLOVE_LOG, "A log message", p)
}

/// Foxglove's `Vector3` (`Quaternion` with `w`) of `unit`.
fn foxglove_vector(title: &str, description: &str, keys: &[&str], unit: &str) -> Value {
    let p: Map<String, Value> = keys
        .iter()
        .map(|k| {
            (
                k.to_string(),
                json!({"type": "number", "unit": unit, "description": format!("{k} component [{unit}]")}),
            )
        })
        .collect();
    let mut v = object(description, p);
    v["title"] = json!(title);
    v
}

/// `/tf`: the fields of Foxglove's `foxglove.FrameTransform` (module doc).
fn foxglove_frame_transform() -> ChannelSpec {
    let mut p = Map::new();
    p.insert("timestamp".into(), foxglove_time("time of the frame"));
    p.insert(
        "parent_frame_id".into(),
        string("`world`: x north, y west, z up"),
    );
    p.insert(
        "child_frame_id".into(),
        string("`base_link`: the aircraft, x forward, y left, z up"),
    );
    p.insert(
        "translation".into(),
        foxglove_vector(
            "foxglove.Vector3",
            "position of the aircraft in world",
            &["x", "y", "z"],
            "m",
        ),
    );
    p.insert(
        "rotation".into(),
        foxglove_vector(
            "foxglove.Quaternion",
            "attitude of the aircraft in world, a unit quaternion",
            &["x", "y", "z", "w"],
            "1",
        ),
    );
    spec(
        TOPIC_TF,
        SCHEMA_FOXGLOVE_TF,
        "A transform between two reference frames in 3D space",
        p,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stop_reason_names_are_the_serialized_ones() {
        use StopKind::*;
        for r in [Completed, HostExited, Timeout, Diverged, Interrupted, Error] {
            assert_eq!(serde_json::to_value(r).unwrap(), r.as_str());
        }
    }
}
