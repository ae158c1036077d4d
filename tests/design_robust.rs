//! The robust design of issue 12 on the JSBSim linearizations: discrete-time
//! evaluation at 100 Hz with the input delay, a servo-augmented model, the
//! multi-point design over 4/10/16 mph, and the region's speed limit.

use heli::control::Wedge;
use heli::design::point::{DesignPoint, Timing};
use heli::design::{analyze_points, paper_dlqr, robust_de_design, DeDesign, PaperLqr};
use heli::model::LinearModel;
use nalgebra::DMatrix;

fn model(name: &str) -> LinearModel {
    LinearModel::load(format!(
        "{}/aircraft/xcell60/linear/{name}.json",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

/// A first-order servo lag of this time constant on each input: X-Cell
/// 60-class digital servos move 60° in about 0.1 s, a lag of a few hertz.
const SERVO_TAU_S: f64 = 0.05;

/// `model` with a first-order servo on each input (`δ' = (δ_cmd − δ)/τ`):
/// the 5 design states, then one servo state per input, the servo commands
/// as inputs, and the perturbation channel of the design states only.
fn with_servos(m: &LinearModel) -> LinearModel {
    let (n, k) = (m.n(), m.m());
    let mut a = DMatrix::zeros(n + k, n + k);
    a.view_mut((0, 0), (n, n)).copy_from(&m.a);
    a.view_mut((0, n), (n, k)).copy_from(&m.b);
    let mut b = DMatrix::zeros(n + k, k);
    for i in 0..k {
        a[(n + i, n + i)] = -1.0 / SERVO_TAU_S;
        b[(n + i, i)] = 1.0 / SERVO_TAU_S;
    }
    let mut e = DMatrix::zeros(n + k, n);
    e.view_mut((0, 0), (n, n)).copy_from(&m.e);
    let mut h = DMatrix::zeros(n, n + k);
    h.view_mut((0, 0), (n, n)).copy_from(&m.h);
    let mut out = m.clone();
    out.name = format!("{}-servo", m.name);
    out.a = a;
    out.b = b;
    out.e = e;
    out.h = h;
    let mut states = m.states.clone();
    for signal in &m.inputs {
        states.push(heli::model::Signal {
            name: format!("{}_servo", signal.name),
            unit: signal.unit,
        });
    }
    out.states = states;
    out.inputs = m
        .inputs
        .iter()
        .map(|s| heli::model::Signal {
            name: format!("{}_cmd", s.name),
            unit: s.unit,
        })
        .collect();
    out
}

const DISCRETE_100HZ: Timing = Timing::Discrete {
    rate_hz: 100.0,
    delay_frames: 1,
};

/// Table II's search in the given region.
fn settings(wedge: Wedge) -> DeDesign {
    DeDesign {
        wedge,
        ..DeDesign::default()
    }
}

#[test]
fn discrete_design_at_100_hz_holds_where_the_continuous_lqrs_do_not() {
    let m = model("jsbsim-10mph");
    let wedge = Wedge {
        omega_max_radps: 30.0,
        ..Wedge::PAPER
    };
    let point = DesignPoint::new(&m, DISCRETE_100HZ).unwrap();
    // The paper's continuous LQR1 gain closed at 100 Hz behind one frame of
    // delay is unstable on this plant (a z-plane pole outside the circle).
    let lqr1 = heli::design::paper_lqr(&m, PaperLqr::Lqr1).unwrap();
    let r = analyze_points(std::slice::from_ref(&point), "LQR1", &lqr1, wedge).unwrap();
    assert_eq!(r.rc, 0.0, "{r:?}");
    assert!(r.max_real > 0.0);
    // The DE design on the discrete loop is inside the mapped region.
    let out = robust_de_design(
        std::slice::from_ref(&m),
        DISCRETE_100HZ,
        &settings(wedge),
        "DE",
        &mut (),
    )
    .unwrap();
    assert!(out.report.in_region, "{:?}", out.report);
    assert!(out.report.rc > 0.0);
    assert!(out.report.max_speed_radps <= 30.0);
    // LQR1-d, the paper's Q/R by discrete LQR on the design states at
    // 100 Hz (a gain the control law flies, with no delay states), is
    // unstable behind the frame of delay it was not designed for, as LQR1 is.
    let k = paper_dlqr(&m, 100.0, PaperLqr::Lqr1).unwrap();
    assert_eq!(k.shape(), (2, 5));
    let r = analyze_points(&[point], "LQR1-d", &k, wedge).unwrap();
    assert_eq!(r.rc, 0.0, "{r:?}");
    assert!(r.max_real > 0.0);
}

#[test]
fn servo_model_feeds_back_the_design_states_only() {
    let servo = with_servos(&model("jsbsim-10mph"));
    let point = DesignPoint::new(&servo, DISCRETE_100HZ).unwrap();
    assert_eq!(point.n_k(), 5);
    assert_eq!(point.size(), 7 + 2);
    let out = robust_de_design(
        &[servo],
        DISCRETE_100HZ,
        &settings(Wedge::PAPER),
        "DE",
        &mut (),
    )
    .unwrap();
    assert_eq!(out.k.shape(), (2, 5));
    assert!(
        out.report.in_region && out.report.rc > 0.0,
        "{:?}",
        out.report
    );
}

#[test]
fn multi_point_design_holds_the_region_at_every_point() {
    let models: Vec<_> = ["jsbsim-4mph", "jsbsim-10mph", "jsbsim-16mph"]
        .iter()
        .map(|n| model(n))
        .collect();
    let wedge = Wedge {
        omega_max_radps: 30.0,
        ..Wedge::PAPER
    };
    let out = robust_de_design(&models, DISCRETE_100HZ, &settings(wedge), "DE", &mut ()).unwrap();
    let points = out.report.points.as_ref().unwrap();
    assert_eq!(points.len(), 3);
    assert!(
        points.iter().all(|p| p.in_region && p.rc > 0.0),
        "{points:?}"
    );
    let min = points.iter().map(|p| p.rc).fold(f64::INFINITY, f64::min);
    assert_eq!(out.report.rc, min);
}

/// The `--robust` comparison on the realistic servo models: every baseline
/// is a gain on the 5 design states (one a control law can fly), designed
/// on the servos' steady state and judged on the servo loop behind one
/// frame of delay, where the DE design holds the region at every point.
#[test]
fn realistic_servo_baselines_are_design_state_gains() {
    let models: Vec<_> = [4, 10, 16]
        .iter()
        .map(|v| model(&format!("jsbsim-realistic-{v}mph-servo")))
        .collect();
    let wedge = Wedge {
        omega_max_radps: 30.0,
        ..Wedge::PAPER
    };
    let points = heli::design::design_points(&models, DISCRETE_100HZ).unwrap();
    let baselines = heli::design::point_baselines(&models, &points, wedge).unwrap();
    let names: Vec<_> = baselines.iter().map(|r| r.name.as_str()).collect();
    assert_eq!(names, ["LQR1", "LQR2", "LQR1-d", "LQR2-d"]);
    for r in &baselines {
        assert!(
            r.k.iter().all(|row| row.len() == 5),
            "{}: {:?}",
            r.name,
            r.k
        );
        assert_eq!(r.points.as_ref().unwrap().len(), 3);
    }
    let out = robust_de_design(
        &models,
        DISCRETE_100HZ,
        &settings(wedge),
        "DE-robust",
        &mut (),
    )
    .unwrap();
    assert_eq!(out.k.shape(), (2, 5));
    assert!(
        out.report.in_region && out.report.rc > 0.0,
        "{:?}",
        out.report
    );
}

/// The preset with its noise bound (`design::noise`, `design::preset`):
/// the DE-robust gain keeps the IMU-class noise's RMS servo command rate
/// within the bound at every point, where the same search without the
/// bound does not; and it keeps most of the robustness (the preset's
/// module doc gives the measured cost).
#[test]
fn the_presets_noise_bound_is_met_at_every_point() {
    use heli::design::preset;
    let models: Vec<LinearModel> =
        preset::design_models(std::path::Path::new(env!("CARGO_MANIFEST_DIR")))
            .unwrap()
            .into_iter()
            .map(|(_, m)| m)
            .collect();
    let bounded = preset::settings();
    let bound = bounded.max_noise_rate_radps;
    assert!(bound.is_finite());
    let unbounded = DeDesign {
        max_noise_rate_radps: f64::INFINITY,
        ..bounded.clone()
    };
    let design = |settings: &DeDesign| {
        robust_de_design(&models, preset::timing(), settings, preset::NAME, &mut ())
            .unwrap()
            .report
    };
    let with = design(&bounded);
    let without = design(&unbounded);
    let points = with.points.as_ref().unwrap();
    assert_eq!(points.len(), 3);
    for p in points {
        let rates = p.noise_rate_rms_radps.as_ref().unwrap();
        assert_eq!(rates.len(), 2, "one per servo command");
        assert!(
            rates.iter().all(|r| *r <= bound),
            "{}: {rates:?} > {bound}",
            p.model
        );
    }
    let unbounded_rate = without.noise_rate_rms_radps.unwrap();
    assert!(
        unbounded_rate > bound,
        "the bound is active: {unbounded_rate}"
    );
    // Measured 0.234 vs 0.275 (seed 1); below 0.8x would be a regression.
    assert!(
        with.rc >= 0.8 * without.rc,
        "r_d {} vs {}",
        with.rc,
        without.rc
    );
}

/// The shipped DE-robust gains (`aircraft/xcell60/gains/de-robust-int-u.json`,
/// the scenarios' controller) are the preset's design, written by `heli
/// design --robust --out`: the same search (seed 1) gives their gains and
/// r_d to the last bit, so a change to the search that moves its path
/// shows here and the file must be regenerated (and flown) with it.
#[test]
fn the_shipped_de_robust_gains_are_the_presets_design() {
    use heli::design::{preset, GainsFile};
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let models: Vec<LinearModel> = preset::design_models(root)
        .unwrap()
        .into_iter()
        .map(|(_, m)| m)
        .collect();
    let shipped =
        GainsFile::load(root.join("aircraft/xcell60/gains/de-robust-int-u.json")).unwrap();
    let settings = preset::settings();
    assert_eq!(shipped.seed, Some(settings.seed));
    let out =
        robust_de_design(&models, preset::timing(), &settings, preset::NAME, &mut ()).unwrap();
    let k: Vec<Vec<f64>> = out
        .k
        .row_iter()
        .map(|row| row.iter().copied().collect())
        .collect();
    assert_eq!(k, shipped.k);
    assert_eq!(Some(out.report.rc), shipped.rc);
}
