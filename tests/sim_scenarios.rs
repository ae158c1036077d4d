//! Every shipped scenario in `scripts/scenarios/` loads: the linear ones as
//! they are, the JSBSim ones in a copy of the tree where the files `heli trim`
//! and `heli schedule` will produce are stood in for by the paper model.

use heli::sim::scenario::{ControllerSpec, DesignMethod, PlantSpec, Scenario, ScenarioError};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn shipped() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(root().join("scripts/scenarios"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    v.sort();
    v
}

/// A copy of `scripts/scenarios/` with `aircraft/xcell60/linear/jsbsim-10mph.json`
/// and `aircraft/xcell60/schedule.json` stood in for.
fn stand_in_tree() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let scen = dir.path().join("scripts/scenarios");
    let lin = dir.path().join("aircraft/xcell60/linear");
    std::fs::create_dir_all(&scen).unwrap();
    std::fs::create_dir_all(&lin).unwrap();
    for p in shipped() {
        std::fs::copy(&p, scen.join(p.file_name().unwrap())).unwrap();
    }
    // Shipped gains files, as they are (`kind = "gains"` scenarios).
    let gains = dir.path().join("aircraft/xcell60/gains");
    std::fs::create_dir_all(&gains).unwrap();
    for g in std::fs::read_dir(root().join("aircraft/xcell60/gains")).unwrap() {
        let g = g.unwrap().path();
        std::fs::copy(&g, gains.join(g.file_name().unwrap())).unwrap();
    }
    let paper = root().join("aircraft/xcell60/linear/paper-10mph.json");
    std::fs::copy(&paper, lin.join("paper-10mph.json")).unwrap();
    std::fs::copy(&paper, lin.join("jsbsim-10mph.json")).unwrap();
    let model = heli::model::LinearModel::load(&paper).unwrap();
    let point = |mph: f64| {
        serde_json::json!({
            "operating_point": {"speed": mph, "unit": "mph"},
            "k": heli::design::paper::DEFC_K,
            "trim": {"x": [mph * 0.44704, 0, 0, 0, 0], "u": [0, 0]},
            "r_c": 1.0, "poles": [], "model": "linear/jsbsim-10mph.json"
        })
    };
    let schedule = serde_json::json!({
        "format": "heli-gain-schedule/1", "name": "stand-in",
        "states": model.states, "inputs": model.inputs,
        "points": [point(4.0), point(10.0), point(16.0)]
    });
    std::fs::write(
        dir.path().join("aircraft/xcell60/schedule.json"),
        schedule.to_string(),
    )
    .unwrap();
    dir
}

#[test]
fn every_shipped_scenario_loads_with_its_inputs_present() {
    let tree = stand_in_tree();
    let mut names = vec![];
    for p in shipped() {
        let copy = tree
            .path()
            .join("scripts/scenarios")
            .join(p.file_name().unwrap());
        let s = Scenario::load(&copy).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        assert_eq!(
            s.name,
            p.file_stem().unwrap().to_str().unwrap(),
            "name = file stem"
        );
        assert!(!s.description.is_empty(), "{}", s.name);
        assert!(s.warnings.is_empty(), "{}: {:?}", s.name, s.warnings);
        names.push(s.name);
    }
    assert!(names.len() >= 15, "{names:?}");
}

#[test]
fn the_jsbsim_study_covers_every_method_and_speed() {
    let tree = stand_in_tree();
    let dir = tree.path().join("scripts/scenarios");
    for method in ["de", "lqr1", "lqr2"] {
        for mph in [4.0, 10.0, 16.0] {
            let s = Scenario::load(dir.join(format!("jsbsim-{method}-{mph}mph.toml"))).unwrap();
            assert!(
                matches!(s.plant, PlantSpec::Jsbsim { ref aircraft, profile, .. }
                if aircraft == "xcell60" && profile == heli::link::Profile::Ideal)
            );
            assert_eq!(s.trim_speed.value, mph);
            let ControllerSpec::Design {
                method: m,
                ref model_path,
                ..
            } = s.controller
            else {
                panic!("{}", s.name)
            };
            let expect = match method {
                "de" => DesignMethod::De,
                "lqr1" => DesignMethod::Lqr1,
                _ => DesignMethod::Lqr2,
            };
            assert_eq!(m, expect);
            assert!(model_path.ends_with("aircraft/xcell60/linear/jsbsim-10mph.json"));
            // Table IV offsets, JSBSim's one-frame control lag predicted.
            assert_eq!(s.initial.len(), 2);
            assert_eq!(s.prediction_delay_frames, 1);
        }
    }
}

#[test]
fn missing_inputs_are_reported_with_their_resolved_path() {
    // A tree without the JSBSim linearization (as before `heli trim`).
    let tree = stand_in_tree();
    let model = tree
        .path()
        .join("aircraft/xcell60/linear/jsbsim-10mph.json");
    std::fs::remove_file(&model).unwrap();
    let result = Scenario::load(tree.path().join("scripts/scenarios/jsbsim-de-10mph.toml"));
    match result {
        Err(ScenarioError::MissingFile { field, file, .. }) => {
            assert_eq!(field, "controller.model");
            assert!(!file.exists(), "{} exists", file.display());
            assert!(
                file.ends_with(Path::new("aircraft/xcell60/linear/jsbsim-10mph.json")),
                "{}",
                file.display()
            );
        }
        other => panic!("expected a missing-file error, got {other:?}"),
    }
}
