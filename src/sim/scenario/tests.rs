//! The loader's tests: a valid scenario, every bad field named, the
//! prediction model's default, the consistency rules, fuzzing.

use super::*;
use proptest::prelude::*;

pub(crate) const VALID: &str = r#"
name = "t"
description = "test"
[plant]
kind = "linear"
model = "paper-10mph.json"
[trim]
speed = "10 mph"
[controller]
kind = "paper"
name = "DEFC"
[initial]
u = "5 mph"
w = "5 mph"
[run]
rate_hz = 1000
duration_s = 2
[[disturbance]]
kind = "gust"
at_s = 1.0
u = "1 m/s"
[[disturbance]]
kind = "doublet"
input = "delta_lon"
amplitude = "1 deg"
start_s = 0.5
half_period_s = 0.1
[noise]
seed = 3
std = { q = "0.01 rad/s" }
[limits]
max_attitude = "45 deg"
actuators = { delta_lon = ["-8 deg", "8 deg"] }
"#;

/// A directory holding the paper model, for scenarios to point at.
fn model_dir() -> tempfile::TempDir {
    make_model_dir()
}

/// One shared model directory for the fuzz cases.
fn shared_model_dir() -> &'static Path {
    static DIR: std::sync::OnceLock<tempfile::TempDir> = std::sync::OnceLock::new();
    DIR.get_or_init(make_model_dir).path()
}

fn make_model_dir() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/aircraft/xcell60/linear/paper-10mph.json"
        ),
        dir.path().join("paper-10mph.json"),
    )
    .unwrap();
    dir
}

fn load(text: &str, dir: &Path) -> Result<Scenario, ScenarioError> {
    Scenario::parse(text, Path::new("test.toml"), dir)
}

fn err(text: &str, dir: &Path) -> String {
    load(text, dir).unwrap_err().to_string()
}

#[test]
fn loads_a_valid_scenario() {
    let dir = model_dir();
    let s = load(VALID, dir.path()).unwrap();
    assert_eq!(s.frames(), 2000);
    assert_eq!(s.initial.len(), 2);
    assert!((s.initial[0].1.value_si - 2.2352).abs() < 1e-12);
    assert_eq!(s.disturbances.len(), 2);
    assert!((s.limits.max_attitude_rad - 45f64.to_radians()).abs() < 1e-12);
    assert_eq!(s.prediction_delay_frames, 0);
    assert!(s.warnings.is_empty());
}

#[test]
fn a_model_cache_reads_each_model_once() {
    let dir = model_dir();
    let cache = ModelCache::default();
    let parse =
        || Scenario::parse_with_models(VALID, Path::new("test.toml"), dir.path(), &cache).unwrap();
    let first = parse();
    assert_eq!(first, load(VALID, dir.path()).unwrap());
    // Gone from disk, the model is still the one first read, and still a
    // file the scenario refers to.
    std::fs::remove_file(dir.path().join("paper-10mph.json")).unwrap();
    assert_eq!(parse(), first);
    assert!(load(VALID, dir.path()).is_err());
}

#[test]
#[rustfmt::skip]
fn every_bad_field_is_named() {
    let dir = model_dir();
    let d = dir.path();
    let cases: &[(&str, &str, &str)] = &[
        ("name = \"t\"", "name = \"t\"\nbogus = 1", "bogus"),
        ("speed = \"10 mph\"", "speed = \"10\"", "trim.speed"),
        ("speed = \"10 mph\"", "speed = \"10 mps\"", "ambiguous"),
        ("u = \"5 mph\"", "u = \"5\"", "initial.u"),
        ("u = \"5 mph\"", "u = \"5 deg\"", "initial.u"),
        ("u = \"5 mph\"", "v = \"5 mph\"", "no signal `v`"),
        ("q = \"0.01 rad/s\"", "q = \"0.01 m/s\"", "noise.std.q"),
        ("q = \"0.01 rad/s\"", "q = \"-0.01 rad/s\"", "negative"),
        ("duration_s = 2", "duration_s = -2", "run.duration_s"),
        ("duration_s = 2", "duration_s = 0", "run.duration_s"),
        ("duration_s = 2", "duration_s = 1e12", "frames"),
        ("rate_hz = 1000", "rate_hz = 0", "run.rate_hz"),
        ("name = \"DEFC\"", "name = \"DEFC\"\nseed = 3", "controller.seed"),
        ("name = \"DEFC\"", "", "controller.name"),
        ("at_s = 1.0", "at_s = 1.0\ninput = \"delta_lon\"", "disturbance[0].input"),
        ("start_s = 0.5", "", "disturbance[1].start_s"),
        ("model = \"paper-10mph.json\"", "aircraft = \"xcell60\"", "plant.aircraft"),
        ("duration_s = 2", "duration_s = 2\nprediction_delay_frames = 99999999999", "prediction_delay_frames"),
        ("duration_s = 2", "duration_s = 2\nprediction_model = \"nope.json\"", "run.prediction_model"),
        ("model = \"paper-10mph.json\"", "model = \"paper-10mph.json\"\ninput_delay_frames = -1", "input_delay_frames"),
        ("kind = \"linear\"", "kind = \"xplane\"", "xplane"),
        ("kind = \"paper\"", "kind = \"magic\"", "magic"),
        ("name = \"DEFC\"", "name = \"LQR3\"", "LQR3"),
        ("model = \"paper-10mph.json\"", "model = \"nope.json\"", "nope.json"),
        ("half_period_s = 0.1", "half_period_s = 0", "half_period_s"),
        ("input = \"delta_lon\"", "input = \"delta_ped\"", "delta_ped"),
        ("amplitude = \"1 deg\"", "amplitude = \"1 m/s\"", "amplitude"),
        ("at_s = 1.0", "at_s = -1.0", "at_s"),
        ("u = \"1 m/s\"\n[[dist", "v = \"1 m/s\"\n[[dist", "unknown field `v`"),
        ("[\"-8 deg\", \"8 deg\"]", "[\"8 deg\", \"-8 deg\"]", "not below"),
        ("max_attitude = \"45 deg\"", "max_attitude = \"45 m/s\"", "max_attitude"),
        ("speed = \"10 mph\"", "speed = \"4 mph\"", "inconsistent"),
    ];
    for (from, to, expect) in cases {
        assert!(VALID.contains(from), "case {from:?} does not apply");
        let msg = err(&VALID.replacen(from, to, 1), d);
        assert!(msg.contains(expect), "{from:?} → {to:?}: {msg}");
    }
    // A table given as a value: what was expected, in the file's words.
    let text = format!("trim = 3\n{}", VALID.replacen("[trim]\nspeed = \"10 mph\"", "", 1));
    let msg = err(&text, d);
    assert!(msg.contains("expected a `[trim]` table"), "{msg}");
}

#[test]
fn the_prediction_model_is_named_or_the_plant_or_design_or_nearest_schedule_point() {
    let dir = model_dir();
    let d = dir.path();
    let name = |s: &Scenario| s.prediction_model.as_ref().map(|m| m.name.clone());
    // A linear plant predicts with its own model...
    assert_eq!(
        name(&load(VALID, d).unwrap()).as_deref(),
        Some("paper-10mph")
    );
    // ...unless the scenario names another.
    let text = std::fs::read_to_string(d.join("paper-10mph.json"))
        .unwrap()
        .replace("\"paper-10mph\"", "\"other\"");
    std::fs::write(d.join("other.json"), text).unwrap();
    let named = VALID.replace(
        "duration_s = 2",
        "duration_s = 2\nprediction_model = \"other.json\"",
    );
    assert_eq!(name(&load(&named, d).unwrap()).as_deref(), Some("other"));
    // A schedule on JSBSim: the point nearest the trim speed.
    let schedule = |speed: &str| {
        format!(
            "name = \"s\"\n[plant]\nkind = \"jsbsim\"\naircraft = \"xcell60\"\n\
             [trim]\nspeed = \"{speed}\"\n[controller]\nkind = \"schedule\"\n\
             file = \"{}/aircraft/xcell60/schedule.json\"\n[run]\nrate_hz = 1000\nduration_s = 1\n",
            env!("CARGO_MANIFEST_DIR")
        )
    };
    for (speed, model) in [
        ("4 mph", "jsbsim-4mph"),
        ("6 mph", "jsbsim-4mph"),
        ("12 mph", "jsbsim-10mph"),
        ("30 mph", "jsbsim-16mph"),
    ] {
        let s = load(&schedule(speed), d).unwrap_or_else(|e| panic!("{speed}: {e}"));
        assert_eq!(name(&s).as_deref(), Some(model), "trim at {speed}");
    }
}

#[test]
fn inconsistent_combinations_are_refused_or_warned() {
    let dir = model_dir();
    let d = dir.path();
    let jsbsim = VALID.replace(
        "kind = \"linear\"\nmodel = \"paper-10mph.json\"",
        "kind = \"jsbsim\"\naircraft = \"xcell60\"",
    );
    assert!(
        err(&jsbsim, d).contains("paper's printed"),
        "{}",
        err(&jsbsim, d)
    );
    let transition = format!(
        "{VALID}\n[transition]\nfrom = \"10 mph\"\nto = \"16 mph\"\nstart_s = 1\nduration_s = 5\n"
    );
    assert!(err(&transition, d).contains("schedule"));
    let design_lqr_seed = VALID.replace(
        "kind = \"paper\"\nname = \"DEFC\"",
        "kind = \"design\"\nmethod = \"LQR1\"\nmodel = \"paper-10mph.json\"\nseed = 1",
    );
    assert!(err(&design_lqr_seed, d).contains("only DE"));
    let design_de = design_lqr_seed.replace("LQR1", "DE");
    let s = load(&design_de, d).unwrap();
    assert!(matches!(
        s.controller,
        ControllerSpec::Design {
            method: DesignMethod::De,
            seed: Some(1),
            ..
        }
    ));
    // DE's pole-speed limit and discrete design; not for LQR, and a delay
    // needs a rate.
    let discrete_de = design_de.replace(
        "seed = 1",
        "seed = 1\nomega_max_radps = 30.0\nrate_hz = 100",
    );
    let s = load(&discrete_de, d).unwrap();
    assert!(matches!(
        s.controller,
        ControllerSpec::Design {
            omega_max_radps: Some(w),
            timing: crate::design::point::Timing::Discrete {
                rate_hz,
                delay_frames: crate::design::point::DEFAULT_DELAY_FRAMES,
            },
            ..
        } if w == 30.0 && rate_hz == 100.0
    ));
    let lqr_rate = design_lqr_seed.replace("seed = 1", "rate_hz = 100");
    assert!(
        err(&lqr_rate, d).contains("controller.rate_hz"),
        "{}",
        err(&lqr_rate, d)
    );
    let delay_only = design_de.replace("seed = 1", "seed = 1\ndelay_frames = 2");
    assert!(err(&delay_only, d).contains("needs controller.rate_hz"));
    let bad_omega = design_de.replace("seed = 1", "seed = 1\nomega_max_radps = -3");
    assert!(err(&bad_omega, d).contains("-3"));
    // Integral action is parsed and checked against the model; the noise
    // bound needs a rate.
    let integral_de = design_de.replace("seed = 1", "seed = 1\nintegral = \"u\"");
    let s = load(&integral_de, d).unwrap();
    assert!(matches!(
        &s.controller,
        ControllerSpec::Design { integral, .. } if integral.label() == "u"
    ));
    let bad_integral = design_de.replace("seed = 1", "seed = 1\nintegral = \"q\"");
    assert!(
        err(&bad_integral, d).contains("controller.integral"),
        "{}",
        err(&bad_integral, d)
    );
    let noise_continuous = design_de.replace("seed = 1", "seed = 1\nmax_noise_rate_radps = 0.13");
    assert!(err(&noise_continuous, d).contains("needs controller.rate_hz"));
    let noise_discrete = design_de.replace(
        "seed = 1",
        "seed = 1\nrate_hz = 100\nmax_noise_rate_radps = 0.13",
    );
    assert!(matches!(
        load(&noise_discrete, d).unwrap().controller,
        ControllerSpec::Design {
            max_noise_rate_radps: Some(x),
            ..
        } if x == 0.13
    ));
    // A renamed copy of the paper model is accepted with a warning.
    let text = std::fs::read_to_string(d.join("paper-10mph.json"))
        .unwrap()
        .replace("\"paper-10mph\"", "\"other\"");
    std::fs::write(d.join("other.json"), text).unwrap();
    let s = load(&VALID.replace("paper-10mph.json", "other.json"), d).unwrap();
    assert_eq!(s.warnings.len(), 1, "{:?}", s.warnings);
}

/// Fuzz inputs per proptest (the default 256 would be slow on the
/// shared machine for little extra coverage).
const FUZZ_CASES: u32 = 2000;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(FUZZ_CASES))]

    /// Arbitrary text never panics the loader: it is refused, with an
    /// error naming the file.
    #[test]
    fn arbitrary_text_never_panics(text in ".{0,400}") {
        match load(&text, shared_model_dir()) {
            Ok(s) => prop_assert!(false, "arbitrary text loaded: {s:?}"),
            Err(e) => prop_assert!(e.to_string().starts_with("scenario test.toml"), "{e}"),
        }
    }

    /// Mutations of a valid scenario (a byte range replaced by random
    /// text, or a line dropped) never panic the loader.
    #[test]
    fn mutated_scenarios_never_panic(
        start in 0usize..VALID.len(),
        len in 0usize..20,
        insert in "[ -~\n]{0,12}",
        drop_line in proptest::option::of(0usize..40),
    ) {
        let mut text: String = VALID.to_string();
        let end = (start + len).min(text.len());
        text.replace_range(start..end, &insert);
        if let Some(l) = drop_line {
            text = text.lines().enumerate().filter(|(i, _)| *i != l).map(|(_, s)| s).collect::<Vec<_>>().join("\n");
        }
        // Loaded, or refused with an error naming the file.
        if let Err(e) = load(&text, shared_model_dir()) {
            prop_assert!(e.to_string().starts_with("scenario test.toml"), "{e}");
        }
    }
}
