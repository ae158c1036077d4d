//! The design knowledge a scenario names: the design methods
//! `heli::design` provides, and the paper's printed gains (Table III) with
//! the state and input names they are defined on.

use nalgebra::DMatrix;
use serde::Deserialize;

/// The design methods the lead's `heli::design` provides, with the paper's
/// settings (LQR1/LQR2: Section V's Q and R; DE: Table II).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
pub enum DesignMethod {
    #[serde(rename = "LQR1")]
    Lqr1,
    #[serde(rename = "LQR2")]
    Lqr2,
    #[serde(rename = "DE")]
    De,
}

/// The paper's printed gains (Table III).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
pub enum PaperGains {
    #[serde(rename = "DEFC")]
    Defc,
    #[serde(rename = "LQR1")]
    Lqr1,
    #[serde(rename = "LQR2")]
    Lqr2,
}

/// State and input names the paper's gains are defined on.
pub const PAPER_STATES: [&str; 5] = ["u", "w", "q", "theta", "a1"];
pub const PAPER_INPUTS: [&str; 2] = ["delta_coll", "delta_lon"];

impl PaperGains {
    /// Table III, rows = (delta_coll, delta_lon), columns = (u w q theta a1).
    // LQR1's printed 3.14 is a gain, not an approximation of π.
    #[allow(clippy::approx_constant)]
    pub fn k(self) -> DMatrix<f64> {
        let rows: [f64; 10] = match self {
            PaperGains::Defc => [
                -7.25, -0.04, 5.24, -6.22, -0.40, -5.45, 0.59, 3.76, 8.16, 5.45,
            ],
            PaperGains::Lqr1 => [
                -3.09, -0.28, 3.12, -3.06, -0.21, -0.04, 3.14, 0.36, 3.87, 9.00,
            ],
            PaperGains::Lqr2 => [
                -9.64, -2.45, 2.97, -3.82, -1.09, -2.38, 9.67, 0.91, 2.86, 15.23,
            ],
        };
        DMatrix::from_row_slice(2, 5, &rows)
    }
}
