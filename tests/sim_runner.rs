//! Closed-loop runs on the linear plant: the paper's printed gains from
//! Table IV's offsets, divergence, the prediction, noise, disturbances and
//! a schedule transition.

use heli::model::LinearModel;
use heli::run::resolve::{resolve_controller, FlownTrim};
use heli::sim::law::{ControlLaw, Controller, LawSpec};
use heli::sim::runner::{
    run, FrameRecord, LinearPlantSim, NullRecorder, Plant, Recorder, RecorderError, RunEvent,
    RunLayout, RunSummary, StopReason,
};
use heli::sim::scenario::{PlantSpec, Scenario};
use heli::sim::schedule::GainPoint;
use nalgebra::{DMatrix, DVector};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn scenario(name: &str) -> Scenario {
    Scenario::load(root().join("scripts/scenarios").join(name)).unwrap()
}

/// The plant and law a linear scenario describes, its controller resolved
/// as `heli run` resolves it (about the plant's trim).
fn bind(s: &Scenario) -> (LinearPlantSim, ControlLaw) {
    let PlantSpec::Linear {
        model,
        input_delay_frames,
        ..
    } = &s.plant
    else {
        panic!("not linear")
    };
    let plant = LinearPlantSim::new(model, s.dt_s(), *input_delay_frames).unwrap();
    let resolved = resolve_controller(
        s,
        &FlownTrim {
            state_fields: plant.state_fields(),
            command_fields: plant.command_fields(),
            state: plant.trim_state(),
            commands: plant.trim_commands(),
        },
    )
    .unwrap();
    let spec = LawSpec {
        states: resolved.states,
        inputs: resolved.inputs,
        controller: resolved.controller,
        held: vec![],
        stabilizer: None,
        limits: vec![],
    };
    let law = ControlLaw::new(spec, plant.state_fields(), plant.command_fields()).unwrap();
    (plant, law)
}

fn fly(s: &Scenario) -> RunSummary {
    let (mut plant, law) = bind(s);
    run(&mut plant, &law, &s.run_setup(), &mut NullRecorder).unwrap()
}

/// Recorder keeping events and a few frame facts.
#[derive(Default)]
struct Keep {
    layout: Option<RunLayout>,
    events: Vec<RunEvent>,
    frames: u64,
    reference_mps: Vec<f64>,
    measured_minus_true: f64,
}

impl Recorder for Keep {
    fn start(&mut self, layout: &RunLayout) -> Result<(), RecorderError> {
        self.layout = Some(layout.clone());
        Ok(())
    }
    fn frame(&mut self, f: &FrameRecord<'_>) -> Result<(), RecorderError> {
        self.frames += 1;
        self.reference_mps.push(f.reference_speed_mps);
        let d = f
            .state
            .iter()
            .zip(f.measured)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        self.measured_minus_true = self.measured_minus_true.max(d);
        Ok(())
    }
    fn event(&mut self, e: &RunEvent) -> Result<(), RecorderError> {
        self.events.push(e.clone());
        Ok(())
    }
}

#[test]
fn paper_gains_converge_from_table_iv_offsets() {
    // Table IV: u = w = 5 mph offsets; Table III gains; 15 s at 1 kHz. Every
    // closed loop is stable (slowest poles, numpy.linalg.eigvals(A − B K):
    // DEFC −13.6, LQR1 −1.41, LQR2 −0.447 1/s), so every state must settle
    // into its band before the end and stay there.
    let mut slowest = vec![];
    let mut overshoot_w = vec![];
    for name in [
        "paper-defc-linear.toml",
        "paper-lqr1-linear.toml",
        "paper-lqr2-linear.toml",
    ] {
        let s = scenario(name);
        let r = fly(&s);
        assert_eq!(r.stop, StopReason::Completed, "{name}");
        assert_eq!(r.frames, 15_000);
        for m in &r.metrics.states {
            let t = m
                .settling_time_s
                .unwrap_or_else(|| panic!("{name}: {} did not settle: {m:?}", m.name));
            assert!(t < 15.0, "{name}: {m:?}");
            assert!(m.final_error.abs() <= m.band, "{name}: {m:?}");
        }
        // The prediction is the same model with the same delay: exact.
        for e in &r.prediction_error {
            assert!(e.max_abs < 1e-9, "{name}: {e:?}");
        }
        slowest.push(
            r.metrics
                .states
                .iter()
                .filter_map(|m| m.settling_time_s)
                .fold(0.0, f64::max),
        );
        overshoot_w.push(r.metrics.state("w").unwrap().overshoot.unwrap());
    }
    // Section V-B: LQR1 and LQR2 respond more slowly than DEFC, and DEFC
    // overshoots w a bit more than both.
    assert!(
        slowest[0] < slowest[1] && slowest[1] < slowest[2],
        "{slowest:?}"
    );
    assert!(
        overshoot_w[0] > overshoot_w[1] && overshoot_w[0] > overshoot_w[2],
        "{overshoot_w:?}"
    );
}

#[test]
fn an_unstable_gain_diverges_and_stops_with_the_reason() {
    // K with only K[lon, theta] = −2: numpy.linalg.eigvals(A − B K) on the
    // paper model has a real pole at +24.3 1/s.
    let s = scenario("paper-defc-linear.toml");
    let (mut plant, law) = bind(&s);
    let mut k = DMatrix::zeros(2, 5);
    k[(1, 3)] = -2.0;
    let spec = LawSpec {
        controller: Controller::Fixed(GainPoint {
            k,
            x_trim: DVector::zeros(5),
            u_trim: DVector::zeros(2),
        }),
        ..law.spec().clone()
    };
    let law = ControlLaw::new(spec, plant.state_fields(), plant.command_fields()).unwrap();
    let mut keep = Keep::default();
    let r = run(&mut plant, &law, &s.run_setup(), &mut keep).unwrap();
    assert!(r.stop.diverged(), "{:?}", r.stop);
    assert!(
        matches!(
            r.stop,
            StopReason::Attitude { .. } | StopReason::Speed { .. }
        ),
        "{}",
        r.stop
    );
    assert!(r.frames < 15_000, "stopped at frame {}", r.frames);
    assert!(
        matches!(keep.events.last(), Some(RunEvent::Stopped { reason, .. }) if reason.diverged())
    );
    // Every frame and the stopping state were recorded.
    assert_eq!(keep.frames, r.frames + 1);
}

#[test]
fn a_delayed_plant_departs_from_an_undelayed_prediction() {
    let mut s = scenario("paper-defc-linear.toml");
    if let PlantSpec::Linear {
        input_delay_frames, ..
    } = &mut s.plant
    {
        *input_delay_frames = 1;
    }
    let (mut plant, law) = bind(&s);
    let mut setup = s.run_setup();
    setup.prediction.as_mut().unwrap().delay_frames = 0;
    let r = run(&mut plant, &law, &setup, &mut NullRecorder).unwrap();
    assert_eq!(r.stop, StopReason::Completed);
    let max = r
        .prediction_error
        .iter()
        .map(|e| e.max_abs)
        .fold(0.0, f64::max);
    assert!(
        max > 1e-6,
        "a one-frame lag must show: {:?}",
        r.prediction_error
    );
    // With the same delay on both sides the prediction is exact again.
    let (mut plant, law) = bind(&s);
    setup.prediction.as_mut().unwrap().delay_frames = 1;
    let r = run(&mut plant, &law, &setup, &mut NullRecorder).unwrap();
    assert!(
        r.prediction_error.iter().all(|e| e.max_abs < 1e-9),
        "{:?}",
        r.prediction_error
    );
}

#[test]
fn the_prediction_works_about_the_flown_trim_not_its_models() {
    // The perturbed-plant study predicts a run at one speed with a model
    // linearized at another: only A and B of the prediction model count.
    let s = scenario("paper-defc-linear.toml");
    let (mut plant, law) = bind(&s);
    let mut setup = s.run_setup();
    let model = &mut setup.prediction.as_mut().unwrap().model;
    model.trim = Some(heli::model::Trim {
        x: vec![7.0, 0.3, 0.0, 0.05, 0.01],
        u: vec![0.1, -0.02],
    });
    let r = run(&mut plant, &law, &setup, &mut NullRecorder).unwrap();
    assert!(
        r.prediction_error.iter().all(|e| e.max_abs < 1e-9),
        "{:?}",
        r.prediction_error
    );
}

fn with_extra(base: &str, extra: &str, dir: &Path) -> Scenario {
    let text =
        std::fs::read_to_string(root().join("scripts/scenarios").join(base)).unwrap() + extra;
    Scenario::parse(&text, Path::new("extra.toml"), dir).unwrap()
}

#[test]
fn noise_is_seeded_and_only_affects_the_measurement() {
    let dir = root().join("scripts/scenarios");
    let extra = "\n[noise]\nseed = 11\nstd = { q = \"0.01 rad/s\", theta = \"0.1 deg\" }\n";
    let s = with_extra("paper-defc-linear.toml", extra, &dir);
    let (mut p1, law) = bind(&s);
    let mut keep = Keep::default();
    let a = run(&mut p1, &law, &s.run_setup(), &mut keep).unwrap();
    let (mut p2, _) = bind(&s);
    let b = run(&mut p2, &law, &s.run_setup(), &mut NullRecorder).unwrap();
    assert_eq!(a.metrics, b.metrics, "same seed, same run");
    assert!(keep.measured_minus_true > 0.0);
    // Noise of 0.01 rad/s is 6-sigma-bounded well below 0.1 rad/s.
    assert!(
        keep.measured_minus_true < 0.1,
        "{}",
        keep.measured_minus_true
    );
    assert_eq!(a.stop, StopReason::Completed);
}

#[test]
fn doublets_and_saturation_are_events() {
    let dir = root().join("scripts/scenarios");
    let extra = "\n[[disturbance]]\nkind = \"doublet\"\ninput = \"delta_lon\"\namplitude = \"2 deg\"\nstart_s = 3.0\nhalf_period_s = 0.25\n\n[limits]\nactuators = { delta_lon = [\"-1 deg\", \"1 deg\"] }\n";
    let s = with_extra("paper-defc-linear.toml", extra, &dir);
    let (mut plant, law) = bind(&s);
    let limits = s
        .actuator_limits
        .iter()
        .map(|l| l.bind(plant.command_fields()).unwrap())
        .collect();
    let law = ControlLaw::new(
        LawSpec {
            limits,
            ..law.spec().clone()
        },
        plant.state_fields(),
        plant.command_fields(),
    )
    .unwrap();
    let mut keep = Keep::default();
    let r = run(&mut plant, &law, &s.run_setup(), &mut keep).unwrap();
    assert_eq!(r.stop, StopReason::Completed);
    let has = |f: &dyn Fn(&RunEvent) -> bool| keep.events.iter().any(f);
    assert!(has(
        &|e| matches!(e, RunEvent::DoubletStarted { t_s, .. } if (*t_s - 3.0).abs() < 1e-9)
    ));
    assert!(has(
        &|e| matches!(e, RunEvent::DoubletEnded { t_s, .. } if (*t_s - 3.5).abs() < 1e-9)
    ));
    // A 2 deg doublet against ±1 deg limits must saturate delta_lon.
    assert!(has(
        &|e| matches!(e, RunEvent::SaturationStarted { field, .. } if field == "delta_lon_rad")
    ));
    let sat = r
        .metrics
        .saturation
        .iter()
        .find(|m| m.field == "delta_lon_rad")
        .unwrap();
    assert!(sat.saturated_s >= 0.25, "{sat:?}");
    assert!(
        r.metrics.states.iter().all(|m| m.settling_time_s.is_some()),
        "{:?}",
        r.metrics
    );
}

#[test]
fn a_gust_leaves_the_steady_state_offset_of_proportional_feedback() {
    // State feedback has no integral action, so a wind step leaves an
    // offset: 0 = (A − B K) x − A[:, u] w_u  ⇒  x_ss = (A − B K)⁻¹ A[:, u] w_u.
    let s = scenario("paper-defc-gust-linear.toml");
    let mut keep = Keep::default();
    let (mut plant, law) = bind(&s);
    let r = run(&mut plant, &law, &s.run_setup(), &mut keep).unwrap();
    assert_eq!(r.stop, StopReason::Completed);
    assert!(keep.events.iter().any(|e| matches!(e, RunEvent::WindChanged { t_s, u_mps, .. } if (*t_s - 1.0).abs() < 1e-9 && *u_mps == -2.0)));
    let PlantSpec::Linear { model, .. } = &s.plant else {
        unreachable!()
    };
    let acl = &model.a - &model.b * heli::sim::scenario::PaperGains::Defc.k();
    let x_ss = acl.lu().solve(&(model.a.column(0) * -2.0)).unwrap();
    // 9 s after the step, the slowest closed-loop pole (−13.6 1/s) has
    // decayed by e^−122: only rounding remains.
    for (i, m) in r.metrics.states.iter().enumerate() {
        assert!(
            (m.final_error - x_ss[i]).abs() < 1e-9 * (1.0 + x_ss[i].abs()),
            "{}: {} vs {}",
            m.name,
            m.final_error,
            x_ss[i]
        );
    }
    assert!(
        x_ss[0].abs() > 1e-3,
        "the test needs a visible offset: {x_ss}"
    );
}

#[test]
fn a_transition_moves_the_reference_along_the_ramp() {
    // A two-point schedule on the paper model (DEFC gains at both points,
    // trim u 10 and 16 mph in m/s) flown on the linear paper plant.
    //
    // For the plant to settle exactly on the 16 mph trim, both trims must be
    // equilibria of the model: the model is given trim x = (10 mph, 0…) and
    // u = 0, and the 16 mph point adds the minimum-norm (Δx, Δu) with
    // Δu_speed = 6 mph and A Δx + B Δu = 0 (SVD solve of the 5×6 system).
    let dir = tempfile::tempdir().unwrap();
    let mut model =
        LinearModel::load(root().join("aircraft/xcell60/linear/paper-10mph.json")).unwrap();
    let u10 = 10.0 * 0.44704;
    model.trim = Some(heli::model::Trim {
        x: vec![u10, 0.0, 0.0, 0.0, 0.0],
        u: vec![0.0, 0.0],
    });
    std::fs::write(dir.path().join("paper-10mph.json"), model.to_json_string()).unwrap();
    let du_speed = 6.0 * 0.44704;
    let mut m = DMatrix::zeros(5, 6);
    m.columns_mut(0, 4).copy_from(&model.a.columns(1, 4));
    m.columns_mut(4, 2).copy_from(&model.b);
    let rhs = model.a.column(0) * -du_speed;
    let z = m.clone().svd(true, true).solve(&rhs, 1e-12).unwrap();
    assert!(
        (&m * &z - &rhs).norm() < 1e-9,
        "Δ trim must be an equilibrium"
    );
    let k = heli::sim::scenario::PaperGains::Defc.k();
    let rows: Vec<Vec<f64>> = (0..2).map(|i| k.row(i).iter().copied().collect()).collect();
    let point = |mph: f64| {
        let f = if mph > 10.0 { 1.0 } else { 0.0 };
        serde_json::json!({
            "operating_point": {"speed": mph, "unit": "mph"},
            "k": rows,
            "trim": {
                "x": [u10 + f * du_speed, f * z[0], f * z[1], f * z[2], f * z[3]],
                "u": [f * z[4], f * z[5]]
            },
            "r_c": 1.0, "poles": [[-13.6, 0.0]], "model": "paper-10mph.json"
        })
    };
    let schedule = serde_json::json!({
        "format": "heli-gain-schedule/1", "name": "t",
        "states": model.states, "inputs": model.inputs,
        "points": [point(10.0), point(16.0)]
    });
    std::fs::write(dir.path().join("schedule.json"), schedule.to_string()).unwrap();
    let text = r#"
name = "transition"
[plant]
kind = "linear"
model = "paper-10mph.json"
[trim]
speed = "10 mph"
[controller]
kind = "schedule"
file = "schedule.json"
[run]
rate_hz = 1000
duration_s = 8
[transition]
from = "10 mph"
to = "16 mph"
start_s = 1.0
rate_per_s = "2 mph"
"#;
    let s = Scenario::parse(text, Path::new("t.toml"), dir.path()).unwrap();
    assert!((s.transition.as_ref().unwrap().duration_s - 3.0).abs() < 1e-12);
    let (mut plant, law) = bind(&s);
    let mut keep = Keep::default();
    let r = run(&mut plant, &law, &s.run_setup(), &mut keep).unwrap();
    assert_eq!(r.stop, StopReason::Completed);
    // Reference: 10 mph until 1 s, 13 mph at 2.5 s, 16 mph from 4 s.
    let at = |t: f64| keep.reference_mps[(t * 1000.0).round() as usize];
    assert!((at(0.5) - 10.0 * 0.44704).abs() < 1e-12);
    assert!((at(2.5) - 13.0 * 0.44704).abs() < 1e-9);
    assert!((at(6.0) - 16.0 * 0.44704).abs() < 1e-12);
    assert!(keep
        .events
        .iter()
        .any(|e| matches!(e, RunEvent::TransitionStarted { .. })));
    assert!(keep
        .events
        .iter()
        .any(|e| matches!(e, RunEvent::TransitionEnded { t_s } if (*t_s - 4.0).abs() < 1e-9)));
    // The plant follows the moving trim and ends on the 16 mph one.
    for m in &r.metrics.states {
        assert!(m.final_error.abs() <= m.band, "{m:?}");
    }
}
