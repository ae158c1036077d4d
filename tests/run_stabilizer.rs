//! The lateral/directional stabilizer on the JSBSim plant holds the
//! heading: after a gust, whose change of rotor torque yaws the
//! helicopter, the yaw rate returns to zero and the heading stays near
//! trim. (With yaw-rate feedback alone the yaw rate settled at 0.04 rad/s
//! after the shipped gust and the heading ran off by 21° in 10 s.) A
//! perturbed plant flies the unperturbed plant's stabilizer.

use heli::link::PlantPerturbation;
use heli::log::{read_run, RunData};
use heli::run::prepare::{prepare_perturbed, Prepared};
use heli::run::{fly, FlightOptions};
use run_support::{lqr1_10mph, parse, JSBSIM_PLANT};
use std::borrow::Cow;

mod run_support;

/// A yaw rate this small is drift of the loop, not a turn: the unheld
/// loop settled at 0.04 rad/s.
const SETTLED_YAW_RATE_RADPS: f64 = 0.005;
/// The heading's largest excursion through the gust: the design's Bryson
/// bound on psi. With the stabilizer's heading gains zeroed, this run's
/// heading ran off by 0.50 rad in its 8 s.
const MAX_HEADING_EXCURSION_RAD: f64 = 0.2;

#[test]
fn a_gust_leaves_the_heading_held_and_the_yaw_rate_at_zero() {
    // From trim: the gust is all the heading has to ride out.
    let gust = "[[disturbance]]\nkind = \"gust\"\nat_s = 0.5\nu = \"-2 m/s\"\nw = \"-1 m/s\"\n";
    let text = lqr1_10mph("heading", JSBSIM_PLANT, "", 8.0, gust);
    let dir = tempfile::tempdir().unwrap();
    let s = parse(&text, "heading.toml");
    let options = FlightOptions {
        log_dir: Some(dir.path().to_path_buf()),
        ..FlightOptions::default()
    };
    let report = fly(&s, &text, &options).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(report.stop.as_str(), "completed", "{}", report.message);
    let run = read_run(report.log.unwrap()).unwrap();
    let psi = run.plant.column("psi_rad").unwrap();
    let r = run.plant.column("r_radps").unwrap();
    let excursion = psi.iter().map(|p| (p - psi[0]).abs()).fold(0.0, f64::max);
    assert!(
        excursion < MAX_HEADING_EXCURSION_RAD,
        "heading ran off by {excursion} rad"
    );
    let last_second = &r[r.len() - 1000..];
    let worst_r = last_second.iter().map(|x| x.abs()).fold(0.0, f64::max);
    assert!(
        worst_r < SETTLED_YAW_RATE_RADPS,
        "yaw rate {worst_r} rad/s in the last second"
    );
}

/// A Monte Carlo over the plant holds the controller fixed, the lateral
/// stabilizer included: a perturbed plant's stabilizer is the one designed
/// on the unperturbed plant at the same speed, bit for bit, and its own
/// linearization is not logged as the flown plant's model.
#[test]
fn a_perturbed_plant_flies_the_unperturbed_plants_stabilizer() {
    let text = lqr1_10mph("perturbed", JSBSIM_PLANT, "", 0.05, "");
    let s = parse(&text, "perturbed.toml");
    let dir = tempfile::tempdir().unwrap();
    let options = FlightOptions {
        log_dir: Some(dir.path().to_path_buf()),
        ..FlightOptions::default()
    };
    let heavy = PlantPerturbation {
        mass_scale: 1.25,
        iyy_scale: 0.8,
        ..PlantPerturbation::NOMINAL
    };
    let mut runs: Vec<RunData> = Vec::new();
    let mut reuse: Option<Prepared> = None;
    // Nominal first, then perturbed on the same host (the nominal model is
    // then asked of a host trimmed at the perturbation), then perturbed on
    // a host of its own.
    for (perturbation, same_host) in [
        (PlantPerturbation::NOMINAL, true),
        (heavy, true),
        (heavy, false),
    ] {
        let old = if same_host { reuse.take() } else { None };
        if let Some(p) = reuse.take() {
            p.close().unwrap();
        }
        let mut prepared =
            prepare_perturbed(Cow::Borrowed(&s), &text, &options, &perturbation, old)
                .unwrap_or_else(|e| panic!("prepare: {e}"));
        let r = prepared
            .fly(Some(dir.path()), heli::run::LogFormat::default())
            .unwrap_or_else(|e| panic!("fly: {e}"));
        runs.push(read_run(r.log.expect("a log")).unwrap());
        reuse = Some(prepared);
    }
    reuse.unwrap().close().unwrap();
    let stabilizer = |r: &RunData| {
        let e = r
            .events
            .iter()
            .find(|e| e.kind == "stabilizer")
            .expect("a stabilizer event");
        (e.message.clone(), e.data["k"].clone())
    };
    let (nominal_message, nominal_k) = stabilizer(&runs[0]);
    assert!(
        !nominal_message.contains("unperturbed"),
        "{nominal_message}"
    );
    assert!(runs[0].models.contains_key("jsbsim-flown-trim-full"));
    for run in &runs[1..] {
        let (message, k) = stabilizer(run);
        assert!(message.contains("of the unperturbed plant"), "{message}");
        assert_eq!(k, nominal_k);
        assert!(
            !run.models.contains_key("jsbsim-flown-trim-full"),
            "{:?}",
            run.models.keys()
        );
    }
    // The perturbed runs did fly the perturbed plant: its own trim.
    let coll = |r: &RunData| r.actuators.column("delta_coll_rad").unwrap()[0];
    assert!(
        coll(&runs[1]) > coll(&runs[0]) + 1e-3,
        "{} vs {}",
        coll(&runs[1]),
        coll(&runs[0])
    );
    assert_eq!(coll(&runs[1]), coll(&runs[2]));
}
