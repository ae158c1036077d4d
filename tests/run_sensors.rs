//! The sensor model in a run (`heli::sim::runner::sensor`): what the law
//! saw is logged beside the true state (`/plant/measured`, log schema 1.2),
//! the measured-minus-true signal has the configured bias and noise, a
//! latency is a frame shift, the ideal profile measures the true state and
//! the realistic profile's IMU-class default applies without a `[noise]`.

use heli::log::{read_run, RunData};
use heli::run::{fly, FlightOptions};
use heli::sim::runner::sensor::IMU_LATENCY_S;
use run_support::{linear_plant, lqr1_10mph, parse, TABLE_IV_OFFSETS};

mod run_support;

/// Standard errors a sample statistic may stray from its configured value.
/// The draws are seeded, so the test is deterministic; 5 standard errors is
/// loose enough for any seed (two-sided tail 6e-7) and tight enough that a
/// wrong σ or bias by a few per cent fails.
const STANDARD_ERRORS: f64 = 5.0;

fn fly_logged(text: &str, file: &str) -> RunData {
    let dir = tempfile::tempdir().unwrap();
    let s = parse(text, file);
    let options = FlightOptions {
        log_dir: Some(dir.path().to_path_buf()),
        ..FlightOptions::default()
    };
    let report = fly(&s, text, &options).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(report.stop.as_str(), "completed", "{}", report.message);
    read_run(report.log.unwrap()).unwrap()
}

/// Measured minus true of `field`, every frame.
fn error_of(run: &RunData, field: &str) -> Vec<f64> {
    let truth = run.plant.column(field).unwrap();
    let measured = run.measured.column(field).unwrap();
    assert_eq!(truth.len(), measured.len(), "{field}: frames");
    measured.iter().zip(truth).map(|(m, t)| m - t).collect()
}

fn mean_std(x: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, var.sqrt())
}

/// Checks the mean and standard deviation of `e` against `bias` and
/// `sigma` within [`STANDARD_ERRORS`] of their sampling errors
/// (σ/√n for the mean, σ/√(2(n−1)) for the standard deviation).
fn assert_statistics(what: &str, e: &[f64], bias: f64, sigma: f64) {
    let n = e.len() as f64;
    let (mean, std) = mean_std(e);
    let mean_tol = STANDARD_ERRORS * sigma / n.sqrt();
    let std_tol = STANDARD_ERRORS * sigma / (2.0 * (n - 1.0)).sqrt();
    assert!(
        (mean - bias).abs() < mean_tol,
        "{what}: mean {mean} against bias {bias} (± {mean_tol})"
    );
    assert!(
        (std - sigma).abs() < std_tol,
        "{what}: std {std} against σ {sigma} (± {std_tol})"
    );
}

#[test]
fn noise_bias_and_latency_from_noise_overrides_show_in_the_log() {
    // 10 s at 1 kHz: 10,001 frames of each signal.
    let noise = "[noise]\nseed = 3\nstd = { u = \"0.02 m/s\", q = \"0.5 deg/s\" }\n\
                 bias = { u = \"0.01 m/s\", q = \"-0.2 deg/s\" }\nlatency_s = { theta = 0.003 }\n";
    let text = lqr1_10mph(
        "sensors-linear",
        &linear_plant("jsbsim-10mph.json", 1),
        TABLE_IV_OFFSETS,
        10.0,
        noise,
    );
    let run = fly_logged(&text, "sensors-linear.toml");
    assert_eq!(run.measured.len(), run.plant.len());
    assert_eq!(run.plant.len(), 10_001);
    let deg = std::f64::consts::PI / 180.0;
    assert_statistics("u", &error_of(&run, "u_mps"), 0.01, 0.02);
    assert_statistics("q", &error_of(&run, "q_radps"), -0.2 * deg, 0.5 * deg);
    // 3 ms at 1 kHz is three frames: a pure shift of the true state, held
    // at the initial state until there is that much history.
    let truth = run.plant.column("theta_rad").unwrap();
    let measured = run.measured.column("theta_rad").unwrap();
    for k in 0..truth.len() {
        let want = truth[k.saturating_sub(3)];
        assert_eq!(measured[k].to_bits(), want.to_bits(), "theta at frame {k}");
    }
    assert!(truth[3] != truth[0], "the shift must be visible");
    // A state without a sensor is the true state; the true state is the
    // plant's, not the measurement: the law's x_err is the measured one.
    assert!(error_of(&run, "w_mps").iter().all(|e| *e == 0.0));
    assert!(error_of(&run, "u_mps").iter().any(|e| *e != 0.0));
    // x_err.u = u_measured − u_trim: the difference is the trim, constant.
    let x_err_u = run.controller.column("x_err.u").unwrap();
    let u_measured = run.measured.column("u_mps").unwrap();
    let trim = u_measured[0] - x_err_u[0];
    // Subtraction rounding at a few m/s.
    const TRIM_TOL_MPS: f64 = 1e-12;
    assert!(
        x_err_u
            .iter()
            .zip(u_measured)
            .all(|(x, m)| (m - x - trim).abs() < TRIM_TOL_MPS),
        "x_err follows the measurement"
    );
}

#[test]
fn a_fractional_latency_interpolates_between_frames() {
    let noise = "[noise]\nlatency_s = { theta = 0.0025 }\n";
    let text = lqr1_10mph(
        "sensors-fraction",
        &linear_plant("jsbsim-10mph.json", 1),
        TABLE_IV_OFFSETS,
        0.1,
        noise,
    );
    let run = fly_logged(&text, "sensors-fraction.toml");
    let truth = run.plant.column("theta_rad").unwrap();
    let measured = run.measured.column("theta_rad").unwrap();
    // Rounding of one interpolation: a few ulps of θ.
    const INTERPOLATION_TOL_RAD: f64 = 1e-15;
    for k in 3..truth.len() {
        let want = 0.5 * (truth[k - 2] + truth[k - 3]);
        assert!(
            (measured[k] - want).abs() < INTERPOLATION_TOL_RAD,
            "frame {k}: {} vs {want}",
            measured[k]
        );
    }
}

#[test]
fn the_ideal_profile_measures_the_true_state_and_the_realistic_one_has_imu_sensors() {
    let plant = |profile: &str| {
        format!("[plant]\nkind = \"jsbsim\"\naircraft = \"xcell60\"\nprofile = \"{profile}\"\n")
    };
    // From trim, nothing moves: the error is the sensors' alone.
    let ideal = lqr1_10mph("sensors-ideal", &plant("ideal"), "", 0.2, "");
    let run = fly_logged(&ideal, "sensors-ideal.toml");
    for field in &run.setup.state_fields {
        assert!(
            error_of(&run, field).iter().all(|e| *e == 0.0),
            "ideal: {field} measured with an error"
        );
    }
    // The realistic default at 100 Hz: 1 s is 101 frames. LQR1 of the
    // 5-state design model does not stabilize this plant (its poles are
    // beyond the servos: tests/link_realistic_closed_loop.rs), so the
    // state moves and the latency matters: the true state delayed by the
    // IMU-class latency (interpolated as the model does) is taken out,
    // and what remains is the gyro's 0.1 deg/s of bias and 0.05 deg/s of
    // noise (module doc of heli::sim::runner::sensor).
    let text = lqr1_10mph("sensors-realistic", &plant("realistic"), "", 1.0, "")
        .replace("rate_hz = 1000", "rate_hz = 100")
        .replace("jsbsim-10mph.json", "jsbsim-realistic-10mph.json");
    let run = fly_logged(&text, "sensors-realistic.toml");
    let frac = IMU_LATENCY_S / run.setup.dt_s;
    assert!(frac < 1.0, "the latency is under one 10 ms frame");
    let truth = run.plant.column("q_radps").unwrap();
    let measured = run.measured.column("q_radps").unwrap();
    let residual: Vec<f64> = (1..truth.len())
        .map(|k| measured[k] - (truth[k] + frac * (truth[k - 1] - truth[k])))
        .collect();
    let deg = std::f64::consts::PI / 180.0;
    assert_statistics("realistic q", &residual, 0.1 * deg, 0.05 * deg);
    assert!(
        error_of(&run, "a1_rad").iter().all(|e| *e == 0.0),
        "a1 has no sensor"
    );
}
