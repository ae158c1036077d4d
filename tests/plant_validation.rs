//! Plant validation: runs `scripts/plant/validate.py` in the project venv and
//! checks the JSBSim X-Cell model against the thresholds of issue 3, item 7
//! (trim residual, 5 s drift, linear-vs-nonlinear NRMSE, a1 time constant).
//!
//! The script prints one JSON object (its module doc defines every figure,
//! NRMSE included); this test only reads it. Trim and linearization times
//! are reported by the script, not asserted: timing goals are checked by
//! measurement, never by timed tests.

mod plant_support;

use serde_json::Value;

/// Trim residual bound, m/s^2 and rad/s^2 (issue 3, item 3).
const TRIM_RESIDUAL_MAX: f64 = 1e-6;
/// Max |u - u_trim|, |w - w_trim| over 5 s holding the trim controls, m/s (item 7).
const DRIFT_MAX_MPS: f64 = 0.05;
/// NRMSE bound for the full linear model on the longitudinal states (item 7).
const NRMSE_MAX: f64 = 0.05;
/// a1 time constant of the paper's model, A[4][4] = -8.35 (paper eq. (1)).
const A1_TAU_PAPER_S: f64 = 1.0 / 8.35;
/// Allowed relative deviation of the a1 time constant (item 1: within 5 %).
const A1_TAU_REL_TOL: f64 = 0.05;

fn num(v: &Value, path: &[&str]) -> f64 {
    let mut cur = v;
    for key in path {
        cur = &cur[*key];
    }
    cur.as_f64()
        .unwrap_or_else(|| panic!("no number at {path:?} in the validation report"))
}

#[test]
fn xcell_plant_meets_the_validation_thresholds() {
    let report = plant_support::run_json_script("plant/validate.py");
    let nominal = report["nominal_amplitude_deg"].to_string();
    let speeds = report["speeds"].as_object().expect("speeds");
    for key in ["4mph", "10mph", "16mph", "4m/s", "10m/s", "16m/s"] {
        let point = speeds
            .get(key)
            .unwrap_or_else(|| panic!("operating point {key} missing"));
        let residual = num(point, &["trim_residual"]);
        assert!(
            residual <= TRIM_RESIDUAL_MAX,
            "{key}: trim residual {residual:e}"
        );
        let tau = num(point, &["a1_tau_s"]);
        assert!(
            ((tau - A1_TAU_PAPER_S) / A1_TAU_PAPER_S).abs() <= A1_TAU_REL_TOL,
            "{key}: a1 time constant {tau} s vs {A1_TAU_PAPER_S} s"
        );
        // Drift and NRMSE thresholds are defined at the study's mph points.
        if key.ends_with("mph") {
            for state in ["u_mps", "w_mps"] {
                let d = num(point, &["drift_5s", state]);
                assert!(d < DRIFT_MAX_MPS, "{key}: 5 s drift of {state} = {d} m/s");
            }
            for input in ["collective_step", "lon_doublet"] {
                let e = num(point, &["nrmse", input, &nominal, "lon_max"]);
                assert!(
                    e <= NRMSE_MAX,
                    "{key}: {input} NRMSE {e} (longitudinal states, full model)"
                );
            }
        }
    }
    for entry in report["sweep"].as_array().expect("sweep") {
        assert_eq!(entry["ok"], Value::Bool(true), "trim sweep failed: {entry}");
    }
}
