//! Drawing a [`Figure`] to a PNG or SVG file.
//!
//! The picture is drawn into memory first and written in one go, so a
//! failure never leaves a half-written image behind and every I/O error
//! carries the path.

use std::collections::HashSet;
use std::ops::Range;
use std::path::Path;

use image::ImageEncoder;
use plotters::chart::SeriesAnno;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use super::axis::{axis_range, extent, TickFormat, MAX_TICKS, Y_MARGIN_FRACTION};
use super::clip::clip_polyline;
use super::decimate::decimate;
use super::figure::{Figure, LineStyle, Mark, Panel, Series};
use super::font::{self, FAMILY};
use super::palette::run_colour;
use super::segments::plottable_segments;
use super::PlotError;

/// Output formats, chosen by the file extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ImageFormat {
    Png,
    Svg,
}

impl ImageFormat {
    /// The format named by `path`'s extension (`.png` / `.svg`, any case).
    pub fn from_path(path: &Path) -> Result<Self, PlotError> {
        let extension = path.extension().and_then(|e| e.to_str()).unwrap_or("");
        match extension.to_ascii_lowercase().as_str() {
            "png" => Ok(Self::Png),
            "svg" => Ok(Self::Svg),
            _ => Err(PlotError::UnsupportedExtension {
                path: path.to_owned(),
                extension: extension.to_owned(),
            }),
        }
    }
}

/// Panels per row: two columns keep each time axis wide enough to read.
const COLUMNS: usize = 2;
const WIDTH_PX: u32 = 1600;
/// Height of one row of panels; 4 rows + title give the ~1600×1800 picture
/// of the paper's seven panels.
const ROW_HEIGHT_PX: u32 = 430;
const TITLE_HEIGHT_PX: u32 = 80;

const PANEL_MARGIN_PX: u32 = 14;
const X_LABEL_AREA_PX: u32 = 48;
/// Room for tick labels like `-0.125` plus the rotated axis label.
const Y_LABEL_AREA_PX: u32 = 96;

const FIGURE_TITLE_PT: u32 = 36;
const PANEL_TITLE_PT: u32 = 24;
const AXIS_LABEL_PT: u32 = 19;
const TICK_LABEL_PT: u32 = 16;
const LEGEND_PT: u32 = 16;
const LINE_WIDTH_PX: u32 = 2;
const DASH_PX: u32 = 10;
const DASH_GAP_PX: u32 = 6;
const LEGEND_LINE_PX: i32 = 28;
const LONE_SAMPLE_RADIUS_PX: u32 = 3;
const MARK_DASH_PX: u32 = 4;
const MARK_LABEL_PT: u32 = 14;

/// `text` with the characters XML 1.0 does not allow (control characters
/// but tab, line feed and carriage return; U+FFFE and U+FFFF) replaced by
/// U+FFFD: plotters escapes markup but not these, and a name from a file
/// may hold them.
pub(crate) fn xml_chars(text: &str) -> String {
    text.chars()
        .map(|c| {
            let forbidden = (c.is_control() && !matches!(c, '\t' | '\n' | '\r'))
                || matches!(c, '\u{fffe}' | '\u{ffff}');
            if forbidden {
                char::REPLACEMENT_CHARACTER
            } else {
                c
            }
        })
        .collect()
}

/// Renders `figure` to `path`, as PNG or SVG according to its extension.
pub fn render(figure: &Figure, path: &Path) -> Result<(), PlotError> {
    let format = ImageFormat::from_path(path)?;
    figure.validate()?;
    font::ensure_registered()?;
    let size = picture_size(figure.panels.len());
    let bytes = match format {
        ImageFormat::Svg => {
            let mut svg = String::new();
            draw_into(SVGBackend::with_string(&mut svg, size), figure, path)?;
            xml_chars(&svg).into_bytes()
        }
        ImageFormat::Png => {
            let mut rgb = vec![0u8; size.0 as usize * size.1 as usize * 3];
            draw_into(BitMapBackend::with_buffer(&mut rgb, size), figure, path)?;
            encode_png(&rgb, size, path)?
        }
    };
    std::fs::write(path, bytes).map_err(|source| PlotError::Write {
        path: path.to_owned(),
        source,
    })
}

/// Pixel size of a picture of `panel_count` panels.
fn picture_size(panel_count: usize) -> (u32, u32) {
    let rows = panel_count.div_ceil(COLUMNS) as u32;
    (WIDTH_PX, TITLE_HEIGHT_PX + rows * ROW_HEIGHT_PX)
}

fn encode_png(rgb: &[u8], (width, height): (u32, u32), path: &Path) -> Result<Vec<u8>, PlotError> {
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(rgb, width, height, image::ColorType::Rgb8)
        .map_err(|source| PlotError::Encode {
            path: path.to_owned(),
            source,
        })?;
    Ok(png)
}

/// Draws the figure on `backend` and flushes it into the backend's buffer.
fn draw_into<DB: DrawingBackend>(
    backend: DB,
    figure: &Figure,
    path: &Path,
) -> Result<(), PlotError> {
    let draw_error = |reason: String| PlotError::Draw {
        path: path.to_owned(),
        reason,
    };
    let root = backend.into_drawing_area();
    draw_figure(&root, figure).map_err(|e| draw_error(e.to_string()))?;
    root.present().map_err(|e| draw_error(e.to_string()))
}

type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

fn draw_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    figure: &Figure,
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let (title_band, body) = root.split_vertically(TITLE_HEIGHT_PX);
    title_band.titled(&figure.title, (FAMILY, FIGURE_TITLE_PT).into_font())?;
    let rows = figure.panels.len().div_ceil(COLUMNS);
    for (area, panel) in body
        .split_evenly((rows, COLUMNS))
        .iter()
        .zip(&figure.panels)
    {
        draw_panel(area, panel, figure)?;
    }
    Ok(())
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    figure: &Figure,
) -> DrawResult<DB> {
    let x_range = match figure.time_s {
        Some((lo, hi)) => lo..hi,
        None => axis_range(
            extent(panel.series.iter().flat_map(|s| s.t_s.iter().copied())),
            0.0,
        ),
    };
    // The y range of what is shown: the samples inside the time axis.
    let shown = |s: &'_ Series| {
        let x = x_range.clone();
        s.t_s
            .iter()
            .zip(&s.y)
            .filter(move |(t, _)| x.contains(t) || **t == x.end)
            .map(|(_, y)| *y)
            .collect::<Vec<f64>>()
    };
    let y_range = axis_range(
        extent(panel.series.iter().flat_map(shown)),
        Y_MARGIN_FRACTION,
    );
    let (x_ticks, y_ticks) = (
        TickFormat::for_range(&x_range),
        TickFormat::for_range(&y_range),
    );
    let mut chart = chart_on(area, &panel.title, x_range, y_range)?;
    chart
        .configure_mesh()
        .x_labels(MAX_TICKS)
        .y_labels(MAX_TICKS)
        .x_label_formatter(&|v| x_ticks.label(*v))
        .y_label_formatter(&|v| y_ticks.label(*v))
        // One light line between labelled ones: a finer grid is noise.
        .max_light_lines(1)
        .x_desc(panel.x_label.as_str())
        .y_desc(panel.y_label.as_str())
        .label_style((FAMILY, TICK_LABEL_PT))
        .axis_desc_style((FAMILY, AXIS_LABEL_PT))
        .bold_line_style(BLACK.mix(0.15))
        .light_line_style(BLACK.mix(0.05))
        .draw()?;
    for series in &panel.series {
        draw_series(&mut chart, series)?;
    }
    draw_marks(&mut chart, &figure.marks)?;
    if !panel.series.is_empty() {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.4))
            .label_font((FAMILY, LEGEND_PT))
            .draw()?;
    }
    Ok(())
}

type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A panel's chart: its caption, margins and label areas around the
/// plotting area.
fn chart_on<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    title: &str,
    x_range: Range<f64>,
    y_range: Range<f64>,
) -> Result<Chart<'a, DB>, DrawingAreaErrorKind<DB::ErrorType>> {
    ChartBuilder::on(area)
        .caption(title, (FAMILY, PANEL_TITLE_PT))
        .margin(PANEL_MARGIN_PX)
        .x_label_area_size(X_LABEL_AREA_PX)
        .y_label_area_size(Y_LABEL_AREA_PX)
        .build_cartesian_2d(x_range, y_range)
}

/// The width in pixels of a panel's plotting area in a picture of
/// `panel_count` panels: the pixel columns a line is thinned to
/// ([`super::decimate`], [`super::envelope`]). Laid out by plotters on an
/// empty SVG, so it is the width [`render`] draws into.
pub(crate) fn plot_columns(panel_count: usize) -> Result<usize, PlotError> {
    font::ensure_registered()?;
    let mut svg = String::new();
    let root = SVGBackend::with_string(&mut svg, picture_size(panel_count)).into_drawing_area();
    let (_, body) = root.split_vertically(TITLE_HEIGHT_PX);
    let rows = panel_count.max(1).div_ceil(COLUMNS);
    let areas = body.split_evenly((rows, COLUMNS));
    let chart = chart_on(&areas[0], "", 0.0..1.0, 0.0..1.0).map_err(|e| PlotError::Layout {
        reason: e.to_string(),
    })?;
    let columns = chart.plotting_area().dim_in_pixel().0 as usize;
    Ok(columns)
}

/// Draws one series as its plottable segments; the first (possibly empty)
/// segment carries the legend entry, so a run that diverged at once is
/// still listed.
fn draw_series<DB: DrawingBackend>(chart: &mut Chart<'_, DB>, series: &Series) -> DrawResult<DB> {
    let colour = run_colour(series.run);
    let style = colour.stroke_width(LINE_WIDTH_PX);
    let (x_range, y_range) = (chart.x_range(), chart.y_range());
    if series.style == LineStyle::Markers {
        // A dot is drawn at its whole pixel, so dots of one series on one
        // pixel are the same dot: each is drawn once. A sweep of 200,000
        // cases plotted against one axis makes some thousand, where every
        // case's dot made an SVG of 150 MB.
        let mut drawn = HashSet::new();
        let dots: Vec<_> = series
            .t_s
            .iter()
            .zip(&series.y)
            // Clipped to the plotting area like the lines.
            .filter(|(x, y)| {
                x.is_finite()
                    && y.is_finite()
                    && (x_range.start..=x_range.end).contains(*x)
                    && (y_range.start..=y_range.end).contains(*y)
            })
            .filter(|(&x, &y)| drawn.insert(chart.backend_coord(&(x, y))))
            .map(|(&x, &y)| Circle::new((x, y), LONE_SAMPLE_RADIUS_PX, style.filled()))
            .collect();
        chart
            .draw_series(dots)?
            .label(series.label.as_str())
            .legend(move |(x, y)| {
                Circle::new(
                    (x + LEGEND_LINE_PX / 2, y),
                    LONE_SAMPLE_RADIUS_PX,
                    style.filled(),
                )
            });
        return Ok(());
    }
    let columns = chart.plotting_area().dim_in_pixel().0 as usize;
    let mut segments = plottable_segments(&series.t_s, &series.y)
        .into_iter()
        .flat_map(|segment| clip_polyline(&segment, &x_range, &y_range))
        .map(|segment| decimate(segment, (x_range.start, x_range.end), columns));
    let first = segments.next().unwrap_or_default();
    let annotation = draw_segment(chart, first, series.style, style)?;
    annotation.label(series.label.as_str());
    match series.style {
        LineStyle::Solid => annotation
            .legend(move |(x, y)| PathElement::new([(x, y), (x + LEGEND_LINE_PX, y)], style)),
        LineStyle::Markers => unreachable!("markers are drawn above"),
        LineStyle::Dashed => annotation.legend(move |(x, y)| {
            DashedPathElement::new(
                [(x, y), (x + LEGEND_LINE_PX, y)],
                DASH_PX / 2 + 2,
                DASH_GAP_PX / 2,
                style,
            )
        }),
    };
    for segment in segments {
        draw_segment(chart, segment, series.style, style)?;
    }
    Ok(())
}

/// Marks: a dotted grey vertical line across the plotting area at each
/// mark's time inside the time axis, its label at the top.
fn draw_marks<DB: DrawingBackend>(chart: &mut Chart<'_, DB>, marks: &[Mark]) -> DrawResult<DB> {
    let (x, y) = (chart.x_range(), chart.y_range());
    let colour = BLACK.mix(0.55);
    for mark in marks.iter().filter(|m| x.contains(&m.t_s)) {
        chart.draw_series(std::iter::once(DashedPathElement::new(
            [(mark.t_s, y.start), (mark.t_s, y.end)],
            MARK_DASH_PX,
            MARK_DASH_PX,
            colour.stroke_width(1),
        )))?;
        chart.draw_series(std::iter::once(Text::new(
            mark.label.clone(),
            (mark.t_s, y.end),
            (FAMILY, MARK_LABEL_PT).into_font().color(&colour),
        )))?;
    }
    Ok(())
}

/// Draws one unbroken run of samples. A lone sample (e.g. between two NaNs)
/// has no line to draw, so it gets a dot.
fn draw_segment<'c, 'a, DB: DrawingBackend>(
    chart: &'c mut Chart<'a, DB>,
    points: Vec<(f64, f64)>,
    line: LineStyle,
    style: ShapeStyle,
) -> Result<&'c mut SeriesAnno<'a, DB>, DrawingAreaErrorKind<DB::ErrorType>> {
    if let [point] = points[..] {
        return chart.draw_series(std::iter::once(Circle::new(
            point,
            LONE_SAMPLE_RADIUS_PX,
            style.filled(),
        )));
    }
    match line {
        LineStyle::Solid => chart.draw_series(LineSeries::new(points, style)),
        LineStyle::Dashed => {
            chart.draw_series(DashedLineSeries::new(points, DASH_PX, DASH_GAP_PX, style))
        }
        LineStyle::Markers => unreachable!("markers are drawn by draw_series"),
    }
}
