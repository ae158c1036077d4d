//! Raw → checked: every field parsed and checked on its own (files found,
//! models and schedules read, units and kinds known), then the scenario's
//! consistency (`consistency`). Every error names its field.

use super::consistency::{check_consistency, SPEED_MATCH_TOL_MPS};
use super::design::DesignMethod;
use super::raw::*;
use super::{
    ActuatorLimitText, ControllerSpec, PlantSpec, Scenario, ScenarioError, DEFAULT_MAX_ATTITUDE,
    DEFAULT_MAX_SPEED, MAX_DELAY_FRAMES, MAX_FRAMES, MAX_PLAIN_FRAMES, MAX_PLAIN_RATE_HZ,
};
use crate::design::integral::{augment, Integral};
use crate::design::point::{Timing, DEFAULT_DELAY_FRAMES};
use crate::model::LinearModel;
use crate::sim::runner::sensor::MAX_LATENCY_S;
use crate::sim::runner::{Disturbance, DivergenceLimits, NoiseSpec, SensorBase, Transition};
use crate::sim::schedule::GainSchedule;
use crate::units::Quantity;
use crate::units::{PhysUnit, QuantityText, Speed};
use std::cell::RefCell;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Error construction bound to one file and its directory, and the files
/// the scenario refers to as they are found ([`Scenario::files`]).
pub(super) struct Ctx<'a> {
    pub(super) path: &'a Path,
    pub(super) dir: &'a Path,
    pub(super) files: RefCell<Vec<PathBuf>>,
    /// Models already read, by path ([`super::ModelCache`]).
    pub(super) models: Option<&'a super::ModelCache>,
}

impl Ctx<'_> {
    pub(super) fn field(
        &self,
        field: impl Into<String>,
        problem: impl Into<String>,
    ) -> ScenarioError {
        ScenarioError::Field {
            path: self.path.to_path_buf(),
            field: field.into(),
            problem: problem.into(),
        }
    }

    pub(super) fn inconsistent(&self, problem: impl Into<String>) -> ScenarioError {
        ScenarioError::Inconsistent {
            path: self.path.to_path_buf(),
            problem: problem.into(),
        }
    }

    fn quantity(&self, field: &str, text: &str) -> Result<Quantity, ScenarioError> {
        Quantity::parse(text).map_err(|source| ScenarioError::Quantity {
            path: self.path.to_path_buf(),
            field: field.into(),
            source,
        })
    }

    fn quantity_in(&self, field: &str, text: &str, unit: PhysUnit) -> Result<f64, ScenarioError> {
        Quantity::parse_in(text, unit).map_err(|source| ScenarioError::Quantity {
            path: self.path.to_path_buf(),
            field: field.into(),
            source,
        })
    }

    fn speed(&self, field: &str, text: &str) -> Result<Speed, ScenarioError> {
        text.parse().map_err(|source| ScenarioError::Speed {
            path: self.path.to_path_buf(),
            field: field.into(),
            source,
        })
    }

    fn file(&self, field: &str, rel: &str) -> Result<PathBuf, ScenarioError> {
        if rel.trim().is_empty() {
            return Err(self.field(field, "is empty"));
        }
        let file = self.dir.join(rel);
        match crate::input::find_regular_file(&file) {
            Ok(Some(_)) => {
                self.files.borrow_mut().push(file.clone());
                Ok(file)
            }
            Ok(None) => Err(ScenarioError::MissingFile {
                path: self.path.to_path_buf(),
                field: field.into(),
                file,
            }),
            // A FIFO, a directory, a file that cannot be read: said as it is.
            Err(e) => Err(self.field(field, e.to_string())),
        }
    }

    fn model(&self, field: &str, rel: &str) -> Result<(PathBuf, LinearModel), ScenarioError> {
        let cached = self.dir.join(rel);
        if let Some(model) = self.models.and_then(|c| c.get(&cached)) {
            self.files.borrow_mut().push(cached.clone());
            return Ok((cached, model));
        }
        let file = self.file(field, rel)?;
        let model = self.load_model(field, &file)?;
        Ok((file, model))
    }

    /// The model in `file`, an error naming `field` when it does not load.
    fn load_model(&self, field: &str, file: &Path) -> Result<LinearModel, ScenarioError> {
        if let Some(model) = self.models.and_then(|c| c.get(file)) {
            return Ok(model);
        }
        let model = LinearModel::load(file).map_err(|source| ScenarioError::Model {
            path: self.path.to_path_buf(),
            field: field.into(),
            source,
        })?;
        if let Some(cache) = self.models {
            cache.insert(file, &model);
        }
        Ok(model)
    }

    /// A time in seconds: finite and ≥ 0 (or > 0 when `positive`).
    fn time(&self, field: &str, t: f64, positive: bool) -> Result<f64, ScenarioError> {
        let ok = t.is_finite() && if positive { t > 0.0 } else { t >= 0.0 };
        if ok {
            Ok(t)
        } else {
            let want = if positive { "> 0" } else { "≥ 0" };
            Err(self.field(field, format!("{t} s must be finite and {want}")))
        }
    }
}

/// The prediction model when the scenario names none (module doc,
/// "Prediction").
fn default_prediction_model(
    cx: &Ctx<'_>,
    plant: &PlantSpec,
    controller: &ControllerSpec,
    trim_speed: Speed,
) -> Result<Option<LinearModel>, ScenarioError> {
    match (plant, controller) {
        (PlantSpec::Linear { model, .. }, _) | (_, ControllerSpec::Design { model, .. }) => {
            Ok(Some(model.clone()))
        }
        (_, ControllerSpec::Schedule { file, schedule }) => {
            let distance =
                |p: &crate::sim::schedule::SchedulePoint| (p.speed_mps() - trim_speed.mps()).abs();
            let Some((i, (_, nearest))) = schedule
                .points()
                .iter()
                .zip(schedule.model_files(file))
                .enumerate()
                .min_by(|a, b| distance(a.1 .0).total_cmp(&distance(b.1 .0)))
            else {
                return Ok(None);
            };
            let field = format!("controller.file: points[{i}].model");
            cx.load_model(&field, &nearest).map(Some)
        }
        _ => Ok(None),
    }
}

/// The optional fields of a table with a `kind`: each kind takes some of
/// them; one given for another kind is an error, as is a missing one the
/// kind needs.
struct KindFields<'a> {
    cx: &'a Ctx<'a>,
    table: String,
    kind: String,
    /// Every optional field of the table and whether the file gives it.
    given: Vec<(&'static str, bool)>,
}

impl<'a> KindFields<'a> {
    fn new(
        cx: &'a Ctx<'a>,
        table: impl Into<String>,
        kind: impl std::fmt::Debug,
        given: Vec<(&'static str, bool)>,
    ) -> Self {
        let kind = format!("{kind:?}").to_lowercase();
        KindFields {
            cx,
            table: table.into(),
            kind,
            given,
        }
    }

    /// Refuses any given field outside `allowed`.
    fn allow(&self, allowed: &[&str]) -> Result<(), ScenarioError> {
        match self
            .given
            .iter()
            .find(|(name, is_given)| *is_given && !allowed.contains(name))
        {
            Some((name, _)) => Err(self.cx.field(
                format!("{}.{name}", self.table),
                format!("does not apply to kind = {:?}", self.kind),
            )),
            None => Ok(()),
        }
    }

    fn need<T>(&self, name: &str, v: Option<T>) -> Result<T, ScenarioError> {
        v.ok_or_else(|| {
            self.cx.field(
                format!("{}.{name}", self.table),
                format!("is required for kind = {:?}", self.kind),
            )
        })
    }
}

pub(super) fn check(raw: RawScenario, cx: &Ctx) -> Result<Scenario, ScenarioError> {
    if raw.name.trim().is_empty() {
        return Err(cx.field("name", "is empty"));
    }
    let mut warnings = vec![];
    let p = raw.plant;
    let given = vec![
        ("aircraft", p.aircraft.is_some()),
        ("model", p.model.is_some()),
        ("input_delay_frames", p.input_delay_frames.is_some()),
        ("profile", p.profile.is_some()),
        ("integration_hz", p.integration_hz.is_some()),
    ];
    let f = KindFields::new(cx, "plant", p.kind, given);
    let plant = match p.kind {
        PlantKind::Jsbsim => {
            f.allow(&["aircraft", "profile", "integration_hz"])?;
            let aircraft = f.need("aircraft", p.aircraft)?;
            let valid = !aircraft.is_empty()
                && aircraft
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-'));
            if !valid {
                return Err(cx.field(
                    "plant.aircraft",
                    format!("{aircraft:?} is not an aircraft name (letters, digits, '_', '-')"),
                ));
            }
            let rate_hz = raw.run.rate_hz;
            let integration_hz = p
                .integration_hz
                .unwrap_or(crate::link::Profile::DEFAULT_INTEGRATION_HZ);
            // The floor first: a rate below it is refused for what it is,
            // whether or not it is also a fraction of the integration rate.
            if rate_hz < super::MIN_JSBSIM_RATE_HZ {
                return Err(cx.field(
                    "run.rate_hz",
                    format!(
                        "{rate_hz} Hz is below the {} Hz a jsbsim plant is integrated at, at least",
                        super::MIN_JSBSIM_RATE_HZ
                    ),
                ));
            }
            if !(rate_hz.is_finite() && rate_hz >= 1.0 && rate_hz.fract() == 0.0 && rate_hz <= 1e6)
            {
                return Err(cx.field(
                    "run.rate_hz",
                    format!("{rate_hz} must be a whole number of Hz on a JSBSim plant (plant.integration_hz = {integration_hz} Hz is a multiple of it)"),
                ));
            }
            let stepping = crate::link::Stepping::new(rate_hz as u32, integration_hz)
                .map_err(|e| cx.field("plant.integration_hz", e.to_string()))?;
            PlantSpec::Jsbsim {
                aircraft,
                profile: p.profile.unwrap_or_default(),
                stepping,
            }
        }
        PlantKind::Linear => {
            f.allow(&["model", "input_delay_frames"])?;
            let (model_path, model) = cx.model("plant.model", &f.need("model", p.model)?)?;
            let delay = delay_frames(cx, "plant.input_delay_frames", p.input_delay_frames)?;
            PlantSpec::Linear {
                model_path,
                model,
                input_delay_frames: delay.unwrap_or(0),
            }
        }
    };
    let trim_speed = cx.speed("trim.speed", &raw.trim.speed)?;
    if trim_speed.value < 0.0 {
        return Err(cx.field("trim.speed", format!("{trim_speed} is negative")));
    }
    let c = raw.controller;
    let given = vec![
        ("file", c.file.is_some()),
        ("method", c.method.is_some()),
        ("model", c.model.is_some()),
        ("seed", c.seed.is_some()),
        ("bound", c.bound.is_some()),
        ("omega_max_radps", c.omega_max_radps.is_some()),
        ("rate_hz", c.rate_hz.is_some()),
        ("delay_frames", c.delay_frames.is_some()),
        ("integral", c.integral.is_some()),
        ("max_noise_rate_radps", c.max_noise_rate_radps.is_some()),
        ("name", c.name.is_some()),
    ];
    let f = KindFields::new(cx, "controller", c.kind, given);
    let controller = match c.kind {
        ControllerKind::Gains => {
            f.allow(&["file"])?;
            ControllerSpec::Gains {
                file: cx.file("controller.file", &f.need("file", c.file)?)?,
            }
        }
        ControllerKind::Design => {
            f.allow(&[
                "method",
                "model",
                "seed",
                "bound",
                "omega_max_radps",
                "rate_hz",
                "delay_frames",
                "integral",
                "max_noise_rate_radps",
            ])?;
            let method = f.need("method", c.method)?;
            let (model_path, model) = cx.model("controller.model", &f.need("model", c.model)?)?;
            let integral = match &c.integral {
                Some(text) => Integral::parse(text)
                    .map_err(|e| cx.field("controller.integral", e.to_string()))?,
                None => Integral::none(),
            };
            // Checked here so a bad one is a scenario error; the design
            // augments its own copy (`run::resolve`).
            augment(&model, &integral)
                .map_err(|e| cx.field("controller.integral", e.to_string()))?;
            match (method, c.seed) {
                (DesignMethod::De, None) => {
                    return Err(cx.field(
                        "controller.seed",
                        "DE needs a seed (runs must be reproducible)",
                    ))
                }
                (DesignMethod::Lqr1 | DesignMethod::Lqr2, Some(_)) => {
                    return Err(cx.field(
                        "controller.seed",
                        "only DE takes a seed; LQR is deterministic",
                    ))
                }
                _ => {}
            }
            match c.bound {
                Some(_) if method != DesignMethod::De => {
                    return Err(cx.field("controller.bound", "only DE searches within a bound"))
                }
                Some(b) if !(b.is_finite() && b > 0.0) => {
                    return Err(cx.field("controller.bound", format!("{b} must be finite and > 0")))
                }
                _ => {}
            }
            let de_only = [
                ("controller.omega_max_radps", c.omega_max_radps.is_some()),
                ("controller.rate_hz", c.rate_hz.is_some()),
                ("controller.delay_frames", c.delay_frames.is_some()),
                (
                    "controller.max_noise_rate_radps",
                    c.max_noise_rate_radps.is_some(),
                ),
            ];
            if let Some((field, _)) = de_only.iter().find(|(_, given)| *given) {
                if method != DesignMethod::De {
                    return Err(cx.field(
                        *field,
                        "only DE takes a pole region or a discrete design; LQR1/LQR2 are the paper's continuous designs",
                    ));
                }
            }
            if let Some(w) = c.omega_max_radps {
                if w.is_nan() || w <= 0.0 {
                    return Err(cx.field(
                        "controller.omega_max_radps",
                        format!("{w} must be > 0 (rad/s; inf for no speed limit)"),
                    ));
                }
            }
            let timing = match (c.rate_hz, c.delay_frames) {
                (None, None) => Timing::Continuous,
                (None, Some(_)) => {
                    return Err(cx.field(
                        "controller.delay_frames",
                        "needs controller.rate_hz (the delay is in frames of the design rate)",
                    ))
                }
                (Some(rate_hz), delay) => {
                    let delay = delay_frames(cx, "controller.delay_frames", delay)?;
                    if !(rate_hz.is_finite() && rate_hz > 0.0) {
                        return Err(cx.field(
                            "controller.rate_hz",
                            format!("{rate_hz} must be finite and > 0"),
                        ));
                    }
                    Timing::Discrete {
                        rate_hz,
                        delay_frames: delay.unwrap_or(DEFAULT_DELAY_FRAMES),
                    }
                }
            };
            if let Some(x) = c.max_noise_rate_radps {
                if timing == Timing::Continuous {
                    return Err(cx.field(
                        "controller.max_noise_rate_radps",
                        "needs controller.rate_hz (the noise bound is judged on the discrete loop)",
                    ));
                }
                if x.is_nan() || x <= 0.0 {
                    return Err(cx.field(
                        "controller.max_noise_rate_radps",
                        format!("{x} must be > 0 (rad/s RMS; inf for no bound)"),
                    ));
                }
            }
            ControllerSpec::Design {
                method,
                model_path,
                model,
                seed: c.seed,
                bound: c.bound,
                omega_max_radps: c.omega_max_radps,
                timing,
                integral,
                max_noise_rate_radps: c.max_noise_rate_radps,
            }
        }
        ControllerKind::Schedule => {
            f.allow(&["file"])?;
            let file = cx.file("controller.file", &f.need("file", c.file)?)?;
            let schedule = GainSchedule::load(&file).map_err(|source| ScenarioError::Schedule {
                path: cx.path.to_path_buf(),
                field: "controller.file".into(),
                source,
            })?;
            cx.files.borrow_mut().extend(schedule.model_files(&file));
            ControllerSpec::Schedule { file, schedule }
        }
        ControllerKind::Paper => {
            f.allow(&["name"])?;
            ControllerSpec::Paper(f.need("name", c.name)?)
        }
    };

    // Run length.
    let rate_hz = raw.run.rate_hz;
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return Err(cx.field("run.rate_hz", format!("{rate_hz} must be finite and > 0")));
    }
    let duration_s = cx.time("run.duration_s", raw.run.duration_s, true)?;
    if duration_s * rate_hz > MAX_FRAMES {
        return Err(cx.field(
            "run.duration_s",
            format!("{duration_s} s at {rate_hz} Hz is more than {MAX_FRAMES} frames"),
        ));
    }
    let frames = duration_s * rate_hz;
    if (frames > MAX_PLAIN_FRAMES || rate_hz > MAX_PLAIN_RATE_HZ) && !raw.run.long_run {
        return Err(cx.field(
            "run.duration_s",
            format!(
                "{duration_s} s at {rate_hz} Hz is {frames:.0} frames; more than {MAX_PLAIN_FRAMES} \
                 frames or a rate over {MAX_PLAIN_RATE_HZ} Hz needs `run.long_run = true`"
            ),
        ));
    }
    if frames > MAX_PLAIN_FRAMES || rate_hz > MAX_PLAIN_RATE_HZ {
        warnings.push(format!(
            "a long run (run.long_run): {frames:.0} frames, {duration_s} s at {rate_hz} Hz"
        ));
    }
    if (duration_s * rate_hz).round() < 1.0 {
        return Err(cx.field(
            "run.duration_s",
            format!("{duration_s} s at {rate_hz} Hz is less than one frame"),
        ));
    }
    let prediction_delay_frames = match delay_frames(
        cx,
        "run.prediction_delay_frames",
        raw.run.prediction_delay_frames,
    )? {
        Some(d) => d,
        None => match &plant {
            PlantSpec::Jsbsim { stepping, .. } => usize::from(stepping.substeps() == 1),
            PlantSpec::Linear {
                input_delay_frames, ..
            } => *input_delay_frames,
        },
    };

    let prediction_model = match raw.run.prediction_model.as_deref() {
        Some(rel) => Some(cx.model("run.prediction_model", rel)?.1),
        None => default_prediction_model(cx, &plant, &controller, trim_speed)?,
    };

    let initial = raw
        .initial
        .iter()
        .map(|(k, v)| Ok((k.clone(), cx.quantity(&format!("initial.{k}"), v)?)))
        .collect::<Result<Vec<_>, ScenarioError>>()?;

    let disturbances = raw
        .disturbance
        .into_iter()
        .enumerate()
        .map(|(i, d)| check_disturbance(i, d, cx))
        .collect::<Result<Vec<_>, _>>()?;

    let noise = raw.noise.map(|n| check_noise(n, cx)).transpose()?;

    let transition = match raw.transition {
        None => None,
        Some(t) => {
            let from = cx.speed("transition.from", &t.from)?;
            let to = cx.speed("transition.to", &t.to)?;
            let start_s = cx.time("transition.start_s", t.start_s, false)?;
            let duration_s = match (t.duration_s, t.rate_per_s) {
                (Some(d), None) => cx.time("transition.duration_s", d, true)?,
                (None, Some(rate)) => {
                    let r = cx.speed("transition.rate_per_s", &rate)?.mps();
                    if r <= 0.0 {
                        return Err(
                            cx.field("transition.rate_per_s", format!("{rate} must be > 0"))
                        );
                    }
                    let d = (to.mps() - from.mps()).abs() / r;
                    // A zero-length change still needs a positive ramp time.
                    if d > 0.0 {
                        d
                    } else {
                        f64::MIN_POSITIVE
                    }
                }
                _ => {
                    return Err(cx.field(
                        "transition",
                        "give exactly one of duration_s and rate_per_s",
                    ))
                }
            };
            if (from.mps() - trim_speed.mps()).abs() > SPEED_MATCH_TOL_MPS {
                return Err(cx.inconsistent(format!("transition.from ({from}) is not trim.speed ({trim_speed}): the run starts trimmed at trim.speed")));
            }
            Some(Transition {
                from,
                to,
                start_s,
                duration_s,
            })
        }
    };

    let raw_limits = raw.limits.unwrap_or(RawLimits {
        max_attitude: None,
        max_speed: None,
        actuators: BTreeMap::new(),
    });
    let limits = DivergenceLimits {
        max_attitude_rad: positive_limit(
            cx,
            "limits.max_attitude",
            raw_limits
                .max_attitude
                .as_deref()
                .unwrap_or(DEFAULT_MAX_ATTITUDE),
            PhysUnit::Radians,
        )?,
        max_speed_mps: positive_limit(
            cx,
            "limits.max_speed",
            raw_limits.max_speed.as_deref().unwrap_or(DEFAULT_MAX_SPEED),
            PhysUnit::MetresPerSecond,
        )?,
    };
    let mut actuator_limits = vec![];
    for (name, bounds) in raw_limits.actuators {
        let field = format!("limits.actuators.{name}");
        let [lo, hi] = <[QuantityText; 2]>::try_from(bounds).map_err(|b| {
            cx.field(
                &field,
                format!("has {} elements; a limit is [lower, upper]", b.len()),
            )
        })?;
        let (l, h) = (cx.quantity(&field, &lo)?, cx.quantity(&field, &hi)?);
        if l.dimension != h.dimension {
            return Err(cx.field(field, format!("{lo:?} and {hi:?} measure different things")));
        }
        if l.value_si >= h.value_si {
            return Err(cx.field(field, format!("lower {lo:?} is not below upper {hi:?}")));
        }
        actuator_limits.push(ActuatorLimitText {
            name,
            lo: lo.0,
            hi: hi.0,
        });
    }

    let scenario = Scenario {
        name: raw.name,
        description: raw.description,
        path: cx.path.to_path_buf(),
        plant,
        trim_speed,
        controller,
        initial,
        rate_hz,
        duration_s,
        prediction_delay_frames,
        prediction_model,
        disturbances,
        noise,
        transition,
        limits,
        actuator_limits,
        files: cx.files.borrow().clone(),
        warnings: vec![],
    };
    check_consistency(&scenario, cx, &mut warnings)?;
    Ok(Scenario {
        warnings,
        ..scenario
    })
}

fn delay_frames(cx: &Ctx, field: &str, d: Option<usize>) -> Result<Option<usize>, ScenarioError> {
    match d {
        Some(d) if d > MAX_DELAY_FRAMES => {
            Err(cx.field(field, format!("{d} frames is more than {MAX_DELAY_FRAMES}")))
        }
        other => Ok(other),
    }
}

fn positive_limit(cx: &Ctx, field: &str, text: &str, unit: PhysUnit) -> Result<f64, ScenarioError> {
    let v = cx.quantity_in(field, text, unit)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(cx.field(field, format!("{text:?} must be > 0")))
    }
}

fn check_disturbance(i: usize, d: RawDisturbance, cx: &Ctx) -> Result<Disturbance, ScenarioError> {
    let at = |name: &str| format!("disturbance[{i}].{name}");
    let given = vec![
        ("at_s", d.at_s.is_some()),
        ("u", d.u.is_some()),
        ("w", d.w.is_some()),
        ("duration_s", d.duration_s.is_some()),
        ("input", d.input.is_some()),
        ("amplitude", d.amplitude.is_some()),
        ("start_s", d.start_s.is_some()),
        ("half_period_s", d.half_period_s.is_some()),
    ];
    let f = KindFields::new(cx, format!("disturbance[{i}]"), d.kind, given);
    Ok(match d.kind {
        DisturbanceKind::Gust => {
            f.allow(&["at_s", "u", "w", "duration_s"])?;
            if d.u.is_none() && d.w.is_none() {
                return Err(cx.field(format!("disturbance[{i}]"), "a gust needs u or w (or both)"));
            }
            let wind = |name: &str, v: &Option<QuantityText>| match v {
                Some(t) => cx.quantity_in(&at(name), t, PhysUnit::MetresPerSecond),
                None => Ok(0.0),
            };
            Disturbance::Gust {
                at_s: cx.time(&at("at_s"), f.need("at_s", d.at_s)?, false)?,
                duration_s: d
                    .duration_s
                    .map(|t| cx.time(&at("duration_s"), t, true))
                    .transpose()?,
                u_mps: wind("u", &d.u)?,
                w_mps: wind("w", &d.w)?,
            }
        }
        DisturbanceKind::Doublet => {
            f.allow(&["input", "amplitude", "start_s", "half_period_s"])?;
            Disturbance::Doublet {
                amplitude: cx.quantity(&at("amplitude"), &f.need("amplitude", d.amplitude)?)?,
                input: f.need("input", d.input)?,
                start_s: cx.time(&at("start_s"), f.need("start_s", d.start_s)?, false)?,
                half_period_s: cx.time(
                    &at("half_period_s"),
                    f.need("half_period_s", d.half_period_s)?,
                    true,
                )?,
            }
        }
    })
}

/// `[noise]`: the sensor model's overrides, each value in range.
fn check_noise(n: RawNoise, cx: &Ctx) -> Result<NoiseSpec, ScenarioError> {
    let base = n
        .model
        .map(|m| {
            m.parse::<SensorBase>()
                .map_err(|e| cx.field("noise.model", e.to_string()))
        })
        .transpose()?;
    let quantities = |key: &str, map: &BTreeMap<String, QuantityText>, non_negative: bool| {
        map.iter()
            .map(|(k, v)| {
                let field = format!("noise.{key}.{k}");
                let q = cx.quantity(&field, v)?;
                if non_negative && q.value_si < 0.0 {
                    return Err(cx.field(field, format!("{v} is negative")));
                }
                Ok((k.clone(), q))
            })
            .collect::<Result<Vec<_>, ScenarioError>>()
    };
    let latency_s = n
        .latency_s
        .iter()
        .map(|(k, &l)| {
            if (0.0..=MAX_LATENCY_S).contains(&l) {
                Ok((k.clone(), l))
            } else {
                Err(cx.field(
                    format!("noise.latency_s.{k}"),
                    format!("{l} s is outside [0, {MAX_LATENCY_S}] s"),
                ))
            }
        })
        .collect::<Result<Vec<_>, ScenarioError>>()?;
    Ok(NoiseSpec {
        base,
        seed: n.seed,
        std: quantities("std", &n.std, true)?,
        bias: quantities("bias", &n.bias, false)?,
        latency_s,
    })
}
