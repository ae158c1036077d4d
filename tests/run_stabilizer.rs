//! The lateral/directional stabilizer on the JSBSim plant holds the
//! heading: after a gust, whose change of rotor torque yaws the
//! helicopter, the yaw rate returns to zero and the heading stays near
//! trim. (With yaw-rate feedback alone the yaw rate settled at 0.04 rad/s
//! after the shipped gust and the heading ran off by 21° in 10 s.)

use heli::log::read_run;
use heli::run::{fly, FlightOptions};
use run_support::{lqr1_10mph, parse, JSBSIM_PLANT};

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
