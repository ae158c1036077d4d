//! The DE search's defaults per design model: gains bound and region chosen
//! so that a default design on a JSBSim linearization flies on that plant
//! (issue 12, "defaults that fly"). Where a setting is not given (`heli
//! design --bound/--omega-max`, a scenario's `bound`/`omega_max_radps`):
//!
//! | design model | timing | bound | ω_max |
//! |---|---|---|---|
//! | the paper's (any non-JSBSim model) | any | Table II's 10 | none (the paper's wedge) |
//! | a JSBSim `-servo` linearization | discrete (`rate_hz`) | [`SERVO_DISCRETE_BOUND`] (0.3) | none |
//! | any other JSBSim linearization | discrete | 10 | none |
//! | a JSBSim linearization, `ideal` profile | continuous | [`JSBSIM_BOUND`] (2) | none |
//! | a JSBSim linearization, `realistic` profile | continuous | 2 | [`SERVO_OMEGA_MAX_RADPS`] (30 rad/s) |
//!
//! - **Which model.** A JSBSim linearization is one whose `source` begins
//!   as `heli trim` writes it ([`JSBSIM_SOURCE_PREFIX`]); a realistic one
//!   says so in it ([`REALISTIC_SOURCE_MARK`]). Every other model keeps
//!   the paper's settings, so the paper's numbers do not move.
//! - **Bound 2.** JSBSim's collective acts on `w` about 9 times as strongly
//!   as on the paper's model (B[w, coll] −140 vs −16 m/s²/rad): the ±10
//!   optimum asks for about 12 rad of collective from Table IV's offsets,
//!   saturates, and limit-cycles at 10 mph; ±2 flies 4, 10 and 16 mph
//!   (measured for the shipped `jsbsim-de-*.toml` scenarios, which carry
//!   the measurement in their comment) at 4 % of r_c.
//! - **ω_max on the realistic profile.** The continuous design knows no
//!   servos; its poles at −120 to −1400 1/s are beyond their bandwidth.
//!   Measured at 13 mph from trim on the realistic plant, 1 kHz, one frame
//!   of delay (`heli run`, the DE on `jsbsim-realistic-10mph.json`, seed 1):
//!   ±10 and ±2 are unstable on the full linearization (|z| 1.015, the
//!   preflight) and diverge in flight (|θ| or |φ| past 60° within 1.6 s);
//!   with ω_max 30 rad/s, the robust preset's limit below the servos'
//!   bandwidth ([`super::preset`]), the loop is stable (|z| 0.9993) and
//!   flies the 4 s.
//! - **Discrete designs on a servo model** judge each gain at their rate
//!   with the input delay and the servo states (`super::point`), so the
//!   loop is stable on the plant's small-signal model; what remains is
//!   large offsets. Measured from Table IV's offsets (u, w 5 mph) on the
//!   realistic plant at 100 Hz, 6 s (`heli run`, a scenario designing the
//!   DE on `jsbsim-realistic-<v>mph-servo.json`, `rate_hz = 100`,
//!   `delay_frames = 1`, seed 1): with Table II's ±10, 10 and 16 mph fly
//!   but saturate the collective for 1.3 s at 16 mph, and 4 mph diverges
//!   (|φ| 64° at 2.2 s: the saturated collective's torque upsets the yaw
//!   and roll stabilizers); with ±0.3, the robust preset's bound
//!   ([`super::preset`]), 4, 10 and 16 mph all fly with no saturation,
//!   every state settled by 5.5 s, and r_d is larger (0.31–0.32 against
//!   0.018–0.060: the narrow box is where Table II's budget finds the
//!   small gains a servo loop wants).
//! - **Other discrete designs** (no servo states) keep Table II's ±10.
//! - **A realistic linearization without its servo states** has no
//!   default that flies: the design cannot see the servos' lag. Measured
//!   as above at 10 mph, every design on `jsbsim-realistic-10mph.json`
//!   diverges (|θ| past 60° within 3.5 s): continuous ±2 (the default),
//!   ±1 and ±0.3 (the last two refused by the preflight) and ±0.5,
//!   discrete at 100 Hz ±10 and ±0.3. [`servo_caveat`] says so wherever
//!   such a design is made, and names the model to design on instead.

use super::point::{Timing, SERVO_SUFFIX};
use crate::link::operating_point::{JSBSIM_SOURCE_PREFIX, REALISTIC_SOURCE_MARK};
use crate::model::LinearModel;

/// The gain bound of a continuous DE design on a JSBSim linearization.
pub const JSBSIM_BOUND: f64 = 2.0;
/// The region's speed limit of a continuous DE design on a linearization
/// with servos (rad/s): the robust preset's.
pub const SERVO_OMEGA_MAX_RADPS: f64 = super::preset::OMEGA_MAX_RADPS;

/// The gain bound of a discrete DE design on a JSBSim servo model: the
/// robust preset's (module doc).
pub const SERVO_DISCRETE_BOUND: f64 = super::preset::BOUND;

/// The bound and speed limit a DE design on `model` with `timing` takes
/// when not told (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DeDefaults {
    pub bound: f64,
    /// `inf`: no limit.
    pub omega_max_radps: f64,
}

/// Table II's bound, the paper's region (no speed limit).
pub const TABLE_II: DeDefaults = DeDefaults {
    bound: super::paper::DE_BOUND,
    omega_max_radps: f64::INFINITY,
};

/// Whether `model` is a JSBSim linearization (module doc).
pub fn is_jsbsim(model: &LinearModel) -> bool {
    model.source.starts_with(JSBSIM_SOURCE_PREFIX)
}

/// The defaults for `model` (module doc's table).
pub fn de_defaults(model: &LinearModel, timing: Timing) -> DeDefaults {
    if !is_jsbsim(model) {
        return TABLE_II;
    }
    if timing != Timing::Continuous {
        return if is_servo_model(model) {
            DeDefaults {
                bound: SERVO_DISCRETE_BOUND,
                ..TABLE_II
            }
        } else {
            TABLE_II
        };
    }
    let omega_max_radps = if is_realistic(model) {
        SERVO_OMEGA_MAX_RADPS
    } else {
        f64::INFINITY
    };
    DeDefaults {
        bound: JSBSIM_BOUND,
        omega_max_radps,
    }
}

/// Whether `model` is a realistic-profile linearization (module doc).
fn is_realistic(model: &LinearModel) -> bool {
    model.source.contains(REALISTIC_SOURCE_MARK)
}

/// Whether `model` carries its servo states (`super::point`).
fn is_servo_model(model: &LinearModel) -> bool {
    model.name.ends_with(SERVO_SUFFIX)
}

/// Why a design on `model` will not fly its plant, when it is a
/// realistic-profile JSBSim linearization without its servo states
/// (module doc); `None` for every other model.
pub fn servo_caveat(model: &LinearModel) -> Option<String> {
    (is_jsbsim(model) && is_realistic(model) && !is_servo_model(model)).then(|| {
        format!(
            "model `{name}` is a realistic-profile linearization without its servo states: a design on it \
             does not see the servos' lag, and every one measured diverged on the realistic plant from \
             Table IV's offsets (src/design/defaults.rs); design on `{name}{SERVO_SUFFIX}` at the run's rate \
             (`heli design --model ...{SERVO_SUFFIX}.json --rate-hz 100`, or a scenario's `rate_hz`), or use `heli design --robust`",
            name = model.name
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model(name: &str) -> LinearModel {
        LinearModel::load(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("aircraft/xcell60/linear")
                .join(name),
        )
        .unwrap()
    }

    #[test]
    fn the_paper_keeps_table_ii_and_jsbsim_models_get_theirs() {
        let continuous = Timing::Continuous;
        assert_eq!(
            de_defaults(&model("paper-10mph.json"), continuous),
            TABLE_II
        );
        let ideal = de_defaults(&model("jsbsim-10mph.json"), continuous);
        assert_eq!(ideal.bound, JSBSIM_BOUND);
        assert!(ideal.omega_max_radps.is_infinite());
        let realistic = de_defaults(&model("jsbsim-realistic-10mph.json"), continuous);
        assert_eq!(realistic.bound, JSBSIM_BOUND);
        assert_eq!(realistic.omega_max_radps, SERVO_OMEGA_MAX_RADPS);
        let discrete = Timing::Discrete {
            rate_hz: 100.0,
            delay_frames: 1,
        };
        let servo = de_defaults(&model("jsbsim-realistic-10mph-servo.json"), discrete);
        assert_eq!(servo.bound, SERVO_DISCRETE_BOUND);
        assert!(servo.omega_max_radps.is_infinite());
        assert_eq!(
            de_defaults(&model("jsbsim-realistic-10mph.json"), discrete),
            TABLE_II
        );
    }

    #[test]
    fn only_a_realistic_model_without_servos_gets_the_caveat() {
        let caveat = servo_caveat(&model("jsbsim-realistic-10mph.json")).unwrap();
        assert!(
            caveat.contains("`jsbsim-realistic-10mph-servo`"),
            "{caveat}"
        );
        for name in [
            "jsbsim-realistic-10mph-servo.json",
            "jsbsim-10mph.json",
            "paper-10mph.json",
        ] {
            assert_eq!(servo_caveat(&model(name)), None, "{name}");
        }
    }
}
