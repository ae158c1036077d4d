//! The study's runs are the shipped scenario files (`scripts/scenarios/`),
//! flown as they are: one source of truth for the frame rates, gain bounds
//! and limits each controller needs on the JSBSim plant (the files say why),
//! and every run of the study can be re-flown alone with `heli run`.

use crate::link::operating_point::file_tag;
use crate::sim::scenario::{ControllerSpec, DesignMethod, PaperGains, PlantSpec, Scenario};
use crate::units::Speed;
use std::path::{Path, PathBuf};

/// One run of the study.
#[derive(Debug, Clone)]
pub struct StudyRun {
    /// The scenario's name, e.g. `jsbsim-de-4mph`.
    pub name: String,
    /// The controller as the report names it (`DE`, `LQR1`, `DEFC-paper`, ...).
    pub controller: String,
    /// The flown speed.
    pub speed: Speed,
    /// `true` on the JSBSim plant, `false` on a linear plant.
    pub jsbsim: bool,
    pub file: PathBuf,
    /// The loaded scenario and its text, as `run::fly_all` takes them.
    pub scenario: Scenario,
    pub text: String,
}

/// The scenario file names of the paper's study, in report order.
pub fn study_files(speeds: &[Speed]) -> Vec<String> {
    let mut files = Vec::new();
    for method in ["de", "lqr1", "lqr2"] {
        for speed in speeds {
            files.push(format!(
                "jsbsim-{method}-{}{}.toml",
                speed.value,
                file_tag(speed.unit)
            ));
        }
    }
    for gains in ["defc", "lqr1", "lqr2"] {
        files.push(format!("paper-{gains}-linear.toml"));
    }
    files
}

/// The report's name of a scenario's controller.
fn controller_name(spec: &ControllerSpec) -> String {
    match spec {
        ControllerSpec::Design { method, .. } => match method {
            DesignMethod::De => "DE",
            DesignMethod::Lqr1 => "LQR1",
            DesignMethod::Lqr2 => "LQR2",
        }
        .to_string(),
        ControllerSpec::Paper(g) => match g {
            PaperGains::Defc => "DEFC-paper",
            PaperGains::Lqr1 => "LQR1-paper",
            PaperGains::Lqr2 => "LQR2-paper",
        }
        .to_string(),
        ControllerSpec::Gains { file } | ControllerSpec::Schedule { file, .. } => file
            .file_stem()
            .map_or_else(|| "gains".into(), |s| s.to_string_lossy().into_owned()),
    }
}

/// Loads one scenario file as a study run.
pub fn load(path: &Path) -> Result<StudyRun, String> {
    let (scenario, text) = Scenario::load_with_text(path).map_err(|e| e.to_string())?;
    Ok(StudyRun {
        name: scenario.name.clone(),
        controller: controller_name(&scenario.controller),
        speed: scenario.trim_speed,
        jsbsim: matches!(scenario.plant, PlantSpec::Jsbsim { .. }),
        file: path.to_path_buf(),
        scenario,
        text,
    })
}

/// The DE gain bound the study's nominal DE scenario designs with (its
/// model's default when it names none, `design::defaults`).
pub fn de_bound(runs: &[StudyRun], nominal: Speed) -> Option<f64> {
    runs.iter()
        .filter(|r| r.jsbsim && r.speed == nominal)
        .find_map(|r| match &r.scenario.controller {
            ControllerSpec::Design {
                method: DesignMethod::De,
                bound,
                model,
                timing,
                ..
            } => Some(bound.unwrap_or(crate::design::defaults::de_defaults(model, *timing).bound)),
            _ => None,
        })
}
