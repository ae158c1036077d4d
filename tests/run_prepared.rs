//! A prepared flight flown again on the same plant is the same run: what
//! `heli bench run` relies on when it alternates logged and unlogged runs
//! on one host. Each run starts from the runner's reset to the trim plus
//! the offsets, with the air at rest, so nothing of the run before may
//! leak into it (a wind, a delay line, a frame counter).

use heli::log::{read_run, RunData};
use heli::run::flight::FlightOptions;
use heli::run::prepare::prepare;
use run_support::{linear_plant, lqr1_10mph, parse, JSBSIM_PLANT, TABLE_IV_OFFSETS};
use std::path::Path;

mod run_support;

/// JSBSim's reset is not bit-exact (differences up to 2e-12 measured in
/// `tests/link_host.rs`), and a closed loop carries them along for a few
/// hundred frames; a leaked wind or a shifted frame changes states by far
/// more than this.
const JSBSIM_REPEAT_TOL: f64 = 1e-8;

/// A scenario whose second half has a gust, so that a run ends in wind.
fn scenario(plant: &str) -> String {
    let gust = "[[disturbance]]\nkind = \"gust\"\nat_s = 0.15\nu = \"-2 m/s\"\nw = \"1 m/s\"\n";
    lqr1_10mph("again", plant, TABLE_IV_OFFSETS, 0.3, gust)
}

/// Flies `text` twice on one prepared plant; returns both logs.
fn twice(text: &str, logs: &Path) -> [RunData; 2] {
    let s = parse(text, "again.toml");
    let options = FlightOptions {
        log_dir: Some(logs.to_path_buf()),
        ..FlightOptions::default()
    };
    let mut prepared = prepare(&s, text, &options).unwrap_or_else(|e| panic!("prepare: {e}"));
    let runs = [(); 2].map(|()| {
        let r = prepared
            .fly(Some(logs), heli::run::LogFormat::default())
            .unwrap_or_else(|e| panic!("fly: {e}"));
        assert_eq!(r.stop.as_str(), "completed", "{}", r.message);
        read_run(r.log.as_ref().expect("a log")).unwrap()
    });
    prepared.close().unwrap();
    runs
}

fn assert_same(a: &RunData, b: &RunData, tol: f64) {
    assert_ne!(a.path, b.path, "each run has its own log");
    assert_eq!(a.setup, b.setup);
    let kinds = |r: &RunData| r.events.iter().map(|e| e.kind.clone()).collect::<Vec<_>>();
    assert_eq!(kinds(a), kinds(b));
    for (what, x, y) in [
        ("plant", &a.plant, &b.plant),
        ("actuators", &a.actuators, &b.actuators),
        ("controller", &a.controller, &b.controller),
    ] {
        assert_eq!((&x.k, &x.names), (&y.k, &y.names), "{what}");
        assert_eq!(x.t_s, y.t_s, "{what}");
        for (name, (cx, cy)) in x.names.iter().zip(x.columns.iter().zip(&y.columns)) {
            for (k, (p, q)) in cx.iter().zip(cy).enumerate() {
                // The last frame has no commands: NaN in both.
                let same = (p.is_nan() && q.is_nan()) || (p - q).abs() <= tol * (1.0 + p.abs());
                assert!(same, "{what} {name} at frame {k}: {p} then {q}");
            }
        }
    }
}

#[test]
fn a_linear_plant_flown_again_repeats_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let plant = linear_plant("jsbsim-10mph.json", 1);
    let [a, b] = twice(&scenario(&plant), dir.path());
    assert_same(&a, &b, 0.0);
}

#[test]
fn a_jsbsim_host_flown_again_repeats_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let [a, b] = twice(&scenario(JSBSIM_PLANT), dir.path());
    assert_same(&a, &b, JSBSIM_REPEAT_TOL);
}
