//! The paper's numbers the control tests check against (test builds only):
//! the nominal model and the printed gains of Table III (rows = inputs
//! coll, lon; columns = states u, w, q, theta, a1).

use crate::model::LinearModel;

/// The paper's 10 mph model, `aircraft/xcell60/linear/paper-10mph.json`.
pub(crate) fn paper_model() -> LinearModel {
    LinearModel::load(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/aircraft/xcell60/linear/paper-10mph.json"
    ))
    .expect("the paper model ships with the repository")
}

/// Table III, DEFC.
pub(crate) const DEFC_PRINTED: [[f64; 5]; 2] = [
    [-7.25, -0.04, 5.24, -6.22, -0.40],
    [-5.45, 0.59, 3.76, 8.16, 5.45],
];

/// Table III, LQR1 (3.14 is the printed gain K[1][1], not an approximation of π).
#[allow(clippy::approx_constant)]
pub(crate) const LQR1_PRINTED: [[f64; 5]; 2] = [
    [-3.09, -0.28, 3.12, -3.06, -0.21],
    [-0.04, 3.14, 0.36, 3.87, 9.00],
];

/// Table III, LQR2.
pub(crate) const LQR2_PRINTED: [[f64; 5]; 2] = [
    [-9.64, -2.45, 2.97, -3.82, -1.09],
    [-2.38, 9.67, 0.91, 2.86, 15.23],
];
