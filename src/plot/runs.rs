//! Figures from run logs: the paper's Figures 3–5 (u, w, q, θ, a1 and the
//! two commands) for a set of runs, overlaid.
//!
//! Each run gets one colour; the plant (JSBSim or the linear plant) is the
//! solid line, the linear prediction logged beside it the dashed one. The
//! states are the error states `x − x_trim` in the design model's units (the
//! paper plots deviations from the operating point); the commands are those
//! sent to the plant (after saturation) less their trim values.

use super::{Figure, LineStyle, Series, PAPER_PANELS};
use crate::log::RunData;

/// The legend label of a run: the `name` inside its scenario text, else the
/// scenario file's name, else the log's file stem.
pub fn run_label(run: &RunData) -> String {
    let named = run.scenario.as_ref().and_then(|s| {
        let table: toml::Table = toml::from_str(&s.text).ok()?;
        table.get("name")?.as_str().map(String::from)
    });
    named
        .or_else(|| run.scenario.as_ref().map(|s| s.name.clone()))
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
            let plant = match run.controller.column(&format!("x_err.{}", spec.key)) {
                Some(y) => Some((run.controller.t_s.clone(), y.to_vec())),
                None => sent_command(run, spec.key),
            };
            if let Some((t_s, y)) = plant {
                panel.series.push(Series {
                    label: label.clone(),
                    run: i,
                    style: LineStyle::Solid,
                    t_s,
                    y,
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

/// The command sent for model input `input` (the plant field `<input>_<unit>`),
/// less its trim value (per frame from `/controller`, else the run's trim).
fn sent_command(run: &RunData, input: &str) -> Option<(Vec<f64>, Vec<f64>)> {
    let prefix = format!("{input}_");
    let field = run
        .setup
        .command_fields
        .iter()
        .find(|f| f.starts_with(&prefix))?;
    let sent = run.actuators.column(field)?;
    let trim_series = run
        .controller
        .column(&format!("u_trim.{input}"))
        .filter(|t| t.len() == sent.len() && run.controller.k == run.actuators.k);
    let trim_const = run.setup.trim.u.get(input).copied().unwrap_or(0.0);
    let y = sent
        .iter()
        .enumerate()
        .map(|(j, v)| v - trim_series.map_or(trim_const, |t| t[j]))
        .collect();
    Some((run.actuators.t_s.clone(), y))
}
