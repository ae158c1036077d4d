//! `heli::plot::render` end to end: real PNG and SVG files from synthetic
//! figures shaped like the paper's Figures 3–5, degenerate data, bad paths.

use std::path::Path;

use heli::plot::{render, Figure, LineStyle, Panel, PlotError, Series, PAPER_PANELS, TIME_LABEL};

/// Sample period of the synthetic runs, s (the plant's 100 Hz control rate).
const DT_S: f64 = 0.01;
const DURATION_S: f64 = 5.0;

const RUNS: [&str; 2] = ["DE @10 mph", "LQR1 @10 mph"];

/// A damped oscillation per run and panel; the "linear prediction" differs a
/// little from the "JSBSim" line so the two are distinguishable.
fn response(run: usize, panel: usize, linear: bool) -> Series {
    let n = (DURATION_S / DT_S) as usize + 1;
    let t_s: Vec<f64> = (0..n).map(|i| i as f64 * DT_S).collect();
    let amplitude = 5.0 / (panel + 1) as f64;
    let decay = 1.0 + run as f64;
    let omega = 3.0 + panel as f64 + if linear { 0.4 } else { 0.0 };
    let y = t_s
        .iter()
        .map(|t| amplitude * (-decay * t).exp() * (omega * t).cos())
        .collect();
    let label = if linear {
        format!("{} (linear)", RUNS[run])
    } else {
        RUNS[run].to_owned()
    };
    let style = if linear {
        LineStyle::Dashed
    } else {
        LineStyle::Solid
    };
    Series {
        label,
        run,
        style,
        t_s,
        y,
    }
}

fn paper_figure() -> Figure {
    let panels = PAPER_PANELS
        .iter()
        .enumerate()
        .map(|(p, spec)| {
            let mut panel = spec.empty_panel();
            for run in 0..RUNS.len() {
                panel.series.push(response(run, p, false));
                panel.series.push(response(run, p, true));
            }
            panel
        })
        .collect();
    Figure::new("Step from u = w = 5 at 10 mph", panels)
}

fn empty_paper_figure() -> Figure {
    Figure::new(
        "Step from u = w = 5 at 10 mph",
        PAPER_PANELS.iter().map(|s| s.empty_panel()).collect(),
    )
}

fn file_len(path: &Path) -> u64 {
    std::fs::metadata(path).unwrap().len()
}

#[test]
fn png_decodes_at_the_picture_size_and_carries_the_lines() {
    let dir = tempfile::tempdir().unwrap();
    let full = dir.path().join("runs.png");
    let empty = dir.path().join("empty.png");
    render(&paper_figure(), &full).unwrap();
    render(&empty_paper_figure(), &empty).unwrap();

    let decoded = image::open(&full).unwrap();
    // 7 panels in 2 columns = 4 rows of 430 px under an 80 px title band.
    assert_eq!((decoded.width(), decoded.height()), (1600, 1800));
    // The same grid without data (same titles, axes, grids) is the baseline.
    assert!(
        file_len(&full) > file_len(&empty),
        "{} vs {}",
        file_len(&full),
        file_len(&empty)
    );
    // Each run's lines are in its colour (Okabe–Ito blue for run 0,
    // vermillion for run 1): in every one of the 7 panels a solid 2 px line
    // crosses a plot area ~650 px wide, so well over 7 × 500 pixels each;
    // the empty grid has none.
    for colour in [[0x00, 0x72, 0xB2], [0xD5, 0x5E, 0x00]] {
        let count = |path: &Path| {
            image::open(path)
                .unwrap()
                .to_rgb8()
                .pixels()
                .filter(|p| p.0 == colour)
                .count()
        };
        let (with_data, without) = (count(&full), count(&empty));
        assert!(
            with_data > 7 * 500 && without == 0,
            "{colour:?}: {with_data} with data, {without} without"
        );
    }
}

#[test]
fn svg_names_every_title_axis_and_legend_entry() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("runs.svg");
    let figure = paper_figure();
    render(&figure, &path).unwrap();
    let svg = std::fs::read_to_string(&path).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    assert!(svg.contains(&figure.title));
    for spec in PAPER_PANELS {
        assert!(
            svg.contains(spec.title),
            "panel title {:?} missing",
            spec.title
        );
        assert!(
            svg.contains(spec.y_label),
            "axis label {:?} missing",
            spec.y_label
        );
    }
    assert!(svg.contains("time [s]"));
    for run in RUNS {
        assert!(svg.contains(run));
        assert!(svg.contains(&format!("{run} (linear)")));
    }
    // A dashed line is drawn as one element per dash: the same figure with
    // every line solid has far fewer elements.
    let mut solid = figure.clone();
    for panel in &mut solid.panels {
        for series in &mut panel.series {
            series.style = LineStyle::Solid;
        }
    }
    let solid_path = dir.path().join("solid.svg");
    render(&solid, &solid_path).unwrap();
    let solid_svg = std::fs::read_to_string(&solid_path).unwrap();
    let elements = |svg: &str| svg.matches('<').count();
    let dashed_series = RUNS.len() * PAPER_PANELS.len();
    assert!(
        elements(&svg) > elements(&solid_svg) + 10 * dashed_series,
        "dashed lines missing: {} elements dashed, {} solid",
        elements(&svg),
        elements(&solid_svg)
    );
}

/// Names come from files and may hold control characters, which XML does
/// not allow: they reach an SVG as U+FFFD, markup characters escaped.
#[test]
fn svg_text_is_xml_whatever_the_names_hold() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("names.svg");
    let mut figure = paper_figure();
    figure.title = "run \u{1b}[31m<red> & \u{7}bell".into();
    figure.panels[0].series[0].label = "DE\u{0}@10 mph\u{ffff}".into();
    render(&figure, &path).unwrap();
    let svg = std::fs::read_to_string(&path).unwrap();
    let bad = svg.chars().find(|&c| {
        (c.is_control() && !matches!(c, '\t' | '\n' | '\r')) || matches!(c, '\u{fffe}' | '\u{ffff}')
    });
    assert_eq!(bad, None, "a control character in the SVG");
    assert!(
        svg.contains("run \u{fffd}[31m&lt;red&gt; &amp; \u{fffd}bell"),
        "title not escaped"
    );
    assert!(svg.contains("DE\u{fffd}@10 mph\u{fffd}"));
}

#[test]
fn empty_nan_flat_and_huge_series_render() {
    let series = |label: &str, run: usize, t_s: Vec<f64>, y: Vec<f64>| Series {
        label: label.into(),
        run,
        style: LineStyle::Solid,
        t_s,
        y,
    };
    let ragged = Panel {
        title: "ragged".into(),
        x_label: TIME_LABEL.into(),
        y_label: "x [1]".into(),
        series: vec![
            series("empty", 0, vec![], vec![]),
            series("never valid", 1, vec![0.0, 1.0, 2.0], vec![f64::NAN; 3]),
            series(
                "diverged",
                2,
                vec![0.0, 1.0, 2.0, 3.0, 4.0],
                vec![0.0, 1.0, f64::NAN, f64::INFINITY, 1e300],
            ),
            series("one sample", 3, vec![2.5], vec![-0.5]),
        ],
    };
    let flat = Panel {
        title: "flat".into(),
        x_label: TIME_LABEL.into(),
        y_label: "theta [rad]".into(),
        series: vec![series("trim", 0, vec![0.0, 1.0, 2.0], vec![0.1; 3])],
    };
    let nothing = Panel {
        title: "no series".into(),
        x_label: TIME_LABEL.into(),
        y_label: "y [1]".into(),
        series: vec![],
    };
    let all_nan_only = Panel {
        title: "nothing valid".into(),
        x_label: TIME_LABEL.into(),
        y_label: "y [1]".into(),
        series: vec![series("lost", 0, vec![f64::NAN; 4], vec![f64::NAN; 4])],
    };
    let figure = Figure::new("degenerate", vec![ragged, flat, nothing, all_nan_only]);

    let dir = tempfile::tempdir().unwrap();
    let png = dir.path().join("degenerate.png");
    render(&figure, &png).unwrap();
    // 4 panels = 2 rows.
    let decoded = image::open(&png).unwrap();
    assert_eq!((decoded.width(), decoded.height()), (1600, 80 + 2 * 430));

    let svg_path = dir.path().join("degenerate.svg");
    render(&figure, &svg_path).unwrap();
    let svg = std::fs::read_to_string(&svg_path).unwrap();
    assert!(
        !svg.contains("NaN") && !svg.contains("inf"),
        "non-finite coordinate leaked into the SVG"
    );
    // A run with no plottable sample still gets its legend entry.
    for label in ["empty", "never valid", "diverged", "one sample", "lost"] {
        assert!(svg.contains(label), "legend entry {label:?} missing");
    }
}

#[test]
fn unknown_extensions_are_refused_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["runs.jpg", "runs", "runs.png.txt"] {
        let path = dir.path().join(name);
        let error = render(&paper_figure(), &path).unwrap_err();
        assert!(
            matches!(error, PlotError::UnsupportedExtension { .. }),
            "{name}: {error}"
        );
        assert!(error.to_string().contains(".png or .svg"));
        assert!(!path.exists());
    }
    // The extension is matched case-insensitively.
    render(&paper_figure(), &dir.path().join("RUNS.SVG")).unwrap();
}

#[test]
fn invalid_figures_and_unwritable_paths_are_errors_naming_the_culprit() {
    let dir = tempfile::tempdir().unwrap();
    let mut figure = paper_figure();
    figure.panels[2].series[1].y.pop();
    let path = dir.path().join("bad.png");
    let error = render(&figure, &path).unwrap_err();
    assert!(
        matches!(
            error,
            PlotError::LengthMismatch {
                t_len: 501,
                y_len: 500,
                ..
            }
        ),
        "{error}"
    );
    assert!(!path.exists());

    let missing = dir.path().join("no-such-dir").join("runs.png");
    let error = render(&paper_figure(), &missing).unwrap_err();
    assert!(matches!(error, PlotError::Write { .. }), "{error}");
    assert!(error.to_string().contains("no-such-dir"));
}

#[test]
fn a_long_run_is_thinned_to_what_the_pixels_show() {
    // 100 s at 1000 samples/s: far more samples than the ~650 px of a panel.
    let t_s: Vec<f64> = (0..100_000).map(|i| i as f64 * 1e-3).collect();
    let y = t_s.iter().map(|t| (7.0 * t).sin()).collect();
    let series = Series {
        label: "long".into(),
        run: 0,
        style: LineStyle::Solid,
        t_s,
        y,
    };
    let panel = Panel {
        title: "long run".into(),
        x_label: TIME_LABEL.into(),
        y_label: "y [1]".into(),
        series: vec![series],
    };
    let figure = Figure::new("thinning", vec![panel]);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("long.svg");
    render(&figure, &path).unwrap();
    let svg = std::fs::read_to_string(&path).unwrap();
    // The data line is the polyline in run 0's colour; the legend swatch is a
    // two-point path of the same colour.
    let data_points = svg
        .split("<polyline")
        .filter(|element| element.contains(r##"stroke="#0072B2""##))
        .map(|element| {
            element
                .split("points=\"")
                .nth(1)
                .unwrap()
                .split('"')
                .next()
                .unwrap()
                .split_whitespace()
                .count()
        })
        .max()
        .unwrap();
    // At most 4 samples per pixel column, and the picture is 1600 px wide.
    assert!(data_points <= 4 * 1600, "{data_points} points drawn");
    // A 7 rad/s sine over 100 s has ~110 periods: its extremes need many points.
    assert!(data_points > 2 * 110, "{data_points} points drawn");
}

#[test]
fn markers_on_one_pixel_are_drawn_once_and_all_others_each() {
    let markers = |label: &str, run: usize, points: Vec<(f64, f64)>| {
        let (t_s, y) = points.into_iter().unzip();
        Series {
            label: label.into(),
            run,
            style: LineStyle::Markers,
            t_s,
            y,
        }
    };
    // 30,000 cases of a sweep at three places, and 50 cases at 50.
    let three = [(0.0, 0.0), (0.5, 0.5), (1.0, 1.0)];
    let repeated = (0..30_000).map(|i| three[i % 3]).collect();
    let spread = (0..50)
        .map(|i| (i as f64 / 49.0, (i as f64 / 49.0).powi(2)))
        .collect();
    let panel = Panel {
        title: "pass/fail".into(),
        x_label: "a [1]".into(),
        y_label: "b [1]".into(),
        series: vec![markers("pass", 0, repeated), markers("fail", 1, spread)],
    };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("scatter.svg");
    render(&Figure::new("sweep", vec![panel]), &path).unwrap();
    let svg = std::fs::read_to_string(&path).unwrap();
    // One dot per place, plus each series' legend dot.
    assert_eq!(svg.matches("<circle").count(), 3 + 50 + 2);
}
