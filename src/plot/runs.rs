//! Figures from run logs: the paper's Figures 3–5 (u, w, q, θ, a1 and the
//! two commands) for a set of runs, overlaid.
//!
//! Each run gets one colour; the plant (JSBSim or the linear plant) is the
//! solid line, the linear prediction logged beside it the dashed one. The
//! states are the error states `x − x_trim` in the design model's units (the
//! paper plots deviations from the operating point); the commands are the
//! feedback part `−K x_err`.

use super::{Figure, LineStyle, Series, PAPER_PANELS};
use crate::log::RunData;

/// The legend label of a run: its scenario's name, else the file stem.
pub fn run_label(run: &RunData) -> String {
    run.scenario
        .as_ref()
        .map(|s| s.name.clone())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| {
            run.path
                .file_stem()
                .map_or_else(|| "run".into(), |s| s.to_string_lossy().into_owned())
        })
}

/// The paper's figure for a set of runs.
pub fn paper_figure(title: &str, runs: &[RunData]) -> Figure {
    let mut panels: Vec<_> = PAPER_PANELS.iter().map(|p| p.empty_panel()).collect();
    for (i, run) in runs.iter().enumerate() {
        let label = run_label(run);
        for (spec, panel) in PAPER_PANELS.iter().zip(panels.iter_mut()) {
            let plant = run
                .controller
                .column(&format!("x_err.{}", spec.key))
                .or_else(|| run.controller.column(&format!("u_cmd.{}", spec.key)));
            if let Some(y) = plant {
                panel.series.push(Series {
                    label: label.clone(),
                    run: i,
                    style: LineStyle::Solid,
                    t_s: run.controller.t_s.clone(),
                    y: y.to_vec(),
                });
            }
            if let Some(y) = run.prediction.column(spec.key) {
                panel.series.push(Series {
                    label: format!("{label} (linear)"),
                    run: i,
                    style: LineStyle::Dashed,
                    t_s: run.prediction.t_s.clone(),
                    y: y.to_vec(),
                });
            }
        }
    }
    Figure {
        title: title.to_string(),
        panels,
    }
}

