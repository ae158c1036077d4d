//! The named robust design, `DE-robust` (`heli design --robust`, and the
//! study's realistic section): one place for its defaults, so the CLI and
//! the study design the same controller.
//!
//! - **Rate and delay.** 100 Hz with one frame of input delay: the rate of
//!   small-helicopter flight computers (50–100 Hz), and the frame a
//!   lockstep controller needs to compute its command.
//! - **Region.** The paper's wedge (ζ ≥ 0.7, Re s ≤ −1) intersected with the
//!   disk |s| ≤ 30 rad/s: below the servos' bandwidth (a few hertz, 20–40
//!   rad/s) and a tenth of the 100 Hz Nyquist frequency (314 rad/s), so no
//!   closed-loop mode asks for more than the servos and the frame rate give.
//! - **Points.** The realistic profile's 4, 10 and 16 mph linearizations
//!   with their servo states (`jsbsim-realistic-<v>mph-servo.json`), the
//!   cruise envelope's ends and middle; the DE maximizes the smallest
//!   robustness over them.
//! - **Integral action** on `u` ([`integral`]): the models are augmented
//!   with `int_u` ([`super::integral`]), so a steady head wind leaves no
//!   steady airspeed error; the gain is 2×6. `w` stays proportional (the
//!   cruise controller's job is the airspeed; `--integral u,w` adds it).
//!   `heli design --robust --integral none` is the preset without
//!   integral action. `heli schedule --robust` and the study's realistic
//!   section design with it too, so all three fly the same DE-robust.
//! - **Gain bound** ±[`BOUND`] instead of Table II's ±10, with or without
//!   integral action. With integral action and ±10 (and ±5) the DE (Table
//!   II's population and generations, seed 1) finds no gain with every
//!   pole of the three points in the region; narrower bounds find
//!   feasible gains, the smallest r_d over the points (`heli design
//!   --robust --bound B --json`, measured): ±2 0.066, ±1 0.146, ±0.5
//!   0.244, ±0.3 0.275, ±0.2 0.270, ±0.1 0.242. ±0.3 is the best of
//!   these. Without integral action (`--integral none`) ±10 is feasible
//!   but its optimum is the worse one: r_d 0.0565 against 0.2856 at ±0.3
//!   (same command), a search space too wide for Table II's budget to
//!   find the small gains a servo loop wants.
//! - **Noise bound**, with or without integral action: the IMU-class sensor noise may
//!   drive each servo command's rate to at most [`MAX_NOISE_RATE_RADPS`]
//!   = 0.13 rad/s RMS at every point ([`super::noise`]): a tenth of the
//!   slower (cyclic) servo's rate limit, 1.33 rad/s
//!   (`fcs/servo-cyclic-rate-rad_sec` in `aircraft/xcell60/xcell60.xml`),
//!   so a 3σ noise excursion takes under a third of a servo's slew and the
//!   rest is left to the control. Unbounded, the DE's gain (seed 1) has
//!   0.44 rad/s RMS on the collective, a sixth of that servo's 2.54 rad/s
//!   limit, flown 0.44 on the realistic plant. Measured (`heli design
//!   --robust --max-noise-rate X --seed S --json`, smallest r_d over the
//!   points, seeds 1–5): ∞ 0.275 0.262 0.269 0.255 0.270; 0.13 0.234
//!   0.199 0.235 0.216 0.234 (median −13 %). Without integral action
//!   (`--integral none`, same command, seed 1): ∞ r_d 0.2856 with 0.466
//!   rad/s RMS, 0.13 r_d 0.2851 with 0.112. (With Table II's ±10 instead
//!   of ±0.3 the DE found no gain that meets 0.13.)
//! - **Everything else** is the paper's Table II (`DeDesign::default`).

use super::integral::{augment, Integral, IntegralError};
use super::point::Timing;
use super::study::DeDesign;
use crate::control::Wedge;
use crate::model::{LinearModel, ModelError};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// The controller rate (Hz).
pub const RATE_HZ: f64 = 100.0;
/// The input delay of the design loop (frames).
pub const DELAY_FRAMES: usize = 1;
/// The region's speed limit (rad/s).
pub const OMEGA_MAX_RADPS: f64 = 30.0;
/// The operating points of the multi-point design (mph).
pub const SPEEDS_MPH: [u32; 3] = [4, 10, 16];
/// The gain bound of the preset (module doc).
pub const BOUND: f64 = 0.3;
/// The preset's noise bound (rad/s RMS per servo command, module doc).
pub const MAX_NOISE_RATE_RADPS: f64 = 0.13;
/// The report's name of the preset's DE design.
pub const NAME: &str = "DE-robust";

/// The preset's design models under the project root `root`.
pub fn models(root: &Path) -> Vec<PathBuf> {
    let dir = root.join("aircraft/xcell60/linear");
    SPEEDS_MPH
        .iter()
        .map(|v| dir.join(format!("jsbsim-realistic-{v}mph-servo.json")))
        .collect()
}

/// Why the preset's design models could not be made.
#[derive(Debug, Error)]
pub enum PresetError {
    #[error("the preset's model {}: {source}", path.display())]
    Model { path: PathBuf, source: ModelError },
    #[error("the preset's model {}: {source}", path.display())]
    Integral {
        path: PathBuf,
        source: IntegralError,
    },
}

/// The preset's design models under `root` ([`models`]), each loaded and
/// augmented with the preset's [`integral`] action, with its file.
pub fn design_models(root: &Path) -> Result<Vec<(PathBuf, LinearModel)>, PresetError> {
    let integral = integral();
    models(root)
        .into_iter()
        .map(|path| {
            let model = match LinearModel::load(&path) {
                Ok(m) => m,
                Err(source) => return Err(PresetError::Model { path, source }),
            };
            match augment(&model, &integral) {
                Ok(m) => Ok((path, m)),
                Err(source) => Err(PresetError::Integral { path, source }),
            }
        })
        .collect()
}

/// The preset's integral action (module doc).
pub fn integral() -> Integral {
    Integral::u()
}

/// The preset's discrete evaluation.
pub fn timing() -> Timing {
    Timing::Discrete {
        rate_hz: RATE_HZ,
        delay_frames: DELAY_FRAMES,
    }
}

/// The preset's DE settings: Table II with the speed-limited region, the
/// preset's bound and its noise bound, with or without integral action.
pub fn settings() -> DeDesign {
    let paper = DeDesign::default();
    DeDesign {
        wedge: Wedge {
            omega_max_radps: OMEGA_MAX_RADPS,
            ..paper.wedge
        },
        bound: BOUND,
        max_noise_rate_radps: MAX_NOISE_RATE_RADPS,
        ..paper
    }
}
