//! A validation written out: the `--json` object (also `validate.json`),
//! `validate.md` with its tables and verdict line, and the heatmaps over
//! speed × scale for each rate (worst closed-loop NRMSE; outcome).
//!
//! # JSON keys
//!
//! `{"controller", "profile", "cases": [{"speed", "unit", "scale",
//! "rate_hz", "outcome", "nrmse": {state: x}, "settling_s",
//! "saturated_s"}], "margins": [{"speed", "unit", "rate_hz", "input",
//! "gain_margin_measured", "gain_margin_predicted",
//! "delay_margin_frames_measured", "delay_margin_frames_predicted"}],
//! "verdict"}`; `unit` is `mph`; a value that is undefined or not found
//! within the search's caps is null (see [`super`]). Beside these:
//! `"passed"` (bool), `"max_nrmse"`, `"failures"` (sentences).

use super::{Outcome, Validation};
use crate::plot::heatmap::{Cell, Heatmap};
use crate::plot::PlotError;
use serde_json::{json, Map, Value};
use std::fmt::Write;
use std::path::Path;

fn num(v: Option<f64>) -> Value {
    v.filter(|x| x.is_finite())
        .map_or(Value::Null, |x| json!(x))
}

/// The `--json` object.
pub fn to_json(v: &Validation) -> Value {
    let cases: Vec<Value> = v
        .cases
        .iter()
        .map(|c| {
            let nrmse: Map<String, Value> =
                c.nrmse.iter().map(|(s, e)| (s.clone(), num(*e))).collect();
            json!({
                "speed": c.speed_mph, "unit": "mph", "scale": c.scale, "rate_hz": c.rate_hz,
                "outcome": c.outcome.as_str(), "nrmse": nrmse,
                "settling_s": num(c.settling_s), "saturated_s": num(Some(c.saturated_s)),
            })
        })
        .collect();
    let margins: Vec<Value> = v
        .margins
        .iter()
        .map(|m| {
            json!({
                "speed": m.speed_mph, "unit": "mph", "rate_hz": m.rate_hz, "input": m.input,
                "gain_margin_measured": num(m.gain_measured),
                "gain_margin_predicted": num(m.gain_predicted),
                "delay_margin_frames_measured": m.delay_frames_measured,
                "delay_margin_frames_predicted": m.delay_frames_predicted,
            })
        })
        .collect();
    json!({
        "controller": v.controller, "profile": v.profile,
        "sensors": if v.sensor_noise { "template" } else { "none" },
        "cases": cases, "margins": margins,
        "verdict": v.verdict(), "passed": v.passed(), "max_nrmse": v.max_nrmse,
        "failures": v.failures(),
    })
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or_else(|| "-".into(), |x| format!("{x:.digits$}"))
}

/// `validate.md`.
pub fn to_markdown(v: &Validation, figures: &[String]) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "# Validation of {} on the {} plant\n",
        v.controller, v.profile
    );
    let _ = writeln!(out, "**{}**\n", v.verdict());
    let _ = writeln!(
        out,
        "Sensors: {}. The closed-loop prediction is the host's linearization at each case's trim{}.\n",
        if v.sensor_noise {
            "the template's sensor model (the prediction does not model it)"
        } else {
            "none, the law sees the true state (`heli validate --sensor-noise` keeps the template's)"
        },
        if v.profile == "realistic" {
            ", with the longitudinal servo states"
        } else {
            ""
        }
    );
    let states: Vec<&str> = v
        .cases
        .iter()
        .find(|c| !c.nrmse.is_empty())
        .map(|c| c.nrmse.iter().map(|(s, _)| s.as_str()).collect())
        .unwrap_or_default();
    let _ = writeln!(out, "## Cases\n\nCl.-loop NRMSE = RMS(closed-loop prediction − plant) / range of the plant, per state; settling of the slowest state; the longest time a command spent at its limits.\n");
    let mut head = "| speed (mph) | scale | rate (Hz) | outcome |".to_string();
    for s in &states {
        let _ = write!(head, " NRMSE {s} |");
    }
    head.push_str(" settling (s) | saturated (s) |");
    let _ = writeln!(out, "{head}");
    let _ = writeln!(out, "{}", "|---".repeat(6 + states.len()) + "|");
    for c in &v.cases {
        let mut row = format!(
            "| {} | {} | {} | {} |",
            c.speed_mph,
            c.scale,
            c.rate_hz,
            c.outcome.as_str()
        );
        for s in &states {
            let e = c.nrmse.iter().find(|(n, _)| n == s).and_then(|(_, e)| *e);
            let _ = write!(row, " {} |", opt(e, 4));
        }
        let _ = write!(row, " {} | {:.3} |", opt(c.settling_s, 3), c.saturated_s);
        let _ = writeln!(out, "{row}");
    }
    let _ = writeln!(out, "\n## Margins\n\nMeasured on the plant by bisection (a flight per trial), predicted on the linear model's discrete loop at the same rate and input delay; - is not found within the search's caps.\n");
    let _ = writeln!(out, "| speed (mph) | rate (Hz) | input | gain margin measured | predicted | delay margin (frames) measured | predicted |");
    let _ = writeln!(out, "|---|---|---|---|---|---|---|");
    for m in &v.margins {
        let frames = |f: Option<usize>| f.map_or_else(|| "-".into(), |x| x.to_string());
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} | {} |",
            m.speed_mph,
            m.rate_hz,
            m.input,
            opt(m.gain_measured, 3),
            opt(m.gain_predicted, 3),
            frames(m.delay_frames_measured),
            frames(m.delay_frames_predicted)
        );
    }
    if !figures.is_empty() {
        let _ = writeln!(out, "\n## Figures\n");
        for f in figures {
            let _ = writeln!(out, "![{f}]({f})");
        }
    }
    let failures = v.failures();
    if !failures.is_empty() {
        let _ = writeln!(out, "\n## Failures\n");
        for f in failures {
            let _ = writeln!(out, "- {f}");
        }
    }
    out
}

/// The heatmaps of one rate: worst-state NRMSE and outcome per speed × scale.
pub fn heatmaps(v: &Validation, rate_hz: f64) -> [Heatmap; 2] {
    let speeds = &v.grid.speeds_mph;
    let scales = &v.grid.scales;
    let case = |s: f64, sc: f64| {
        v.cases
            .iter()
            .find(|c| c.speed_mph == s && c.scale == sc && c.rate_hz == rate_hz)
    };
    let grid = |f: &dyn Fn(&super::Case) -> Cell| -> Vec<Vec<Cell>> {
        scales
            .iter()
            .map(|&sc| {
                speeds
                    .iter()
                    .map(|&s| case(s, sc).map_or(Cell::Empty, f))
                    .collect()
            })
            .collect()
    };
    let worst = |c: &super::Case| {
        let w = c
            .nrmse
            .iter()
            .map(|(_, e)| e.unwrap_or(f64::INFINITY))
            .fold(f64::NEG_INFINITY, f64::max);
        if c.nrmse.is_empty() {
            Cell::Empty
        } else if w.is_finite() {
            Cell::Value(w, format!("{w:.3}"))
        } else {
            Cell::Value(f64::INFINITY, "undef.".into())
        }
    };
    let outcome = |c: &super::Case| {
        Cell::Category(match c.outcome {
            Outcome::Stable => 0,
            Outcome::LimitCycle => 1,
            Outcome::Diverged => 2,
        })
    };
    let base = |title: String| Heatmap {
        title,
        x_label: "cruise speed (mph)".into(),
        y_label: "offset scale (× Table IV)".into(),
        columns: speeds.iter().map(|s| s.to_string()).collect(),
        rows: scales.iter().map(|s| s.to_string()).collect(),
        cells: vec![],
        scale_max: 4.0 * v.max_nrmse,
        categories: vec![],
    };
    [
        Heatmap {
            cells: grid(&worst),
            ..base(format!(
                "{}: worst closed-loop NRMSE at {rate_hz} Hz",
                v.controller
            ))
        },
        Heatmap {
            cells: grid(&outcome),
            categories: vec![
                ("stable".into(), "#1a9850".into()),
                ("limit cycle".into(), "#fdae61".into()),
                ("diverged".into(), "#d73027".into()),
            ],
            ..base(format!("{}: outcome at {rate_hz} Hz", v.controller))
        },
    ]
}

/// Writes `validate.json`, `validate.md` and the heatmaps into `dir`;
/// returns the figure file names.
pub fn write_all(v: &Validation, dir: &Path) -> Result<Vec<String>, PlotError> {
    let io = |path: &Path, source| PlotError::Write {
        path: path.to_path_buf(),
        source,
    };
    std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
    let mut figures = vec![];
    for &rate in &v.grid.rates_hz {
        let [nrmse, outcome] = heatmaps(v, rate);
        for (kind, map) in [("nrmse", nrmse), ("outcome", outcome)] {
            let name = format!("{kind}-{rate}hz.svg");
            map.write(&dir.join(&name))?;
            figures.push(name);
        }
    }
    let json_path = dir.join("validate.json");
    let text = serde_json::to_string_pretty(&to_json(v)).expect("a JSON value serializes");
    std::fs::write(&json_path, text + "\n").map_err(|e| io(&json_path, e))?;
    let md = dir.join("validate.md");
    std::fs::write(&md, to_markdown(v, &figures)).map_err(|e| io(&md, e))?;
    Ok(figures)
}
