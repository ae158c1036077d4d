//! Figures from run logs: the paper's Figures 3–5 (u, w, q, θ, a1 and the
//! two commands) for a set of runs.
//!
//! Two layouts ([`Layout`]): `grid`, one panel per signal with the runs
//! overlaid, one colour per run; and `paper`, the paper's own, one panel per
//! run — (a) DEFC, (b) LQR1, (c) LQR2 — with the states overlaid, one colour
//! per state. Either way the plant (JSBSim or the linear plant) is the solid
//! line and the linear prediction logged beside it the dashed one. The
//! states are the error states `x − x_trim` in the design model's units (the
//! paper plots deviations from the operating point), or in degrees with
//! [`PlotOptions::degrees`]; the commands are those sent to the plant (after
//! saturation) less their trim values.
//!
//! The time axis is [`PlotOptions::time_s`] when given; otherwise it ends
//! where the data has settled ([`settled_end`]), so sub-second dynamics are
//! not squeezed into a 15 s axis. Disturbances the log records (gusts,
//! doublets, speed transitions) are marks across every panel.

use super::settle::{settling_time, SeriesStats};
use super::source::{is_angular, signal, LogFields, Signal, Source};
use super::{Figure, LineStyle, Mark, Panel, PanelSpec, Series, PAPER_PANELS, TIME_LABEL};
use crate::log::{FrameChannel, RunData, RunInfo, RunMetadata};

pub use super::settle::SETTLE_FRACTION;

/// How the panels are laid out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Layout {
    /// One panel per signal, runs overlaid.
    #[default]
    Grid,
    /// One panel per run (the paper's (a) DEFC, (b) LQR1, (c) LQR2),
    /// signals overlaid.
    Paper,
}

/// What to plot and how.
#[derive(Debug, Clone, Default)]
pub struct PlotOptions {
    /// Panel keys ([`PAPER_PANELS`]) to show, in this order; None: all of
    /// them in the grid, the five states in the paper layout.
    pub keys: Option<Vec<String>>,
    /// Angles and angular rates in degrees instead of radians.
    pub degrees: bool,
    /// The time axis `(start, end)`, s; a missing end is the data's own.
    pub time_s: Option<(Option<f64>, Option<f64>)>,
    pub layout: Layout,
}

/// The automatic time axis shows this multiple of the latest settling time,
/// so the reader sees the signals lie flat after it.
pub const SETTLED_AXIS_FACTOR: f64 = 1.5;

/// The paper layout's default keys: the five states.
const PAPER_LAYOUT_KEYS: [&str; 5] = ["u", "w", "q", "theta", "a1"];

/// The panel keys the options may name.
pub fn panel_keys() -> Vec<&'static str> {
    PAPER_PANELS.iter().map(|p| p.key).collect()
}

/// The legend label of a run: the `name` inside its scenario text, else the
/// scenario file's name, else the log's file stem.
pub fn run_label(run: &RunInfo) -> String {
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

/// The paper's figure for a set of runs, with the default options.
pub fn paper_figure(title: &str, runs: &[RunData]) -> Figure {
    figure(title, runs, &PlotOptions::default())
}

/// The figure for a set of runs in memory. Keys the options name that are
/// not panel keys are left out (the command line checks them first).
/// [`super::stream`] draws the same figure from logs streamed from disk.
pub fn figure(title: &str, runs: &[RunData], options: &PlotOptions) -> Figure {
    let specs = panel_specs(options);
    let signals: Vec<Vec<Signal>> = runs
        .iter()
        .map(|run| {
            let paired =
                run.frames(FrameChannel::Controller) == run.frames(FrameChannel::Actuators);
            signals(
                &LogFields::of_run(run),
                &run.setup,
                &specs,
                options.degrees,
                paired,
            )
        })
        .collect();
    let infos: Vec<&RunInfo> = runs.iter().map(|r| &r.info).collect();
    let plan = plan(&infos, &signals, &specs, options);
    let panels = fill(plan, |s| s.source.series(&runs[s.run]));
    let mut figure = Figure::new(title, panels);
    figure.marks = disturbance_marks(&infos);
    let samples = || {
        figure
            .panels
            .iter()
            .flat_map(|p| &p.series)
            .map(|s| SeriesStats::of(s.t_s.iter().copied().zip(s.y.iter().copied())))
    };
    let t_finite = samples().filter_map(|s| s.t_finite).reduce(hull);
    let settled = || -> Result<_, std::convert::Infallible> { Ok(settled_end(&figure)) };
    let axis = time_axis(t_finite, &figure.marks, options.time_s, settled);
    figure.time_s = axis.unwrap_or_else(|never| match never {});
    figure
}

/// The smallest interval holding both.
pub(crate) fn hull(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    (a.0.min(b.0), a.1.max(b.1))
}

/// The panels the options ask for, in order.
pub(crate) fn panel_specs(options: &PlotOptions) -> Vec<&'static PanelSpec> {
    let default_keys: &[&str] = match options.layout {
        Layout::Grid => &[],
        Layout::Paper => &PAPER_LAYOUT_KEYS,
    };
    match &options.keys {
        Some(keys) => keys
            .iter()
            .filter_map(|k| PAPER_PANELS.iter().find(|p| p.key == k))
            .collect(),
        None if default_keys.is_empty() => PAPER_PANELS.iter().collect(),
        None => PAPER_PANELS
            .iter()
            .filter(|p| default_keys.contains(&p.key))
            .collect(),
    }
}

/// The sources of each panel in `specs` for one log.
pub(crate) fn signals(
    fields: &LogFields,
    setup: &RunMetadata,
    specs: &[&PanelSpec],
    degrees: bool,
    frames_paired: bool,
) -> Vec<Signal> {
    specs
        .iter()
        .map(|spec| {
            signal(
                fields,
                setup,
                spec.key,
                spec.y_label,
                degrees,
                frames_paired,
            )
        })
        .collect()
}

/// One series of the figure, before its samples are read.
#[derive(Debug, Clone)]
pub(crate) struct PlannedSeries {
    /// Index of the run (log) it comes from.
    pub run: usize,
    pub source: Source,
    label: String,
    colour: usize,
    style: LineStyle,
}

/// One panel of the figure, before its samples are read.
#[derive(Debug, Clone)]
pub(crate) struct PlannedPanel {
    title: String,
    y_label: String,
    pub series: Vec<PlannedSeries>,
}

/// The figure's panels and series for runs `infos` whose panel sources are
/// `signals[run][spec]`.
pub(crate) fn plan(
    infos: &[&RunInfo],
    signals: &[Vec<Signal>],
    specs: &[&PanelSpec],
    options: &PlotOptions,
) -> Vec<PlannedPanel> {
    let pair = |run: usize, signal: &Signal, label: &str, colour: usize| {
        let plant = signal.plant.map(|source| PlannedSeries {
            run,
            source,
            label: label.to_string(),
            colour,
            style: LineStyle::Solid,
        });
        let prediction = signal.prediction.map(|source| PlannedSeries {
            run,
            source,
            label: format!("{label} (linear)"),
            colour,
            style: LineStyle::Dashed,
        });
        plant.into_iter().chain(prediction)
    };
    match options.layout {
        // One panel per signal, one colour per run.
        Layout::Grid => specs
            .iter()
            .enumerate()
            .map(|(j, spec)| PlannedPanel {
                title: spec.title.to_owned(),
                y_label: if options.degrees {
                    in_degrees(spec.y_label)
                } else {
                    spec.y_label.to_owned()
                },
                series: infos
                    .iter()
                    .enumerate()
                    .flat_map(|(i, info)| pair(i, &signals[i][j], &run_label(info), i))
                    .collect(),
            })
            .collect(),
        // One panel per run, in the paper's order of controllers, one
        // colour per signal.
        Layout::Paper => {
            let mut order: Vec<usize> = (0..infos.len()).collect();
            order.sort_by_key(|&i| controller_rank(&controller_name(infos[i])));
            let units: Vec<String> = specs
                .iter()
                .map(|p| {
                    let label = if options.degrees {
                        in_degrees(p.y_label)
                    } else {
                        p.y_label.to_string()
                    };
                    label
                        .split_once('[')
                        .map_or(String::new(), |(_, u)| u.trim_end_matches(']').to_string())
                })
                .fold(Vec::new(), |mut v, u| {
                    if !v.contains(&u) {
                        v.push(u);
                    }
                    v
                });
            order
                .iter()
                .enumerate()
                .map(|(n, &i)| {
                    let info = infos[i];
                    let letter = char::from(b'a' + (n % 26) as u8);
                    PlannedPanel {
                        title: format!(
                            "({letter}) {} — {}",
                            controller_name(info),
                            run_label(info)
                        ),
                        y_label: format!("deviation [{}]", units.join(", ")),
                        series: specs
                            .iter()
                            .enumerate()
                            .flat_map(|(j, spec)| pair(i, &signals[i][j], spec.key, j))
                            .collect(),
                    }
                })
                .collect()
        }
    }
}

/// The planned panels with each series' samples `(t_s, y)` from `samples`.
pub(crate) fn fill(
    plan: Vec<PlannedPanel>,
    mut samples: impl FnMut(&PlannedSeries) -> (Vec<f64>, Vec<f64>),
) -> Vec<Panel> {
    plan.into_iter()
        .map(|panel| Panel {
            x_label: TIME_LABEL.to_owned(),
            series: panel
                .series
                .iter()
                .map(|s| {
                    let (t_s, y) = samples(s);
                    Series {
                        label: s.label.clone(),
                        run: s.colour,
                        style: s.style,
                        t_s,
                        y,
                    }
                })
                .collect(),
            title: panel.title,
            y_label: panel.y_label,
        })
        .collect()
}

/// An axis label in degrees (`θ [rad]` → `θ [deg]`).
fn in_degrees(y_label: &str) -> String {
    if is_angular(y_label) {
        y_label.replace("[rad", "[deg")
    } else {
        y_label.to_string()
    }
}

/// The controller's name from the logged gains (`heli.controller` `name`),
/// else the run's label.
pub fn controller_name(run: &RunInfo) -> String {
    run.controller_json
        .as_deref()
        .and_then(|text| serde_json::from_str::<serde_json::Value>(text).ok())
        .and_then(|v| v.get("name")?.as_str().map(String::from))
        .filter(|n| !n.is_empty())
        .unwrap_or_else(|| run_label(run))
}

/// The paper's order: the DE controller (DEFC), LQR1, LQR2, then the rest.
fn controller_rank(name: &str) -> u8 {
    let upper = name.to_ascii_uppercase();
    if upper.starts_with("DE") {
        0
    } else if upper.starts_with("LQR1") {
        1
    } else if upper.starts_with("LQR2") {
        2
    } else {
        3
    }
}

/// The logged disturbances of every run, each moment once.
pub(crate) fn disturbance_marks(runs: &[&RunInfo]) -> Vec<Mark> {
    let mut marks: Vec<Mark> = Vec::new();
    for run in runs {
        for e in &run.events {
            let number = |key: &str| e.data.get(key).and_then(serde_json::Value::as_f64);
            let label = match e.kind.as_str() {
                "gust" => {
                    let calm = number("u_mps") == Some(0.0) && number("w_mps") == Some(0.0);
                    if calm { "gust off" } else { "gust on" }.to_string()
                }
                "doublet_begin" => "doublet".to_string(),
                "doublet_end" => "doublet end".to_string(),
                "transition_begin" => "transition".to_string(),
                "transition_end" => "transition end".to_string(),
                _ => continue,
            };
            if !marks.iter().any(|m| m.t_s == e.t_s && m.label == label) {
                marks.push(Mark { t_s: e.t_s, label });
            }
        }
    }
    marks.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
    marks
}

/// The time axis: the one asked for (a missing end from the data), else
/// from 0 to where the data has settled; None for the whole data.
/// `t_finite` is the extent of the data's finite times; `settled` the
/// latest settling time ([`settled_end`]), asked for only when the axis is
/// automatic.
pub(crate) fn time_axis<E>(
    t_finite: Option<(f64, f64)>,
    marks: &[Mark],
    asked: Option<(Option<f64>, Option<f64>)>,
    settled: impl FnOnce() -> Result<Option<f64>, E>,
) -> Result<Option<(f64, f64)>, E> {
    let Some((data_start, data_end)) = t_finite else {
        return Ok(None);
    };
    let (lo, hi) = match asked {
        Some((lo, hi)) => (lo.unwrap_or(data_start), hi.unwrap_or(data_end)),
        None => {
            let Some(settled) = settled()? else {
                return Ok(None);
            };
            let last_mark = marks.iter().map(|m| m.t_s).reduce(f64::max);
            let want = (settled * SETTLED_AXIS_FACTOR)
                .max(last_mark.map_or(0.0, |t| t * SETTLED_AXIS_FACTOR));
            (data_start, nice_ceiling(want).min(data_end))
        }
    };
    Ok((lo < hi).then_some((lo, hi)))
}

/// The latest settling time over every series: the last time a sample is
/// outside [`SETTLE_FRACTION`] of the series' largest excursion from its
/// final value. None when nothing has a finite sample.
pub fn settled_end(figure: &Figure) -> Option<f64> {
    figure
        .panels
        .iter()
        .flat_map(|p| &p.series)
        .filter_map(|s| settling_time(&s.t_s, &s.y))
        .reduce(f64::max)
}

/// The smallest 1, 2, 2.5 or 5 × 10^n at or above `x` (x itself when it is
/// not positive and finite).
fn nice_ceiling(x: f64) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return x;
    }
    let decade = 10f64.powf(x.log10().floor());
    [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * decade)
        .find(|&v| v >= x * (1.0 - 1e-12))
        .unwrap_or(10.0 * decade)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn series(t_s: Vec<f64>, y: Vec<f64>) -> Series {
        Series {
            label: "s".into(),
            run: 0,
            style: LineStyle::Solid,
            t_s,
            y,
        }
    }

    #[test]
    fn nice_ceilings() {
        assert_eq!(nice_ceiling(0.7), 1.0);
        assert_eq!(nice_ceiling(1.2), 2.0);
        assert_eq!(nice_ceiling(2.2), 2.5);
        assert_eq!(nice_ceiling(3.0), 5.0);
        assert_eq!(nice_ceiling(5.0), 5.0);
        assert_eq!(nice_ceiling(14.0), 20.0);
    }

    #[test]
    fn a_fast_decay_gets_a_short_axis() {
        // exp(-10 t) on 15 s: within 2 % of its start after ln(50)/10 = 0.39 s.
        let t: Vec<f64> = (0..=1500).map(|i| i as f64 * 0.01).collect();
        let y: Vec<f64> = t.iter().map(|t| (-10.0 * t).exp()).collect();
        let mut panel = PAPER_PANELS[0].empty_panel();
        panel.series.push(series(t, y));
        let fig = Figure::new("f", vec![panel]);
        let settled = settled_end(&fig).unwrap();
        assert!((settled - 0.39).abs() < 0.011, "{settled}");
        let axis = |asked| {
            let settled = || -> Result<_, ()> { Ok(settled_end(&fig)) };
            time_axis(Some((0.0, 15.0)), &[], asked, settled).unwrap()
        };
        assert_eq!(axis(None), Some((0.0, 1.0)));
        assert_eq!(axis(Some((Some(2.0), None))), Some((2.0, 15.0)));
        assert_eq!(axis(Some((Some(3.0), Some(1.0)))), None);
    }

    #[test]
    fn degrees_relabel_only_angles() {
        assert_eq!(in_degrees("θ [rad]"), "θ [deg]");
        assert_eq!(in_degrees("q [rad/s]"), "q [deg/s]");
        assert_eq!(in_degrees("u [m/s]"), "u [m/s]");
    }

    #[test]
    fn the_paper_orders_defc_lqr1_lqr2() {
        let mut names = vec!["LQR2", "other", "LQR1", "DEFC"];
        names.sort_by_key(|n| controller_rank(n));
        assert_eq!(names, ["DEFC", "LQR1", "LQR2", "other"]);
    }
}
