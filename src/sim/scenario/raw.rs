//! The scenario file as serde sees it: every table with unknown keys
//! refused, quantities still text (checked by `check`; a bare number is
//! kept as text so that the check says its unit is missing). Each table
//! says what it expects by its TOML name, never by its Rust one.

use super::design::{DesignMethod, PaperGains};
use crate::units::QuantityText;
use serde::Deserialize;
use std::collections::BTreeMap;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a scenario (a TOML document)")]
pub(super) struct RawScenario {
    pub(super) name: String,
    #[serde(default)]
    pub(super) description: String,
    pub(super) plant: RawPlant,
    pub(super) trim: RawTrim,
    pub(super) controller: RawController,
    #[serde(default)]
    pub(super) initial: BTreeMap<String, QuantityText>,
    pub(super) run: RawRun,
    #[serde(default)]
    pub(super) disturbance: Vec<RawDisturbance>,
    pub(super) noise: Option<RawNoise>,
    pub(super) transition: Option<RawTransition>,
    pub(super) limits: Option<RawLimits>,
}

// Tables with a `kind` are flat structs rather than tagged enums: serde
// buffers a tagged enum's content and then loses the line and the field of
// a bad value; here the kind's own fields are checked by `KindFields`.

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(super) enum PlantKind {
    Jsbsim,
    Linear,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a `[plant]` table")]
pub(super) struct RawPlant {
    pub(super) kind: PlantKind,
    pub(super) aircraft: Option<String>,
    pub(super) model: Option<String>,
    pub(super) input_delay_frames: Option<usize>,
    pub(super) profile: Option<crate::link::Profile>,
    pub(super) integration_hz: Option<u32>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a `[trim]` table")]
pub(super) struct RawTrim {
    pub(super) speed: QuantityText,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(super) enum ControllerKind {
    Gains,
    Design,
    Schedule,
    Paper,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a `[controller]` table")]
pub(super) struct RawController {
    pub(super) kind: ControllerKind,
    pub(super) file: Option<String>,
    pub(super) method: Option<DesignMethod>,
    pub(super) model: Option<String>,
    pub(super) seed: Option<u64>,
    pub(super) bound: Option<f64>,
    pub(super) omega_max_radps: Option<f64>,
    pub(super) rate_hz: Option<f64>,
    pub(super) delay_frames: Option<usize>,
    pub(super) integral: Option<String>,
    pub(super) max_noise_rate_radps: Option<f64>,
    pub(super) name: Option<PaperGains>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a `[run]` table")]
pub(super) struct RawRun {
    pub(super) rate_hz: f64,
    pub(super) duration_s: f64,
    pub(super) prediction_delay_frames: Option<usize>,
    pub(super) prediction_model: Option<String>,
    #[serde(default)]
    pub(super) long_run: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub(super) enum DisturbanceKind {
    Gust,
    Doublet,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a `[[disturbance]]` table")]
pub(super) struct RawDisturbance {
    pub(super) kind: DisturbanceKind,
    pub(super) at_s: Option<f64>,
    pub(super) u: Option<QuantityText>,
    pub(super) w: Option<QuantityText>,
    pub(super) duration_s: Option<f64>,
    pub(super) input: Option<String>,
    pub(super) amplitude: Option<QuantityText>,
    pub(super) start_s: Option<f64>,
    pub(super) half_period_s: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a `[noise]` table")]
pub(super) struct RawNoise {
    pub(super) model: Option<String>,
    pub(super) seed: Option<u64>,
    #[serde(default)]
    pub(super) std: BTreeMap<String, QuantityText>,
    #[serde(default)]
    pub(super) bias: BTreeMap<String, QuantityText>,
    #[serde(default)]
    pub(super) latency_s: BTreeMap<String, f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a `[transition]` table")]
pub(super) struct RawTransition {
    pub(super) from: QuantityText,
    pub(super) to: QuantityText,
    pub(super) start_s: f64,
    pub(super) duration_s: Option<f64>,
    pub(super) rate_per_s: Option<QuantityText>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, expecting = "a `[limits]` table")]
pub(super) struct RawLimits {
    pub(super) max_attitude: Option<QuantityText>,
    pub(super) max_speed: Option<QuantityText>,
    #[serde(default)]
    pub(super) actuators: BTreeMap<String, Vec<QuantityText>>,
}
