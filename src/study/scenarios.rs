//! The study's scenario files: generated, written beside the report, and
//! flown by [`crate::run`] like any user's scenario — so every run of the
//! study can be re-flown on its own with `heli run DIR/scenarios/X.toml`.

use crate::units::Speed;
use std::path::Path;

/// One run of the study.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyRun {
    /// File stem and scenario name, e.g. `jsbsim-de-4mph`.
    pub name: String,
    /// The controller as the report names it (`DE`, `LQR1`, `DEFC-paper`, ...).
    pub controller: String,
    /// The flown speed.
    pub speed: Speed,
    /// `true` on the JSBSim plant, `false` on the paper's linear model.
    pub jsbsim: bool,
    /// The TOML text.
    pub text: String,
}

/// The paper's Table IV offsets, its actuator limits, the run rate.
fn common_tail(rate_hz: f64, duration_s: f64) -> String {
    format!(
        r#"
[initial]
u = "5 mph"
w = "5 mph"

[run]
rate_hz = {rate_hz}
duration_s = {duration_s}
"#
    )
}

/// X-Cell 60 class actuator limits (NOTES.md: cyclic ±8°, collective −12.5..+18°).
const JSBSIM_LIMITS: &str = r#"
[limits]
actuators = { delta_coll = ["-12.5 deg", "18 deg"], delta_lon = ["-8 deg", "8 deg"] }
"#;

/// The JSBSim runs: each method designed on `design_model` at start-up (the
/// paper's method: LQR1/LQR2 from its Q/R, DE with its settings and `seed`),
/// flown at each of `speeds`.
pub fn jsbsim_runs(
    design_model: &Path,
    speeds: &[Speed],
    seed: u64,
    rate_hz: f64,
    duration_s: f64,
) -> Vec<StudyRun> {
    let mut runs = Vec::new();
    for method in ["DE", "LQR1", "LQR2"] {
        for speed in speeds {
            let name = format!(
                "jsbsim-{}-{}",
                method.to_lowercase(),
                crate::link::operating_point::model_stem(*speed).trim_start_matches("jsbsim-")
            );
            let text = format!(
                r#"name = "{name}"
description = "{method} designed by the paper's method on {model}, flown on the JSBSim plant trimmed at {speed} from Table IV's offsets (heli study paper)."

[plant]
kind = "jsbsim"
aircraft = "xcell60"

[trim]
speed = "{speed}"

[controller]
kind = "design"
method = "{method}"
model = "{model}"
seed = {seed}
{tail}{JSBSIM_LIMITS}"#,
                model = design_model.display(),
                tail = common_tail(rate_hz, duration_s),
            );
            runs.push(StudyRun {
                name,
                controller: method.to_string(),
                speed: *speed,
                jsbsim: true,
                text,
            });
        }
    }
    runs
}

/// The paper's printed Table III gains on the paper's own linear model.
pub fn paper_runs(paper_model: &Path, speed: Speed, rate_hz: f64, duration_s: f64) -> Vec<StudyRun> {
    ["DEFC", "LQR1", "LQR2"]
        .iter()
        .map(|gains| {
            let name = format!("paper-{}-linear", gains.to_lowercase());
            let text = format!(
                r#"name = "{name}"
description = "The paper's printed {gains} gain (Table III) on the paper's linear model (equation 1), from Table IV's offsets (heli study paper)."

[plant]
kind = "linear"
model = "{model}"

[trim]
speed = "{speed}"

[controller]
kind = "paper"
name = "{gains}"
{tail}"#,
                model = paper_model.display(),
                tail = common_tail(rate_hz, duration_s),
            );
            StudyRun {
                name,
                controller: format!("{gains}-paper"),
                speed,
                jsbsim: false,
                text,
            }
        })
        .collect()
}
