//! The case list of a sweep (rules in [`crate::sweep`], "The case list")
//! and each case's scenario: the base scenario's TOML with the case's
//! values set by path, read by the scenario loader.

use super::file::{AxisKind, SweepError, SweepFile};
use super::path;
use super::perturb::{self, PerturbError};
use super::record::{AxisRecord, PlanRecord, RESULTS_FORMAT};
use super::value::Distribution;
use crate::link::host::{AIRCRAFT_DIR, HOST_PACKAGE, HOST_SCRIPT};
use crate::link::PlantPerturbation;
use crate::pyenv::project_root;
use crate::sim::scenario::{ModelCache, PlantSpec, Scenario, ScenarioError};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::collections::HashSet;
use std::path::{Path, PathBuf};

type BoxedError = Box<dyn std::error::Error + Send + Sync>;

/// One case: its index and one value per axis, in the file's axis order.
#[derive(Debug, Clone, PartialEq)]
pub struct Case {
    pub index: u64,
    pub values: Vec<toml::Value>,
}

/// A case made flyable.
#[derive(Debug, Clone)]
pub struct CaseScenario {
    pub index: u64,
    /// The case's values by axis path ([`Plan::values_json`]).
    pub values: serde_json::Map<String, serde_json::Value>,
    pub scenario: Scenario,
    /// The scenario's text as flown (the base with the case's values set).
    pub text: String,
    pub perturbation: PlantPerturbation,
}

/// `--shard I/N`: the cases with `index % N == I`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: u64,
    pub count: u64,
}

impl Shard {
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    pub fn parse(text: &str) -> Result<Self, SweepError> {
        let bad = || SweepError::Shard(text.to_string());
        let (i, n) = text.split_once('/').ok_or_else(bad)?;
        let index: u64 = i.trim().parse().map_err(|_| bad())?;
        let count: u64 = n.trim().parse().map_err(|_| bad())?;
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }

    pub fn holds(&self, case: u64) -> bool {
        case % self.count == self.index
    }

    /// The results file of this shard, `shard-I-of-N.jsonl`.
    pub fn file_name(&self) -> String {
        format!("shard-{}-of-{}.jsonl", self.index, self.count)
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

/// A checked sweep with its base scenario.
#[derive(Debug)]
pub struct Plan {
    pub file: SweepFile,
    pub base: Scenario,
    base_toml: toml::Value,
    /// FNV-1a of the sweep file's and the base scenario's texts and of the
    /// files they refer to ([`Plan::referenced_contents`]): results carry it, so
    /// that a directory never mixes two sweeps.
    pub sweep_id: String,
    /// The models the cases' scenarios name, read once for them all.
    models: ModelCache,
}

/// FNV-1a, 64 bit (offset basis and prime of the FNV reference).
fn fnv1a64(parts: &[&str]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for part in parts {
        for b in part.bytes().chain(std::iter::once(0)) {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    h
}

/// The JSBSim host's Python sources: its script and the `plant` package
/// beside it, in name order. They make the JSBSim plant as much as the
/// aircraft's XML does (the servos, governor and sensors of a profile).
fn host_sources() -> Result<Vec<PathBuf>, String> {
    let script = project_root().join(HOST_SCRIPT);
    let package = script.with_file_name(HOST_PACKAGE);
    let mut sources: Vec<PathBuf> = std::fs::read_dir(&package)
        .map_err(|e| format!("JSBSim host sources {}: {e}", package.display()))?
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "py"))
        .collect();
    sources.sort();
    sources.insert(0, script);
    Ok(sources)
}

/// What a case's scenario name (and so its log's name) ends in: `-case`
/// and its index, six digits at least.
pub fn case_suffix(index: u64) -> String {
    format!("-case{index:06}")
}

impl Plan {
    /// Reads the base scenario and checks every axis's path on it.
    pub fn new(file: SweepFile) -> Result<Self, SweepError> {
        let sweep_path = file.path.clone();
        let field = |f: &str, problem: String| SweepError::Field {
            path: sweep_path.clone(),
            field: f.to_string(),
            problem,
        };
        let (base, text) = Scenario::load_with_text(&file.scenario)
            .map_err(|e| field("scenario", e.to_string()))?;
        let base_toml: toml::Value = toml::from_str(&text)
            .map_err(|e| field("scenario", format!("{}: {e}", file.scenario.display())))?;
        let mut plan = Plan {
            file,
            base,
            base_toml,
            sweep_id: String::new(),
            models: ModelCache::default(),
        };
        let contents = plan
            .referenced_contents()
            .map_err(|problem| field("scenario", problem))?;
        let mut parts: Vec<&str> = vec![&plan.file.text, &text];
        parts.extend(contents.iter().map(String::as_str));
        plan.sweep_id = format!("{:016x}", fnv1a64(&parts));
        for axis in &plan.file.axes {
            let axis_err = |source: BoxedError| SweepError::Axis {
                path: plan.file.path.clone(),
                axis: axis.path.clone(),
                source,
            };
            let example = axis.example();
            if perturb::is_perturbation(&axis.path) {
                if !matches!(plan.base.plant, PlantSpec::Jsbsim { .. }) {
                    return Err(axis_err(
                        "plant perturbations need a jsbsim plant (the base scenario's is linear)"
                            .into(),
                    ));
                }
                // Every value the axis can take, within the host's range.
                let extremes = match &axis.kind {
                    AxisKind::Grid(values) => Some(values.clone()),
                    AxisKind::Random(d) => d.extremes(),
                };
                let Some(extremes) = extremes else {
                    let (lo, hi) = perturb::range(&axis.path).expect("a perturbation has a range");
                    let field = axis.path["plant.".len()..].to_string();
                    return Err(axis_err(PerturbError::Unbounded { field, lo, hi }.into()));
                };
                let mut p = PlantPerturbation::NOMINAL;
                for v in extremes.iter().chain([&example]) {
                    perturb::set(&mut p, &axis.path, v).map_err(|e| axis_err(e.into()))?;
                }
            } else {
                let mut doc = plan.base_toml.clone();
                path::set(&mut doc, &axis.path, example).map_err(|e| axis_err(e.into()))?;
                plan.read_scenario(&doc).map_err(|e| {
                    // `plant.<name>` is a perturbation or the plant's own
                    // field: one the base plant lacks may be a misspelt
                    // perturbation.
                    let new_plant_field = axis.path.strip_prefix("plant.").is_some_and(|key| {
                        plan.base_toml
                            .get("plant")
                            .and_then(|plant| plant.get(key))
                            .is_none()
                    });
                    if new_plant_field {
                        let names: Vec<String> =
                            perturb::fields().map(|f| format!("`plant.{f}`")).collect();
                        axis_err(format!("{e} (the perturbations: {})", names.join(", ")).into())
                    } else {
                        axis_err(e)
                    }
                })?;
            }
        }
        if let Some((states, _)) = plan.base.controller_signals() {
            plan.file
                .criteria
                .check_states(states)
                .map_err(|(f, problem)| field(&format!("criteria.{f}"), problem))?;
        }
        Ok(plan)
    }

    pub fn total(&self) -> u64 {
        self.file.total_cases()
    }

    /// Case `index`'s values (rules in [`crate::sweep`]).
    pub fn case(&self, index: u64) -> Result<Case, SweepError> {
        let cell = index / self.file.cases;
        let draw = index % self.file.cases;
        let mut rng = ChaCha8Rng::seed_from_u64(self.file.seed);
        rng.set_stream(draw);
        // Mixed radix over the grid axes, the first slowest.
        let mut stride: u64 = self
            .file
            .axes
            .iter()
            .map(|a| match &a.kind {
                AxisKind::Grid(v) => v.len() as u64,
                AxisKind::Random(_) => 1,
            })
            .product();
        let mut values = Vec::with_capacity(self.file.axes.len());
        for axis in &self.file.axes {
            values.push(match &axis.kind {
                AxisKind::Grid(v) => {
                    stride /= v.len() as u64;
                    v[((cell / stride) % v.len() as u64) as usize].clone()
                }
                AxisKind::Random(d) => d.draw(&mut rng).map_err(|e| SweepError::Axis {
                    path: self.file.path.clone(),
                    axis: axis.path.clone(),
                    source: e.into(),
                })?,
            });
        }
        Ok(Case { index, values })
    }

    /// The case's values as a JSON object keyed by axis path.
    pub fn values_json(&self, case: &Case) -> serde_json::Map<String, serde_json::Value> {
        self.file
            .axes
            .iter()
            .zip(&case.values)
            .map(|(a, v)| {
                (
                    a.path.clone(),
                    serde_json::to_value(v).unwrap_or(serde_json::Value::Null),
                )
            })
            .collect()
    }

    /// The results directory's description of this sweep (`plan.json`).
    pub fn record(&self) -> PlanRecord {
        PlanRecord {
            format: RESULTS_FORMAT.to_string(),
            sweep_id: self.sweep_id.clone(),
            name: self.file.name.clone(),
            sweep_file: self.file.path.clone(),
            cases: self.total(),
            axes: self
                .file
                .axes
                .iter()
                .map(|a| AxisRecord {
                    path: a.path.clone(),
                    kind: match a.kind {
                        AxisKind::Grid(_) => "grid",
                        AxisKind::Random(_) => "random",
                    }
                    .to_string(),
                    unit: a.plot_unit().and_then(|s| s.unit.map(|u| u.to_string())),
                })
                .collect(),
            criteria: serde_json::to_value(&self.file.criteria).expect("criteria serialize"),
        }
    }

    /// The case's scenario and plant perturbation.
    pub fn materialize(&self, case: &Case) -> Result<CaseScenario, SweepError> {
        let case_err = |source: BoxedError| SweepError::Case {
            path: self.file.path.clone(),
            case: case.index,
            values: serde_json::Value::Object(self.values_json(case)).to_string(),
            source,
        };
        let mut doc = self.base_toml.clone();
        let mut perturbation = PlantPerturbation::NOMINAL;
        for (axis, v) in self.file.axes.iter().zip(&case.values) {
            if perturb::is_perturbation(&axis.path) {
                perturb::set(&mut perturbation, &axis.path, v).map_err(|e| case_err(e.into()))?;
            } else {
                path::set(&mut doc, &axis.path, v.clone()).map_err(|e| case_err(e.into()))?;
            }
        }
        path::set(
            &mut doc,
            "name",
            format!("{}{}", self.base.name, case_suffix(case.index)).into(),
        )
        .map_err(|e| case_err(e.into()))?;
        let text = toml::to_string(&doc).map_err(|e| case_err(e.into()))?;
        let scenario = self.read_scenario_text(&text).map_err(case_err)?;
        Ok(CaseScenario {
            index: case.index,
            values: self.values_json(case),
            scenario,
            text,
            perturbation,
        })
    }

    /// The texts of the files the results depend on besides the sweep
    /// file and the base scenario's text, each once, in a fixed order: the
    /// files the base scenario reads ([`Scenario::files`]); per grid or
    /// choice value that names a file (a model, gain or schedule file per
    /// cell) or an aircraft, that file and the files its cell's scenario
    /// reads (a schedule's point models); and on a JSBSim plant the host's
    /// Python sources ([`host_sources`]) and each aircraft's XML files (the
    /// model and its engines). Their contents,
    /// not their paths, go into the sweep's identity: a model edited
    /// between two runs into one directory makes another sweep, and one
    /// sweep has one identity wherever it is run from. A cell whose
    /// scenario does not read is left to its cases to report.
    fn referenced_contents(&self) -> Result<Vec<String>, String> {
        let dir = self.file.scenario.parent().unwrap_or(Path::new("."));
        let aircraft_dir = project_root().join(AIRCRAFT_DIR);
        let mut paths: Vec<PathBuf> = self.base.files.clone();
        let mut plants = vec![self.base.plant.clone()];
        for axis in self
            .file
            .axes
            .iter()
            .filter(|a| !perturb::is_perturbation(&a.path))
        {
            let values = match &axis.kind {
                AxisKind::Grid(values) => values.as_slice(),
                AxisKind::Random(Distribution::Choice(values)) => values.as_slice(),
                AxisKind::Random(_) => &[],
            };
            for value in values {
                let Some(v) = value.as_str() else { continue };
                let named = dir.join(v);
                let file = matches!(crate::input::find_regular_file(&named), Ok(Some(_)));
                if file {
                    paths.push(named);
                } else if !aircraft_dir.join(v).is_dir() {
                    continue;
                }
                let mut doc = self.base_toml.clone();
                let cell = path::set(&mut doc, &axis.path, value.clone())
                    .ok()
                    .and_then(|()| self.read_scenario(&doc).ok());
                if let Some(cell) = cell {
                    paths.extend(cell.files);
                    plants.push(cell.plant);
                }
            }
        }
        if plants.iter().any(|p| matches!(p, PlantSpec::Jsbsim { .. })) {
            paths.extend(host_sources()?);
        }
        let mut aircraft_seen = HashSet::new();
        for plant in &plants {
            let PlantSpec::Jsbsim { aircraft, .. } = plant else {
                continue;
            };
            if !aircraft_seen.insert(aircraft.clone()) {
                continue;
            }
            let model_dir = aircraft_dir.join(aircraft);
            for sub in [model_dir.clone(), model_dir.join("Engines")] {
                // No such directory: nothing to hash (the host names a
                // missing aircraft when it loads it).
                let entries = match std::fs::read_dir(&sub) {
                    Ok(entries) => entries,
                    Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
                    Err(e) => return Err(format!("aircraft files {}: {e}", sub.display())),
                };
                let mut xml: Vec<PathBuf> = entries
                    .flatten()
                    .map(|e| e.path())
                    .filter(|p| p.extension().is_some_and(|x| x == "xml"))
                    .collect();
                xml.sort();
                paths.extend(xml);
            }
        }
        let mut seen = HashSet::new();
        paths
            .into_iter()
            .filter(|p| seen.insert(p.clone()))
            .map(|p| crate::input::read_text_input(&p).map_err(|e| e.to_string()))
            .collect()
    }

    fn read_scenario(&self, doc: &toml::Value) -> Result<Scenario, BoxedError> {
        let text = toml::to_string(doc)?;
        self.read_scenario_text(&text)
    }

    /// The scenario of `text`, the base scenario's TOML with values set. A
    /// TOML error is told without its excerpt and position: those are of
    /// the re-written text, whose lines are not the base file's.
    fn read_scenario_text(&self, text: &str) -> Result<Scenario, BoxedError> {
        let path = &self.file.scenario;
        Scenario::parse_with_models(
            text,
            path,
            path.parent().unwrap_or(Path::new(".")),
            &self.models,
        )
        .map_err(|e| match e {
            ScenarioError::Toml { path, source } => format!(
                "scenario {}: {}",
                path.display(),
                source.message().trim_end()
            )
            .into(),
            other => other.into(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse_and_partition() {
        assert_eq!(Shard::parse("2/4").unwrap(), Shard { index: 2, count: 4 });
        for bad in ["4/4", "0/0", "1", "-1/3", "a/b"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
        let shards: Vec<Shard> = (0..3).map(|i| Shard { index: i, count: 3 }).collect();
        for case in 0..20 {
            assert_eq!(shards.iter().filter(|s| s.holds(case)).count(), 1);
        }
    }

    #[test]
    fn fnv_matches_the_reference_vectors() {
        // FNV-1a 64 of "a" is 0xaf63dc4c8601ec8c (FNV reference test
        // vectors); here each part is followed by a NUL, so "" alone is the
        // hash of one NUL byte: 0xaf63bd4c8601b7df.
        assert_eq!(fnv1a64(&[""]), 0xaf63_bd4c_8601_b7df);
        assert_ne!(fnv1a64(&["ab", "c"]), fnv1a64(&["a", "bc"]));
    }
}
