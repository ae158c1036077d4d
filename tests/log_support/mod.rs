//! A synthetic run for the run-log tests: a JSBSim-like plant state list,
//! the paper's 5-state / 2-input design model, and frames whose numbers mix
//! smooth signals with arbitrary bit patterns (NaN, ±∞, subnormals, −0.0)
//! so that round trips are tested on every kind of `f64`.

#![allow(dead_code)] // each test binary uses its own part of the support

use heli::log::pose::Pose;
use heli::log::{
    Event, Level, LogFrame, PlantKind, RunHeader, RunMetadata, ScenarioText, TrimPoint, Versions,
};
use serde_json::json;
use std::collections::BTreeMap;

pub const STATE_FIELDS: [&str; 13] = [
    "u_mps",
    "v_mps",
    "w_mps",
    "p_radps",
    "q_radps",
    "r_radps",
    "phi_rad",
    "theta_rad",
    "psi_rad",
    "a1_rad",
    "b1_rad",
    "altitude_m",
    "rotor_radps",
];
pub const COMMAND_FIELDS: [&str; 4] = [
    "delta_coll_rad",
    "delta_lon_rad",
    "delta_lat_rad",
    "delta_ped_rad",
];
pub const MODEL_STATES: [&str; 5] = ["u_mps", "w_mps", "q_radps", "theta_rad", "a1_rad"];
pub const MODEL_INPUTS: [&str; 2] = ["delta_coll_rad", "delta_lon_rad"];
pub const MODEL_STATE_UNITS: [&str; 5] = ["m/s", "m/s", "rad/s", "rad", "rad"];
pub const MODEL_INPUT_UNITS: [&str; 2] = ["rad", "rad"];

fn strings(names: &[&str]) -> Vec<String> {
    names.iter().map(|s| s.to_string()).collect()
}

pub fn header() -> RunHeader {
    let setup = RunMetadata {
        plant_kind: PlantKind::Jsbsim,
        dt_s: 0.001,
        duration_s: 10.0,
        trim: TrimPoint {
            airspeed_mps: 4.4704,
            x: MODEL_STATES.iter().map(|s| (s.to_string(), 0.01)).collect(),
            u: MODEL_INPUTS.iter().map(|s| (s.to_string(), 0.05)).collect(),
        },
        initial_offsets: BTreeMap::from([("u_mps".to_string(), 0.5)]),
        state_fields: strings(&STATE_FIELDS),
        command_fields: strings(&COMMAND_FIELDS),
        model_states: strings(&MODEL_STATES),
        model_inputs: strings(&MODEL_INPUTS),
        model_state_units: strings(&MODEL_STATE_UNITS),
        model_input_units: strings(&MODEL_INPUT_UNITS),
    };
    RunHeader {
        setup,
        versions: Versions::current(Some("heli-link/1".into()), Some("1.3.3".into())),
        scenario: ScenarioText {
            name: "step-u.toml".into(),
            text: "[run]\nduration_s = 10\n# \"quoted\" and ünïcode\n".into(),
        },
        controller_json: r#"{"k":[[1,2,3,4,5],[6,7,8,9,10]]}"#.into(),
        models: BTreeMap::from([(
            "paper-10mph".to_string(),
            r#"{"name":"paper-10mph"}"#.to_string(),
        )]),
    }
}

/// splitmix64: a deterministic stream without a dependency.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Value `i` of frame `k`: usually a smooth signal, one time in eight an
/// arbitrary bit pattern.
fn value(k: u64, i: u64) -> f64 {
    let h = mix(k.wrapping_mul(1000).wrapping_add(i));
    if h.is_multiple_of(8) {
        f64::from_bits(mix(h))
    } else {
        ((k as f64) * 1e-3 * (1.0 + i as f64)).sin() * (i as f64 + 0.5)
    }
}

/// One frame's numbers, owned.
#[derive(Debug, Clone)]
pub struct Frame {
    pub k: u64,
    pub t_s: f64,
    pub plant: Vec<f64>,
    pub commands: Vec<f64>,
    pub saturated: Vec<bool>,
    pub airspeed_mps: f64,
    pub x_err: Vec<f64>,
    pub u_cmd: Vec<f64>,
    pub u_trim: Vec<f64>,
    pub gains: Vec<f64>,
    pub prediction: Vec<f64>,
    pub measured: Vec<f64>,
    pub closed_loop: Vec<f64>,
    pub pose: Option<Pose>,
}

impl Frame {
    pub fn new(k: u64) -> Self {
        let mut i = 0u64;
        let mut take = |n: usize| {
            (0..n)
                .map(|_| {
                    i += 1;
                    value(k, i)
                })
                .collect::<Vec<f64>>()
        };
        let (ns, ni) = (MODEL_STATES.len(), MODEL_INPUTS.len());
        Frame {
            k,
            t_s: k as f64 * 0.001,
            plant: take(STATE_FIELDS.len()),
            commands: take(COMMAND_FIELDS.len()),
            saturated: (0..COMMAND_FIELDS.len())
                .map(|c| mix(k + c as u64).is_multiple_of(5))
                .collect(),
            airspeed_mps: take(1)[0],
            x_err: take(ns),
            u_cmd: take(ni),
            u_trim: take(ni),
            gains: take(ns * ni),
            prediction: take(ns),
            measured: take(STATE_FIELDS.len()),
            closed_loop: take(ns),
            // Every third frame without a pose, as a plant without one.
            // (a pose is finite: the recorder gives none otherwise).
            pose: (!k.is_multiple_of(3)).then(|| {
                let t = k as f64 * 1e-3;
                Pose::from_ned([4.0 * t, t.sin(), -t], 0.1 * t.cos(), 0.2, 3.0 * t)
            }),
        }
    }

    pub fn record(&self) -> LogFrame<'_> {
        LogFrame {
            k: self.k,
            t_s: self.t_s,
            plant_state: &self.plant,
            commands: &self.commands,
            saturated: &self.saturated,
            airspeed_mps: self.airspeed_mps,
            x_err: &self.x_err,
            u_cmd: &self.u_cmd,
            u_trim: &self.u_trim,
            gains: &self.gains,
            prediction: &self.prediction,
            measured: &self.measured,
            closed_loop: &self.closed_loop,
            pose: self.pose,
        }
    }
}

/// The events the synthetic run logs, at frame `k`.
pub fn event(k: u64, level: Level, kind: &str) -> Event {
    let data = json!({"k_at": k, "nested": {"list": [1.5, -2, "x"]}, "text": "line\nbreak \"q\""});
    Event {
        k,
        t_s: k as f64 * 0.001,
        level,
        kind: kind.into(),
        message: format!("{kind} at frame {k}"),
        data: data.as_object().cloned().unwrap_or_default(),
    }
}

/// Bitwise equality, except that every NaN equals every NaN (the log keeps
/// that a value was not finite, not its payload: both NaN and ±∞ become
/// `null`, read back as NaN).
pub fn same(expected: f64, found: f64) -> bool {
    if expected.is_finite() {
        expected.to_bits() == found.to_bits()
    } else {
        found.is_nan()
    }
}
