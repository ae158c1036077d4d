//! The realistic plant profile against the real JSBSim host: servo step
//! responses against the lag and rate limit the host announces, the rotor
//! speed under a collective step with the engine inside its power limit,
//! frames of several JSBSim steps, and plant perturbations.

use heli::link::{
    BlockingSession, HostConfig, LinkError, PlantPerturbation, Profile, Stepping, Timeouts,
    TrimRequest,
};
use heli::units::MPS_PER_MPH;

/// How close a measured servo time constant and rate must come to the
/// configured ones (the 2 %). The response is sampled at 1 kHz
/// against a 32 ms time constant and the crossing is interpolated.
const SERVO_REL_TOL: f64 = 0.02;

fn connect(profile: Profile, rate_hz: u32, integration_hz: u32) -> BlockingSession {
    let mut c = HostConfig::from_project().expect("the venv and the host script are available");
    c.set_plant(profile, Stepping::new(rate_hz, integration_hz).unwrap());
    c.idle_timeout_s = Some(30.0);
    BlockingSession::connect(&c, Timeouts::default()).unwrap_or_else(|e| panic!("connect: {e}"))
}

fn field(s: &BlockingSession, name: &str) -> usize {
    s.state_index(name)
        .unwrap_or_else(|| panic!("the host sends no {name}"))
}

/// Steps the longitudinal cyclic command by `step_rad` from the hover trim
/// and returns the servo position after each 1 ms frame (from frame 1).
fn lon_servo_response(s: &mut BlockingSession, step_rad: f64, frames: u64) -> (f64, Vec<f64>) {
    let trim = s.trim(&TrimRequest::at(0.0)).unwrap();
    let pos = field(s, "servo_lon_rad");
    let start = s.reset(&[], None).unwrap().x[pos];
    assert!(
        (start - trim.commands[1]).abs() < 1e-12,
        "the servo starts at its trim command"
    );
    let mut c = trim.commands;
    c[1] += step_rad;
    let mut out = Vec::new();
    for k in 0..frames {
        out.push(s.step(k, &c).unwrap().x[pos]);
    }
    (start, out)
}

#[test]
fn a_servo_step_matches_the_configured_lag_and_rate_limit() {
    let mut s = connect(Profile::Realistic, 1000, 1000);
    let servo = s.info().servos[1];
    let dt_s = s.info().dt_s;

    // Small step: the lag alone (its rate 0.1 deg x 31 /s is far below the
    // limit). Time constant from the 1 - 1/e crossing.
    let step = 0.1_f64.to_radians();
    let (start, y) = lon_servo_response(&mut s, step, 200);
    let frac: Vec<f64> = y.iter().map(|v| (v - start) / step).collect();
    let target = 1.0 - (-1.0_f64).exp();
    let i = frac
        .iter()
        .position(|&f| f >= target)
        .expect("the servo gets there");
    assert!(i > 0);
    // Frame i (0-based) is at t = (i + 1) dt; interpolate between i - 1 and
    // i. JSBSim's lag is the Tustin discretization of 1/(tau s + 1), whose
    // step response from rest is 1 - (2/(2+a)) ((2-a)/(2+a))^(k-1),
    // a = dt/tau, i.e. 1 - e^(-(k - 1/2) a) to O(a^2): e^(-t/tau) half a
    // sample late.
    let t_cross = dt_s * (i as f64 + (target - frac[i - 1]) / (frac[i] - frac[i - 1])) - 0.5 * dt_s;
    let tau = 1.0 / servo.lag_radps;
    assert!(
        tau.is_finite() && tau > 0.0,
        "configured lag {}",
        servo.lag_radps
    );
    println!("lon servo: tau measured {t_cross:.5} s, configured {tau:.5} s");
    assert!(
        (t_cross - tau).abs() <= SERVO_REL_TOL * tau,
        "measured tau {t_cross} s against configured {tau} s"
    );
    assert!((frac[199] - 1.0).abs() < 1e-2, "settles: {}", frac[199]);

    // Large step: rate-limited, the slope is the configured limit.
    let step = 8.0_f64.to_radians();
    let (start, y) = lon_servo_response(&mut s, step, 60);
    let rates: Vec<f64> = std::iter::once(start)
        .chain(y.iter().copied())
        .collect::<Vec<_>>()
        .windows(2)
        .map(|w| (w[1] - w[0]) / dt_s)
        .collect();
    let max_rate = rates.iter().copied().fold(0.0, f64::max);
    println!(
        "lon servo: rate measured {max_rate:.5} rad/s, configured {:.5} rad/s",
        servo.rate_limit_radps
    );
    assert!(
        (max_rate - servo.rate_limit_radps).abs() <= SERVO_REL_TOL * servo.rate_limit_radps,
        "measured rate {max_rate} rad/s against configured {}",
        servo.rate_limit_radps
    );
    s.bye().unwrap();
}

#[test]
fn the_rotor_droops_and_recovers_on_a_collective_step_inside_the_power_limit() {
    let mut s = connect(Profile::Realistic, 100, 1000);
    let p_max = s
        .info()
        .engine_power_max_w
        .expect("the realistic plant has an engine");
    let trim = s.trim(&TrimRequest::at(10.0 * MPS_PER_MPH)).unwrap();
    let (rpm, power) = (field(&s, "rotor_rpm"), field(&s, "power_w"));
    let nominal = trim.reply.rotor_rpm;
    for (step_deg, seconds) in [(2.0, 8.0), (10.0, 1.0)] {
        s.reset(&[], None).unwrap();
        let mut c = trim.commands;
        c[0] += f64::to_radians(step_deg);
        let (mut min_rpm, mut t_min, mut max_power) = (f64::INFINITY, 0.0, 0.0_f64);
        let mut last_rpm = nominal;
        let frames = (seconds * 100.0) as u64;
        for k in 0..frames {
            let x = &s.step(k, &c).unwrap().x;
            if x[rpm] < min_rpm {
                (min_rpm, t_min) = (x[rpm], 0.01 * (k + 1) as f64);
            }
            max_power = max_power.max(x[power]);
            last_rpm = x[rpm];
        }
        println!(
            "+{step_deg} deg collective at 10 mph: rpm {nominal:.1} -> min {min_rpm:.1} ({:.2} %) at {t_min:.2} s, \
             {last_rpm:.1} after {seconds} s; max engine power {max_power:.1} W (limit {p_max} W)",
            100.0 * (min_rpm / nominal - 1.0)
        );
        assert!(
            max_power <= p_max,
            "power {max_power} W over the limit {p_max} W"
        );
        assert!(min_rpm < nominal, "more collective loads the rotor");
        if step_deg == 2.0 {
            // The governor brings the speed back (Gavrilets' PI gains).
            assert!(
                (last_rpm / nominal - 1.0).abs() < 0.005,
                "rpm {last_rpm} after {seconds} s, nominal {nominal}"
            );
        } else {
            assert_eq!(max_power, p_max, "a 10 deg step saturates the engine");
        }
    }
    s.bye().unwrap();
}

#[test]
fn a_perturbation_changes_the_trim_and_the_flight() {
    let mut s = connect(Profile::Realistic, 100, 1000);
    let nominal = s.trim(&TrimRequest::at(0.0)).unwrap();
    let heavy = PlantPerturbation {
        mass_scale: 1.2,
        ..Default::default()
    };
    let perturbed = s
        .trim(&TrimRequest {
            perturbation: Some(heavy),
            ..TrimRequest::at(0.0)
        })
        .unwrap();
    assert!(
        perturbed.commands[0] > nominal.commands[0] + 0.005,
        "20 % more mass needs more collective: {} vs {}",
        perturbed.commands[0],
        nominal.commands[0]
    );
    assert!(perturbed.reply.power_w > nominal.reply.power_w);

    // From the nominal trim, the heavier plant sinks (w > 0 is down).
    let nominal = s.trim(&TrimRequest::at(0.0)).unwrap();
    let w = field(&s, "w_mps");
    s.reset_perturbed(&[], None, Some(&heavy)).unwrap();
    let mut w_end = 0.0;
    for k in 0..50 {
        w_end = s.step(k, &nominal.commands).unwrap().x[w];
    }
    assert!(
        w_end > 0.2,
        "sink rate {w_end} m/s after 0.5 s at 1.2 x mass"
    );

    // Out of range is the host's out_of_range, naming the field.
    let bad = PlantPerturbation {
        servo_lag_scale: 10.0,
        ..Default::default()
    };
    match s.reset_perturbed(&[], None, Some(&bad)) {
        Err(LinkError::Remote { message, .. }) => {
            assert!(message.contains("servo_lag_scale"), "{message}")
        }
        other => panic!("expected an out_of_range reply, got {other:?}"),
    }
    s.bye().unwrap();
}

/// A perturbed trim starts from the host's nominal trim at its flight
/// condition (the protocol's determinism note): what the host trimmed
/// before must not show in it, since a sweep's cases land on different
/// hosts in different orders and sharded must equal unsharded bit for bit.
#[test]
fn a_perturbed_trim_depends_on_its_request_alone() {
    let speed_mps = 10.0 * MPS_PER_MPH;
    let perturbed = |mass_scale: f64, rotor_rpm_scale: f64| TrimRequest {
        perturbation: Some(PlantPerturbation {
            mass_scale,
            rotor_rpm_scale,
            cg_x_m: 0.01,
            ..Default::default()
        }),
        ..TrimRequest::at(speed_mps)
    };
    let wanted = perturbed(1.08, 0.98);

    let mut fresh = connect(Profile::Realistic, 100, 1000);
    let first = fresh.trim(&wanted).unwrap().reply;
    fresh.bye().unwrap();

    let mut used = connect(Profile::Realistic, 100, 1000);
    used.trim(&TrimRequest::at(4.0 * MPS_PER_MPH)).unwrap();
    used.trim(&TrimRequest::at(speed_mps)).unwrap();
    used.trim(&perturbed(0.93, 1.02)).unwrap();
    let later = used.trim(&wanted).unwrap().reply;
    used.bye().unwrap();

    assert!(first.residual <= 1e-7, "residual {}", first.residual);
    assert_eq!(first.controls, later.controls);
    assert_eq!(first.theta_rad.to_bits(), later.theta_rad.to_bits());
    assert_eq!(first.throttle, later.throttle);
    assert_eq!(first.residuals, later.residuals);
    assert_eq!(first.iterations, later.iterations);
}

#[test]
fn frames_of_several_jsbsim_steps_advance_by_the_frame() {
    let mut s = connect(Profile::Realistic, 100, 1000);
    assert_eq!(s.info().substeps, 10);
    assert_eq!(s.info().integration_dt_s, 0.001);
    let trim = s.trim(&TrimRequest::at(10.0 * MPS_PER_MPH)).unwrap();
    s.reset(&[], None).unwrap();
    let t = s.step(0, &trim.commands).unwrap().t_s;
    assert_eq!(t, 0.01);
    s.bye().unwrap();
}
