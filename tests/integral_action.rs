//! Integral action (issue 12 item 4) end to end on the linear plant: a gain
//! designed on the model augmented with `int_u` (`design::integral`),
//! written to a gains file, flown by `heli run`'s path (the gains file
//! bound by name, the law's integrator with its anti-windup) into a steady
//! head wind, leaves no steady airspeed error; the same design without the
//! integrator leaves one.

use heli::design::gains::{rows_of, GainsFile};
use heli::design::integral::{augment, Integral};
use heli::design::{preset, robust_de_design};
use heli::model::LinearModel;
use heli::run::{fly, FlightOptions};
use heli::sim::scenario::Scenario;
use std::path::{Path, PathBuf};

fn model_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("aircraft/xcell60/linear/jsbsim-realistic-10mph-servo.json")
}

/// The preset's settings (100 Hz, one frame of delay, ω_max 30 rad/s)
/// with its integral-action bound, on the 10 mph servo model alone, with
/// or without the integrator: its gains file in `dir`.
fn design(dir: &Path, integral: &Integral) -> PathBuf {
    let model = augment(&LinearModel::load(model_path()).unwrap(), integral).unwrap();
    let settings = preset::settings();
    let out = robust_de_design(
        std::slice::from_ref(&model),
        preset::timing(),
        &settings,
        "DE-int",
        &mut (),
    )
    .unwrap();
    let n_k = out.k.ncols();
    let mut file = GainsFile::new(
        &format!("DE integral {}", integral.label()),
        rows_of(&out.k),
        &model.states[..n_k],
        &model.inputs,
    );
    file.rc = Some(out.report.rc);
    let path = dir.join(format!("gains-{}.json", integral.label()));
    file.save(&path).unwrap();
    path
}

/// The `[controller]` table flying the gains file `gains`.
fn gains_controller(gains: &Path) -> String {
    format!(
        "kind = \"gains\"\nfile = {:?}\n",
        gains.display().to_string()
    )
}

/// The final u error of `controller` (a scenario's `[controller]` table)
/// flown from trim into a 2 m/s head wind from 1 s, on the model itself as
/// the plant at 100 Hz with the design's one frame of delay.
fn final_u_error_mps(dir: &Path, controller: &str) -> f64 {
    let text = format!(
        "name = \"integral-headwind\"\n\
         [plant]\nkind = \"linear\"\nmodel = {model:?}\ninput_delay_frames = 1\n\
         [trim]\nspeed = \"10 mph\"\n\
         [controller]\n{controller}\
         [run]\nrate_hz = 100\nduration_s = 40\n\
         [[disturbance]]\nkind = \"gust\"\nat_s = 1.0\nu = \"-2 m/s\"\n",
        model = model_path().display().to_string(),
    );
    let scenario = Scenario::parse(&text, &dir.join("headwind.toml"), dir).unwrap();
    let options = FlightOptions {
        log_dir: None,
        ..FlightOptions::default()
    };
    let report = fly(&scenario, &text, &options).unwrap();
    // The preflight closes the law's integrator on the plant too: it binds
    // `int_u` (no warning) and finds the loop of a region design stable.
    let preflight = report
        .preflight
        .as_ref()
        .unwrap_or_else(|| panic!("no preflight: {:?}", report.warnings));
    assert!(preflight.stable, "{}", preflight.worst_pole_text());
    let metrics = report.metrics.expect("a completed run has metrics");
    metrics.state("u").unwrap().final_error
}

/// What is left of the wind's transient after 39 s: every closed-loop pole
/// is in the region (Re s ≤ −1 rad/s, checked by the design), so the
/// transient decays below e^{−39} ≈ 1e−17 of the 2 m/s step; what remains
/// is rounding of the 4000-frame integration.
const STEADY_TOL_MPS: f64 = 1e-6;

/// Without an integrator the loop is of type 0 in u: a steady wind leaves a
/// steady error. It must at least be well above the integrator's residue.
const PROPORTIONAL_MIN_MPS: f64 = 1e-3;

#[test]
fn a_steady_head_wind_leaves_no_airspeed_error_with_the_integrator_only() {
    let dir = tempfile::tempdir().unwrap();
    let with = final_u_error_mps(
        dir.path(),
        &gains_controller(&design(dir.path(), &Integral::u())),
    );
    let without = final_u_error_mps(
        dir.path(),
        &gains_controller(&design(dir.path(), &Integral::none())),
    );
    assert!(with.abs() < STEADY_TOL_MPS, "with int_u: {with} m/s");
    assert!(
        without.abs() > PROPORTIONAL_MIN_MPS,
        "without: {without} m/s"
    );
}

/// A scenario's own design (`kind = "design"`) with `integral = "u"`: the
/// run designs on the model augmented with `int_u` and the law binds the
/// integrator by name, so the head wind leaves no steady error either.
#[test]
fn a_scenario_design_with_integral_action_holds_the_airspeed() {
    let dir = tempfile::tempdir().unwrap();
    let controller = format!(
        "kind = \"design\"\nmethod = \"DE\"\nmodel = {:?}\nseed = 1\nrate_hz = 100\n\
         omega_max_radps = {}\nintegral = \"u\"\n",
        model_path().display().to_string(),
        preset::OMEGA_MAX_RADPS,
    );
    let with = final_u_error_mps(dir.path(), &controller);
    assert!(with.abs() < STEADY_TOL_MPS, "with int_u: {with} m/s");
}
