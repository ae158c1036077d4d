//! The study's realistic section: the designs flown on the `realistic`
//! JSBSim profile (servos, governed rotor, IMU-class sensors) at the rate
//! of a small helicopter's flight computer, each with a plain verdict.
//!
//! Two groups of controllers fly the same cases:
//! - **the paper's transplanted designs**, LQR1, LQR2 and DE from the
//!   study's JSBSim 10 mph linearization (the `ideal` section's gains), to
//!   show what happens to a design judged only in continuous time with
//!   ideal actuators;
//! - **the implementable designs** of the robust preset
//!   ([`crate::design::preset`]): `DE-robust`, and the paper's Q/R by
//!   discrete LQR on the same servo-and-delay models (`LQR1-d`, `LQR2-d`),
//!   all designed on the shipped realistic `-servo` linearizations.
//!
//! The cases: Table IV's offsets at [`SPEEDS_MPH`] (13 mph lies between the
//! design points), and a [`GUST_HEAD_WIND_MPS`] head-wind gust from trim at
//! [`GUST_SPEED_MPH`]. Every run keeps the realistic profile's sensor
//! model, so the controller sees IMU-class noise, bias and latency.
//!
//! The front of settling against robustness ([`pareto`]) is designed here
//! too, and its levels fly Table IV's offsets at
//! [`pareto::FLOWN_SPEED_MPH`], with the profile's sensors and with ideal
//! ones ([`Case::OffsetsNoiseFree`]), in the same batch.
//!
//! The cases are scenario files, written to `DIR/realistic/scenarios/`
//! from the study's nominal DE scenario (its limits, offsets and
//! integration rate, so the shipped file stays the one source of them),
//! with the gains in `DIR/realistic/gains/`: each run can be re-flown
//! alone with `heli run`.

use super::pareto;
use super::scenarios::{self, StudyRun};
use super::{io_err, FlownRun, Progress, Robustness, StudyError};
use crate::design::gains::{DeRecord, GainsFile};
use crate::design::schedule::schedule_of_robust_gain;
use crate::design::{self, preset, ControllerReport, DeOutcome, DesignError};
use crate::model::LinearModel;
use crate::run::{fly_all, FlightOptions, LogFormat};
use crate::sim::scenario::Scenario;
use crate::sim::schedule::GainSchedule;
use crate::units::{Speed, SpeedUnit};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The controller rate of every realistic run (Hz): the preset's.
pub const RATE_HZ: f64 = preset::RATE_HZ;
/// The speeds flown from Table IV's offsets (mph).
pub const SPEEDS_MPH: [f64; 4] = [4.0, 10.0, 13.0, 16.0];
/// The speed of the gust case (mph).
pub const GUST_SPEED_MPH: f64 = 10.0;
/// The gust: a body-axis head wind of this speed (m/s), stepped on at
/// [`GUST_AT_S`], the size the robust-design criteria name.
pub const GUST_HEAD_WIND_MPS: f64 = 3.0;
pub const GUST_AT_S: f64 = 2.0;
/// Run length (s): long enough for the slow u mode of a 0.06-radius design
/// to settle.
pub const DURATION_S: f64 = 10.0;

/// Which case a realistic run flies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Case {
    /// From Table IV's offsets.
    Offsets,
    /// From Table IV's offsets with the sensors ideal (`[noise] model =
    /// "none"`): the design's own settling, which sensor noise would
    /// otherwise mask in the states it holds near their settling floor.
    OffsetsNoiseFree,
    /// From trim, into the head-wind gust.
    Gust,
    /// The cruise-speed change of the shipped transition scenario, on the
    /// robust preset's schedule.
    Transition,
}

impl Case {
    pub fn label(self) -> &'static str {
        match self {
            Case::Offsets => "Table IV offsets",
            Case::OffsetsNoiseFree => "Table IV offsets, no sensor noise",
            Case::Gust => "head-wind gust",
            Case::Transition => "schedule transition",
        }
    }
}

/// The realistic section's results.
#[derive(Debug, Clone)]
pub struct Realistic {
    /// The preset's design models, in design-point order.
    pub model_files: Vec<PathBuf>,
    /// LQR1-d, LQR2-d and DE-robust, each assessed at every design point
    /// in the preset's discrete loop (rate, delay, servos): r_d and region.
    pub designs: Vec<ControllerReport>,
    /// Every run, with its case.
    pub runs: Vec<(Case, FlownRun)>,
    /// The front of settling against robustness ([`pareto`]), each
    /// feasible level flown at [`pareto::FLOWN_SPEED_MPH`].
    pub front: Vec<pareto::Level>,
    pub design_s: f64,
    pub runs_s: f64,
}

impl Realistic {
    /// The run of `controller` in `case` at `speed_mph`.
    pub fn run(&self, controller: &str, case: Case, speed_mph: f64) -> Option<&FlownRun> {
        self.runs
            .iter()
            .find(|(c, r)| {
                *c == case && r.run.controller == controller && r.run.speed.value == speed_mph
            })
            .map(|(_, r)| r)
    }
}

/// The shipped scenario whose speed change the transition case flies.
pub const TRANSITION_SCENARIO: &str = "jsbsim-schedule-transition-4to16mph.toml";
/// The report's name of the robust preset's schedule
/// (`heli schedule --robust`), and its file stem.
pub const ROBUST_SCHEDULE: &str = "DE-robust-schedule";

/// The controller names of the two groups, in report order.
pub const PAPER_GROUP: [&str; 3] = ["DE", "LQR1", "LQR2"];
pub const ROBUST_GROUP: [&str; 3] = [preset::NAME, "LQR1-d", "LQR2-d"];

/// `value` mph.
pub fn mph(value: f64) -> Speed {
    Speed {
        value,
        unit: SpeedUnit::MilesPerHour,
    }
}

/// Designs the preset's controllers on its models (under `root`).
struct RobustDesigns {
    files: Vec<PathBuf>,
    models: Vec<LinearModel>,
    /// DE-robust, LQR1-d, LQR2-d.
    reports: Vec<ControllerReport>,
    de_robust: GainsFile,
    /// DE-robust's gain and report, as the front's preset level.
    de_robust_outcome: DeOutcome,
    schedule: GainSchedule,
}

/// The preset's designs as `heli design --robust` makes them: with its
/// integral action and the bound that goes with it.
fn robust_designs(root: &Path) -> Result<RobustDesigns, StudyError> {
    let with_files = preset::design_models(root)?;
    let (files, models): (Vec<PathBuf>, Vec<LinearModel>) = with_files.iter().cloned().unzip();
    let settings = preset::settings();
    let points = design::design_points(&models, preset::timing())?;
    let mut reports: Vec<ControllerReport> =
        design::point_baselines(&models, &points, settings.wedge)?
            .into_iter()
            .filter(|r| ROBUST_GROUP.contains(&r.name.as_str()))
            .collect();
    let de = design::robust_de_design(&models, preset::timing(), &settings, preset::NAME, &mut ())?;
    let gains = GainsFile::of_report(&de.report, &models[0], &files[0])
        .with_de(DeRecord::of("rand1bin", &settings));
    let schedule =
        schedule_of_robust_gain(&with_files, &de, &settings, &|p| p.display().to_string())?
            .schedule;
    reports.insert(0, de.report.clone());
    Ok(RobustDesigns {
        files,
        models,
        reports,
        de_robust: gains,
        de_robust_outcome: de,
        schedule,
    })
}

/// The scenario text of one case, made from the text `template` (the
/// nominal DE scenario; for [`Case::Transition`] the transition scenario):
/// its plant, limits and offsets are kept; the profile, trim speed (not in
/// a transition), controller, rate, length (not in a transition) and
/// disturbances are the case's. `gains_file` is a gains file, or for a
/// transition a schedule file.
pub fn case_text(
    template: &str,
    name: &str,
    controller: &str,
    gains_file: &str,
    speed_mph: f64,
    case: Case,
) -> Result<String, String> {
    let mut doc: toml::Table = template
        .parse()
        .map_err(|e| format!("the template scenario does not parse: {e}"))?;
    let table = |doc: &mut toml::Table, key: &str| -> Result<toml::Table, String> {
        match doc.remove(key) {
            Some(toml::Value::Table(t)) => Ok(t),
            None => Ok(toml::Table::new()),
            Some(_) => Err(format!("the template's `{key}` is not a table")),
        }
    };
    let s = |v: &str| toml::Value::String(v.to_string());
    doc.insert("name".into(), s(name));
    doc.insert(
        "description".into(),
        s(&format!(
            "{controller} on the realistic JSBSim profile at {RATE_HZ} Hz, {speed_mph} mph, {}. \
             Written by `heli study paper` from its nominal DE scenario.",
            case.label()
        )),
    );
    let mut plant = table(&mut doc, "plant")?;
    plant.insert("profile".into(), s("realistic"));
    doc.insert("plant".into(), plant.into());
    let transition = case == Case::Transition;
    if !transition {
        let mut trim = table(&mut doc, "trim")?;
        trim.insert("speed".into(), s(&format!("{speed_mph} mph")));
        doc.insert("trim".into(), trim.into());
    }
    let mut ctrl = toml::Table::new();
    ctrl.insert(
        "kind".into(),
        s(if transition { "schedule" } else { "gains" }),
    );
    ctrl.insert("file".into(), s(gains_file));
    doc.insert("controller".into(), ctrl.into());
    let mut run = table(&mut doc, "run")?;
    run.insert("rate_hz".into(), toml::Value::Integer(RATE_HZ as i64));
    if !transition {
        run.insert("duration_s".into(), toml::Value::Float(DURATION_S));
    }
    doc.insert("run".into(), run.into());
    // The realistic profile's own sensor model is the one flown, unless
    // the case asks for ideal sensors.
    doc.remove("noise");
    if case == Case::OffsetsNoiseFree {
        let mut noise = toml::Table::new();
        noise.insert("model".into(), s("none"));
        doc.insert("noise".into(), noise.into());
    }
    doc.remove("disturbance");
    if case == Case::Gust {
        doc.remove("initial");
        let mut gust = toml::Table::new();
        gust.insert("kind".into(), s("gust"));
        gust.insert("at_s".into(), toml::Value::Float(GUST_AT_S));
        gust.insert("u".into(), s(&format!("{} m/s", -GUST_HEAD_WIND_MPS)));
        gust.insert("w".into(), s("0 m/s"));
        doc.insert("disturbance".into(), toml::Value::Array(vec![gust.into()]));
    }
    toml::to_string(&doc).map_err(|e| format!("the case scenario does not serialize: {e}"))
}

/// File-name form of a controller name (`DE-robust` → `de-robust`).
fn slug(controller: &str) -> String {
    controller.to_ascii_lowercase()
}

/// The shipped scenarios the cases are made from.
pub struct Templates<'a> {
    /// The nominal DE scenario (offsets and gust cases).
    pub nominal: &'a StudyRun,
    /// [`TRANSITION_SCENARIO`].
    pub transition: &'a StudyRun,
}

/// Designs the preset's controllers, writes every case's gains and
/// scenario under `out/realistic/`, and flies them `jobs` at a time.
/// `paper_designs` are the `ideal` section's JSBSim designs with the model
/// they were made on; the runs' logs are written in `log_format`.
pub fn fly_realistic(
    out: &Path,
    root: &Path,
    templates: Templates,
    paper_designs: (&[Robustness], &LinearModel, &Path),
    (jobs, log_format): (usize, LogFormat),
    progress: &mut dyn Progress,
) -> Result<Realistic, StudyError> {
    let dir = out.join("realistic");
    let (gains_dir, scenario_dir, logs_dir) =
        (dir.join("gains"), dir.join("scenarios"), dir.join("logs"));
    for d in [&gains_dir, &scenario_dir, &logs_dir] {
        std::fs::create_dir_all(d).map_err(io_err(d))?;
    }

    progress
        .stage("design DE-robust, LQR1-d and LQR2-d (the robust preset, 100 Hz, servos, delay)");
    let t = Instant::now();
    let robust = robust_designs(root)?;
    progress.stage(&format!(
        "design the settling-robustness front ({} levels of the decay bound)",
        pareto::NOISE_BOUNDED_DECAYS_RADPS.len() + pareto::UNBOUNDED_DECAYS_RADPS.len()
    ));
    let mut front =
        pareto::design_front(&robust.models, &robust.files[0], &robust.de_robust_outcome)?;
    let design_s = t.elapsed().as_secs_f64();
    let (model_files, designs) = (robust.files, robust.reports);
    let mut files: Vec<(String, GainsFile)> = vec![(preset::NAME.to_string(), robust.de_robust)];
    for r in designs.iter().filter(|r| r.name != preset::NAME) {
        files.push((
            r.name.clone(),
            GainsFile::of_report(r, &robust.models[0], &model_files[0]),
        ));
    }
    for level in &front {
        if let Ok(d) = &level.design {
            files.push((level.name.clone(), d.gains.clone()));
        }
    }
    let schedule_path = gains_dir.join(format!("{ROBUST_SCHEDULE}.json"));
    std::fs::write(&schedule_path, robust.schedule.to_json_string() + "\n")
        .map_err(io_err(&schedule_path))?;
    let (paper, paper_model, paper_file) = paper_designs;
    for name in PAPER_GROUP {
        let d = paper
            .iter()
            .find(|d| d.report.name == name)
            .ok_or_else(|| StudyError::NoDesign(name.to_string()))?;
        files.push((
            name.to_string(),
            GainsFile::of_report(&d.report, paper_model, paper_file),
        ));
    }
    for (name, gains) in &files {
        let path = gains_dir.join(format!("{name}.json"));
        gains.save(&path).map_err(DesignError::from)?;
    }

    let mut planned = Vec::new();
    let mut cases: Vec<(&str, Case, f64)> = Vec::new();
    for (controller, _) in &files {
        if front.iter().any(|l| l.name == *controller) {
            for case in [Case::Offsets, Case::OffsetsNoiseFree] {
                cases.push((controller, case, pareto::FLOWN_SPEED_MPH));
            }
            continue;
        }
        cases.extend(
            SPEEDS_MPH
                .iter()
                .map(|v| (controller.as_str(), Case::Offsets, *v)),
        );
        cases.push((controller, Case::Gust, GUST_SPEED_MPH));
    }
    cases.push((
        ROBUST_SCHEDULE,
        Case::Transition,
        templates.transition.speed.value,
    ));
    for (controller, case, speed_mph) in cases {
        let (name, template) = match case {
            Case::Offsets => (
                format!("realistic-{}-{speed_mph}mph", slug(controller)),
                templates.nominal,
            ),
            Case::OffsetsNoiseFree => (
                format!("realistic-{}-{speed_mph}mph-noise-free", slug(controller)),
                templates.nominal,
            ),
            Case::Gust => (
                format!("realistic-{}-gust-{speed_mph}mph", slug(controller)),
                templates.nominal,
            ),
            Case::Transition => (
                format!("realistic-{}-transition", slug(controller)),
                templates.transition,
            ),
        };
        {
            let text = case_text(
                &template.text,
                &name,
                controller,
                &format!("../gains/{controller}.json"),
                speed_mph,
                case,
            )
            .map_err(|message| StudyError::Scenario {
                file: template.file.clone(),
                message,
            })?;
            let path = scenario_dir.join(format!("{name}.toml"));
            std::fs::write(&path, &text).map_err(io_err(&path))?;
            let run = scenarios::load(&path).map_err(|message| StudyError::Scenario {
                file: path.clone(),
                message,
            })?;
            planned.push((case, run));
        }
    }

    progress.stage(&format!(
        "fly {} runs on the realistic profile at {RATE_HZ} Hz (servos, rotor governor, IMU noise)",
        planned.len()
    ));
    let t = Instant::now();
    let loaded: Vec<(Scenario, String)> = planned
        .iter()
        .map(|(_, r)| (r.scenario.clone(), r.text.clone()))
        .collect();
    let flight = FlightOptions {
        log_dir: Some(logs_dir),
        log_format,
        ..FlightOptions::default()
    };
    let flown = fly_all(&loaded, &flight, jobs);
    let mut runs = Vec::new();
    for ((case, run), outcome) in planned.into_iter().zip(flown) {
        let flown = FlownRun {
            run,
            outcome: outcome.map_err(|e| e.to_string()),
            prediction: None,
        };
        match front.iter_mut().find(|l| l.name == flown.run.controller) {
            Some(level) if case == Case::OffsetsNoiseFree => level.flown_noise_free = Some(flown),
            Some(level) => level.flown = Some(flown),
            None => runs.push((case, flown)),
        }
    }
    Ok(Realistic {
        model_files,
        designs,
        runs,
        front,
        design_s,
        runs_s: t.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEMPLATE: &str = r#"
name = "t"
description = "d"
[plant]
kind = "jsbsim"
aircraft = "xcell60"
profile = "ideal"
integration_hz = 1000
[trim]
speed = "10 mph"
[controller]
kind = "design"
method = "DE"
model = "m.json"
seed = 1
[initial]
u = "5 mph"
w = "5 mph"
[run]
rate_hz = 1000
duration_s = 4
[noise]
seed = 3
[limits]
actuators = { delta_coll = ["-12.5 deg", "18 deg"] }
"#;

    #[test]
    fn a_case_keeps_the_templates_plant_limits_and_offsets() {
        let text = case_text(
            TEMPLATE,
            "x",
            "DE-robust",
            "../gains/DE-robust.json",
            13.0,
            Case::Offsets,
        )
        .unwrap();
        let doc: toml::Table = text.parse().unwrap();
        assert_eq!(doc["plant"]["profile"].as_str(), Some("realistic"));
        assert_eq!(doc["plant"]["integration_hz"].as_integer(), Some(1000));
        assert_eq!(doc["trim"]["speed"].as_str(), Some("13 mph"));
        assert_eq!(doc["controller"]["kind"].as_str(), Some("gains"));
        assert_eq!(doc["run"]["rate_hz"].as_integer(), Some(100));
        assert_eq!(doc["initial"]["u"].as_str(), Some("5 mph"));
        assert!(doc["limits"]["actuators"].get("delta_coll").is_some());
        assert!(
            doc.get("noise").is_none(),
            "the profile's sensor model is flown"
        );
        assert!(doc.get("disturbance").is_none());
    }

    #[test]
    fn the_gust_case_flies_from_trim_into_a_head_wind() {
        let text = case_text(
            TEMPLATE,
            "x",
            "LQR1-d",
            "g.json",
            GUST_SPEED_MPH,
            Case::Gust,
        )
        .unwrap();
        let doc: toml::Table = text.parse().unwrap();
        assert!(doc.get("initial").is_none());
        let gust = &doc["disturbance"][0];
        assert_eq!(gust["kind"].as_str(), Some("gust"));
        assert_eq!(gust["u"].as_str(), Some("-3 m/s"));
        assert_eq!(gust["at_s"].as_float(), Some(GUST_AT_S));
    }

    #[test]
    fn the_noise_free_case_overrides_the_profiles_sensors_with_none() {
        let text = case_text(
            TEMPLATE,
            "x",
            "front-1",
            "g.json",
            10.0,
            Case::OffsetsNoiseFree,
        )
        .unwrap();
        let doc: toml::Table = text.parse().unwrap();
        assert_eq!(doc["noise"]["model"].as_str(), Some("none"));
        assert_eq!(
            doc["noise"].as_table().map(toml::Table::len),
            Some(1),
            "the template's noise seed is not carried over"
        );
        assert_eq!(doc["initial"]["u"].as_str(), Some("5 mph"));
    }

    #[test]
    fn a_template_that_is_not_toml_is_an_error() {
        assert!(case_text("[plant", "x", "c", "g", 4.0, Case::Offsets).is_err());
    }
}
