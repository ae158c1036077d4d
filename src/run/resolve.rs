//! Scenario → controller: the gains the scenario names, made at start-up
//! when it asks for a design, with the flown trim put in.
//!
//! - `design`: LQR1/LQR2 by [`design::paper_lqr`] (the paper's Q and R), DE
//!   by [`design::de_design`] with Table II's settings and the scenario's
//!   seed, on the scenario's model, its gain bound and region (when the
//!   scenario names none) the model's ([`crate::design::defaults`]);
//! - `gains`: a `heli-gains/1` file (its `states`/`inputs`, default the
//!   paper's five states and two inputs, are in SI units as every model
//!   the project writes: m/s, rad/s, rad);
//! - `paper`: Table III, on the paper's model;
//! - `schedule`: the schedule file's gains and trims as they are.
//!
//! A design depends on its method, model and settings alone: a process
//! makes each once and reuses it ([`designed`]), so that a sweep's cases
//! or a validation's trials on one design do not repeat a DE run each.
//!
//! Fixed gains regulate about the *flown* trim (the plant's own trim at the
//! scenario's speed: the host's trim on JSBSim, the model's on a linear
//! plant), not about the design model's, so a 10 mph design flown at 4 mph
//! contributes its gain only, as in the paper's perturbed-plant test.

use crate::control::Wedge;
use crate::design::defaults::de_defaults;
use crate::design::gains::{rows_of, DeRecord, GainsError, GainsFile};
use crate::design::integral::{self, integrated_state};
use crate::design::point::Timing;
use crate::design::{
    de_design, paper_lqr, robust_de_design, ControllerReport, DeDesign, DesignError, PaperLqr,
};
use crate::model::Signal;
use crate::shown::escaped;
use crate::sim::fields::{FieldError, FieldMap};
use crate::sim::integrator::{IntegratorError, Integrators};
use crate::sim::law::Controller;
use crate::sim::scenario::{ControllerSpec, DesignMethod, Scenario, PAPER_INPUTS, PAPER_STATES};
use crate::sim::schedule::GainPoint;
use crate::units::PhysUnit;
use nalgebra::{DMatrix, DVector};
use std::collections::{BTreeMap, HashMap};
use std::path::PathBuf;
use std::sync::{Arc, Mutex, OnceLock};
use thiserror::Error;

#[derive(Debug, Error)]
pub enum ResolveError {
    #[error("gains file {path}: {source}")]
    Gains { path: PathBuf, source: GainsError },
    #[error("gains file {path}: signal `{name}` has no known SI unit (known: u v w p q r phi theta psi a1 b1 delta_*, and int_u int_w for integral action)")]
    UnknownSignal { path: PathBuf, name: String },
    #[error("gains file {path}: k is {rows}×{cols} but names {inputs} inputs and {states} states")]
    GainShape {
        path: PathBuf,
        rows: usize,
        cols: usize,
        inputs: usize,
        states: usize,
    },
    #[error("{method} design on {model}: {source}")]
    Design {
        method: &'static str,
        model: String,
        // Boxed: a design error is large, and every run's error carries this one.
        source: Box<DesignError>,
    },
    #[error("integral action of the {method} design on {model}: {source}")]
    Integral {
        method: &'static str,
        model: String,
        // Boxed as `Design` is: it can carry a design-point error.
        source: Box<integral::IntegralError>,
    },
    #[error("controller signals against the plant: {0}")]
    Field(#[from] FieldError),
    #[error("controller states: {0}")]
    Integrator(#[from] IntegratorError),
    #[error("`initial.{name}`: {problem}")]
    InitialOffset { name: String, problem: String },
}

/// The plant's trim as field values: where fixed gains regulate to.
#[derive(Debug, Clone, Copy)]
pub struct FlownTrim<'a> {
    pub state_fields: &'a [String],
    pub command_fields: &'a [String],
    pub state: &'a [f64],
    pub commands: &'a [f64],
}

/// A controller ready for [`crate::sim::law::LawSpec`].
#[derive(Debug, Clone)]
pub struct ResolvedController {
    pub states: Vec<Signal>,
    pub inputs: Vec<Signal>,
    pub controller: Controller,
    /// The gains file / gain schedule JSON (`heli.controller`).
    pub json: String,
    /// One line for people: what the gains are and where they came from.
    pub label: String,
    /// The design's assessment on its model (design kinds only).
    pub report: Option<ControllerReport>,
}

/// A start-up design's gains, assessment and DE settings.
type Designed = (DMatrix<f64>, ControllerReport, Option<DeDesign>);

/// The design `key` names (its method, settings and model), made by
/// `design` the first time this process asks for it. Concurrent callers of
/// one key wait for the first; a failed design is not kept.
fn designed<E>(key: String, design: impl FnOnce() -> Result<Designed, E>) -> Result<Designed, E> {
    type Slot = Arc<Mutex<Option<Designed>>>;
    static MEMO: OnceLock<Mutex<HashMap<String, Slot>>> = OnceLock::new();
    let slot = MEMO
        .get_or_init(Default::default)
        .lock()
        .unwrap_or_else(|p| p.into_inner())
        .entry(key)
        .or_default()
        .clone();
    let mut held = slot.lock().unwrap_or_else(|p| p.into_inner());
    if let Some(d) = held.as_ref() {
        return Ok(d.clone());
    }
    let d = design()?;
    *held = Some(d.clone());
    Ok(d)
}

/// Unit of a signal in a gains file (SI, see the module doc; an
/// integrator `int_u` of a speed is in metres).
fn si_unit(name: &str) -> Option<PhysUnit> {
    match name {
        n if integrated_state(n).and_then(si_unit) == Some(PhysUnit::MetresPerSecond) => {
            Some(integral::UNIT)
        }
        "u" | "v" | "w" => Some(PhysUnit::MetresPerSecond),
        "p" | "q" | "r" => Some(PhysUnit::RadiansPerSecond),
        "phi" | "theta" | "psi" | "a1" | "b1" => Some(PhysUnit::Radians),
        n if n.starts_with("delta_") => Some(PhysUnit::Radians),
        _ => None,
    }
}

/// The scenario's initial offsets in the units of the controller's states,
/// as the log header records them. An offset on a name that is not one of
/// the controller's states, or of another dimension, is an error, as the
/// scenario check makes it for controllers whose states it knows.
pub fn initial_offsets(
    s: &Scenario,
    states: &[Signal],
) -> Result<BTreeMap<String, f64>, ResolveError> {
    s.initial
        .iter()
        .map(|(name, q)| {
            let bad = |problem: String| ResolveError::InitialOffset {
                name: name.clone(),
                problem,
            };
            let state = states.iter().find(|st| &st.name == name).ok_or_else(|| {
                let known: Vec<&str> = states.iter().map(|st| st.name.as_str()).collect();
                bad(format!(
                    "no controller state `{name}` (known: {})",
                    known.join(", ")
                ))
            })?;
            let value = q.in_unit(state.unit).ok_or_else(|| {
                bad(format!(
                    "`{name}` is in {} ({}), the offset measures {}",
                    state.unit,
                    state.unit.dimension(),
                    q.dimension
                ))
            })?;
            Ok((name.clone(), value))
        })
        .collect()
}

fn method_name(m: DesignMethod) -> &'static str {
    match m {
        DesignMethod::Lqr1 => "LQR1",
        DesignMethod::Lqr2 => "LQR2",
        DesignMethod::De => "DE",
    }
}

/// Resolves the scenario's controller against the flown trim.
pub fn resolve_controller(
    s: &Scenario,
    flown: &FlownTrim<'_>,
) -> Result<ResolvedController, ResolveError> {
    // Fixed gains `k` on `states`/`inputs`, about the flown trim.
    let fixed = |states: Vec<Signal>,
                 inputs: Vec<Signal>,
                 k: DMatrix<f64>,
                 json: String,
                 label: String,
                 report: Option<ControllerReport>| {
        // Integrators (integral action) are the law's own states, at 0 in
        // the trim; the others are the plant's.
        let integrators = Integrators::new(&states)?;
        let x = FieldMap::new("state", integrators.plant_states(), flown.state_fields)?;
        let u = FieldMap::new("input", &inputs, flown.command_fields)?;
        let point = GainPoint {
            k,
            x_trim: integrators.trim(&x.to_model(flown.state)),
            u_trim: DVector::from_vec(u.to_model(flown.commands)),
        };
        Ok(ResolvedController {
            states,
            inputs,
            controller: Controller::Fixed(point),
            json,
            label,
            report,
        })
    };
    match &s.controller {
        ControllerSpec::Schedule { file, schedule } => Ok(ResolvedController {
            states: schedule.states().to_vec(),
            inputs: schedule.inputs().to_vec(),
            controller: Controller::Schedule(schedule.clone()),
            json: schedule.to_json_string(),
            label: format!(
                "gain schedule {} ({} points) from {}",
                escaped(schedule.name()),
                schedule.points().len(),
                escaped(&file.display().to_string())
            ),
            report: None,
        }),
        ControllerSpec::Paper(p) => {
            // The loader allows paper gains only on a linear plant with the
            // paper's signals; the model's signals carry the units.
            let (states, inputs) = match s.controller_signals() {
                Some((st, inp)) => (st.to_vec(), inp.to_vec()),
                None => (signals(&PAPER_STATES), signals(&PAPER_INPUTS)),
            };
            let k = p.k();
            let name = format!("{p:?}").to_uppercase();
            let json = to_json(&GainsFile::new(&name, rows_of(&k), &states, &inputs));
            let label = format!("the paper's printed {name} gains (Table III)");
            fixed(states, inputs, k, json, label, None)
        }
        ControllerSpec::Gains { file } => {
            let gains_err = |source| ResolveError::Gains {
                path: file.clone(),
                source,
            };
            let g = GainsFile::load(file).map_err(gains_err)?;
            let k = g.gain().map_err(gains_err)?;
            let to_signals = |names: Vec<String>| {
                names
                    .into_iter()
                    .map(|name| match si_unit(&name) {
                        Some(unit) => Ok(Signal { name, unit }),
                        None => Err(ResolveError::UnknownSignal {
                            path: file.clone(),
                            name,
                        }),
                    })
                    .collect::<Result<Vec<_>, _>>()
            };
            let states = to_signals(g.state_names())?;
            let inputs = to_signals(g.input_names())?;
            if k.shape() != (inputs.len(), states.len()) {
                return Err(ResolveError::GainShape {
                    path: file.clone(),
                    rows: k.nrows(),
                    cols: k.ncols(),
                    inputs: inputs.len(),
                    states: states.len(),
                });
            }
            let json = to_json(&g);
            let label = format!(
                "gains {} from {}",
                escaped(&g.name),
                escaped(&file.display().to_string())
            );
            fixed(states, inputs, k, json, label, None)
        }
        ControllerSpec::Design {
            method,
            model_path,
            model,
            seed,
            bound,
            omega_max_radps,
            timing,
            integral: integral_action,
            max_noise_rate_radps,
        } => {
            let name = method_name(*method);
            let err = |source| ResolveError::Design {
                method: name,
                model: model_path.display().to_string(),
                source: Box::new(source),
            };
            // The design's own model carries the law's integrators, which
            // the law binds by name (`sim::integrator`).
            let augmented = integral::augment(model, integral_action).map_err(|source| {
                ResolveError::Integral {
                    method: name,
                    model: model_path.display().to_string(),
                    source: Box::new(source),
                }
            })?;
            let model = &augmented;
            let key = format!(
                "{name} {seed:?} {bound:?} {omega_max_radps:?} {timing:?} {max_noise_rate_radps:?} {}",
                model.to_json_string()
            );
            let (k, report, de) = designed(key, || match method {
                DesignMethod::Lqr1 | DesignMethod::Lqr2 => {
                    let which = if *method == DesignMethod::Lqr1 {
                        PaperLqr::Lqr1
                    } else {
                        PaperLqr::Lqr2
                    };
                    let k = paper_lqr(model, which)?;
                    let settings = DeDesign::default();
                    let report = crate::design::analyze(model, name, &k, settings.wedge)?;
                    Ok((k, report, None))
                }
                DesignMethod::De => {
                    let defaults = DeDesign::default();
                    // Bound and region per model when not given (`design::defaults`).
                    let per_model = de_defaults(model, *timing);
                    let settings = DeDesign {
                        // The loader requires a seed for DE.
                        seed: seed.unwrap_or(defaults.seed),
                        bound: bound.unwrap_or(per_model.bound),
                        wedge: Wedge {
                            omega_max_radps: omega_max_radps.unwrap_or(per_model.omega_max_radps),
                            ..defaults.wedge
                        },
                        max_noise_rate_radps: max_noise_rate_radps.unwrap_or(f64::INFINITY),
                        ..defaults
                    };
                    let out = match timing {
                        Timing::Continuous => de_design(model, &settings, &mut ())?,
                        Timing::Discrete { .. } => robust_de_design(
                            std::slice::from_ref(model),
                            *timing,
                            &settings,
                            name,
                            &mut (),
                        )?,
                    };
                    Ok((out.k, out.report, Some(settings)))
                }
            })
            .map_err(err)?;
            let mut file = GainsFile::of_report(&report, model, model_path);
            if let Some(settings) = &de {
                let strategy = serde_json::to_value(settings.strategy)
                    .ok()
                    .and_then(|v| v.as_str().map(String::from))
                    .unwrap_or_default();
                file = file.with_de(DeRecord::of(&strategy, settings));
            }
            let json = to_json(&file);
            let label = format!(
                "{name} designed on {} at start-up (r_c {:.4}{})",
                escaped(&model.name),
                report.rc,
                de.map_or(String::new(), |d| format!(
                    ", seed {}, gains in ±{}",
                    d.seed, d.bound
                ))
            );
            // A discrete design on a servo model feeds back its design
            // states only, the first columns of the model's state.
            fixed(
                model.states[..k.ncols()].to_vec(),
                model.inputs.clone(),
                k,
                json,
                label,
                Some(report),
            )
        }
    }
}

fn signals(names: &[&str]) -> Vec<Signal> {
    names
        .iter()
        .map(|n| Signal {
            name: n.to_string(),
            unit: si_unit(n).unwrap_or(PhysUnit::One),
        })
        .collect()
}

fn to_json(file: &GainsFile) -> String {
    serde_json::to_string_pretty(file).expect("a gains file always serializes")
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn scenario(controller: &str) -> Scenario {
        let text = format!(
            "name = \"t\"\n[plant]\nkind = \"jsbsim\"\naircraft = \"xcell60\"\n[trim]\nspeed = \"4 mph\"\n\
             [controller]\n{controller}\n[run]\nrate_hz = 1000\nduration_s = 1\n"
        );
        let dir = Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/aircraft/xcell60/linear"
        ));
        Scenario::parse(&text, Path::new("t.toml"), dir).unwrap()
    }

    fn fields(names: &[&str]) -> Vec<String> {
        names.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn a_design_regulates_about_the_flown_trim_with_the_paper_weights() {
        let s = scenario("kind = \"design\"\nmethod = \"LQR1\"\nmodel = \"jsbsim-10mph.json\"");
        let state_fields = fields(&["u_mps", "v_mps", "w_mps", "q_radps", "theta_rad", "a1_rad"]);
        let command_fields = fields(&["delta_coll_rad", "delta_lon_rad", "delta_ped_rad"]);
        let state = [1.5, 0.1, -0.2, 0.0, 0.03, -0.004];
        let commands = [0.07, -0.01, -0.1];
        let r = resolve_controller(
            &s,
            &FlownTrim {
                state_fields: &state_fields,
                command_fields: &command_fields,
                state: &state,
                commands: &commands,
            },
        )
        .unwrap();
        let Controller::Fixed(g) = &r.controller else {
            panic!("fixed gains expected")
        };
        assert_eq!(g.x_trim.as_slice(), &[1.5, -0.2, 0.0, 0.03, -0.004]);
        assert_eq!(g.u_trim.as_slice(), &[0.07, -0.01]);
        let ControllerSpec::Design { model, .. } = &s.controller else {
            unreachable!()
        };
        assert_eq!(g.k, paper_lqr(model, PaperLqr::Lqr1).unwrap());
        let file: GainsFile = serde_json::from_str(&r.json).unwrap();
        assert_eq!(file.name, "LQR1");
        assert!(r.report.unwrap().in_region);
    }

    #[test]
    fn paper_gains_on_a_linear_plant_regulate_about_its_trim() {
        let text = "name = \"t\"\n[plant]\nkind = \"linear\"\nmodel = \"paper-10mph.json\"\n\
                    [trim]\nspeed = \"10 mph\"\n[controller]\nkind = \"paper\"\nname = \"DEFC\"\n\
                    [run]\nrate_hz = 1000\nduration_s = 1\n";
        let dir = Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/aircraft/xcell60/linear"
        ));
        let s = Scenario::parse(text, Path::new("t.toml"), dir).unwrap();
        let crate::sim::scenario::PlantSpec::Linear { model, .. } = &s.plant else {
            unreachable!()
        };
        let plant = crate::sim::runner::LinearPlantSim::new(model, s.dt_s(), 0).unwrap();
        use crate::sim::runner::Plant;
        let r = resolve_controller(
            &s,
            &FlownTrim {
                state_fields: plant.state_fields(),
                command_fields: plant.command_fields(),
                state: plant.trim_state(),
                commands: plant.trim_commands(),
            },
        )
        .unwrap();
        // The paper's model has no trim: the deviation is the state.
        assert_eq!(
            r.controller,
            Controller::Fixed(GainPoint {
                k: crate::sim::scenario::PaperGains::Defc.k(),
                x_trim: DVector::zeros(5),
                u_trim: DVector::zeros(2),
            })
        );
        assert_eq!(r.label, "the paper's printed DEFC gains (Table III)");
    }

    #[test]
    fn a_de_design_takes_the_scenario_seed_and_bound() {
        let s = scenario(
            "kind = \"design\"\nmethod = \"DE\"\nmodel = \"jsbsim-10mph.json\"\nseed = 3\nbound = 2.0",
        );
        let state_fields = fields(&["u_mps", "w_mps", "q_radps", "theta_rad", "a1_rad"]);
        let command_fields = fields(&["delta_coll_rad", "delta_lon_rad"]);
        let r = resolve_controller(
            &s,
            &FlownTrim {
                state_fields: &state_fields,
                command_fields: &command_fields,
                state: &[0.0; 5],
                commands: &[0.0; 2],
            },
        )
        .unwrap();
        let file: GainsFile = serde_json::from_str(&r.json).unwrap();
        assert_eq!(file.seed, Some(3));
        assert_eq!(file.de.unwrap().bound, 2.0);
        assert!(file.k.iter().flatten().all(|k| k.abs() <= 2.0));
    }
}
