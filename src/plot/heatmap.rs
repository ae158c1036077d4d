//! Grid figures: one coloured cell per (column, row) pair with its value
//! written in it, for envelopes over two swept parameters (`heli validate`:
//! speed × offset scale). Written as SVG text directly: a cell grid needs
//! rectangles and labels only.
//!
//! A numeric map is coloured on a linear scale from 0 to its `scale_max`
//! (values above are drawn at the top colour and keep their true label);
//! a categorical map colours each cell by its category.

use std::fmt::Write;
use std::path::Path;

use super::PlotError;

/// One cell's content.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// A number on the map's colour scale, with its label.
    Value(f64, String),
    /// A category (index into [`Heatmap::categories`]).
    Category(usize),
    /// Not measured (drawn grey, labelled "-").
    Empty,
}

/// The figure: columns left to right, rows bottom to top.
#[derive(Debug, Clone, PartialEq)]
pub struct Heatmap {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub columns: Vec<String>,
    pub rows: Vec<String>,
    /// `cells[row][column]`.
    pub cells: Vec<Vec<Cell>>,
    /// The numeric scale's top (for [`Cell::Value`]).
    pub scale_max: f64,
    /// Category names and their fill colours (`#rrggbb`).
    pub categories: Vec<(String, String)>,
}

const CELL_W: usize = 90;
const CELL_H: usize = 44;
const LEFT: usize = 110;
const TOP: usize = 60;
const BOTTOM: usize = 70;
const LEGEND_W: usize = 190;
const EMPTY_FILL: &str = "#d9d9d9";

/// Colour stops of the numeric scale (low → high): pale yellow to dark red,
/// readable with black or white labels as [`label_colour`] picks.
const STOPS: [(f64, [u8; 3]); 4] = [
    (0.0, [255, 255, 204]),
    (0.33, [253, 174, 97]),
    (0.66, [240, 59, 32]),
    (1.0, [128, 0, 38]),
];

fn scale_colour(v: f64, max: f64) -> [u8; 3] {
    let f = if max > 0.0 && v.is_finite() {
        (v / max).clamp(0.0, 1.0)
    } else {
        1.0
    };
    let i = STOPS
        .iter()
        .rposition(|(s, _)| *s <= f)
        .unwrap_or(0)
        .min(STOPS.len() - 2);
    let ((s0, c0), (s1, c1)) = (STOPS[i], STOPS[i + 1]);
    let w = ((f - s0) / (s1 - s0)).clamp(0.0, 1.0);
    let mix = |a: u8, b: u8| (f64::from(a) + w * (f64::from(b) - f64::from(a))).round() as u8;
    [mix(c0[0], c1[0]), mix(c0[1], c1[1]), mix(c0[2], c1[2])]
}

fn hex(c: [u8; 3]) -> String {
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

/// Black on light fills, white on dark ones (relative luminance 0.5).
fn label_colour(fill: &str) -> &'static str {
    let v = u32::from_str_radix(fill.trim_start_matches('#'), 16).unwrap_or(0xffffff);
    let (r, g, b) = ((v >> 16) & 255, (v >> 8) & 255, v & 255);
    let luminance = 0.2126 * f64::from(r) + 0.7152 * f64::from(g) + 0.0722 * f64::from(b);
    if luminance > 128.0 {
        "#000"
    } else {
        "#fff"
    }
}

fn escape(s: &str) -> String {
    super::render::xml_chars(s)
        .replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

impl Heatmap {
    /// The SVG text.
    pub fn to_svg(&self) -> Result<String, PlotError> {
        if self.cells.len() != self.rows.len()
            || self.cells.iter().any(|r| r.len() != self.columns.len())
        {
            return Err(PlotError::GridShape {
                title: self.title.clone(),
                rows: self.rows.len(),
                columns: self.columns.len(),
            });
        }
        let (nc, nr) = (self.columns.len(), self.rows.len());
        let width = LEFT + nc * CELL_W + LEGEND_W;
        let height = TOP + nr * CELL_H + BOTTOM;
        let mut s = String::new();
        let _ = writeln!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" font-family="sans-serif" font-size="13">"#
        );
        let _ = writeln!(
            s,
            r#"<rect width="{width}" height="{height}" fill="white"/>"#
        );
        let _ = writeln!(
            s,
            r#"<text x="{}" y="28" font-size="17" text-anchor="middle">{}</text>"#,
            LEFT + nc * CELL_W / 2,
            escape(&self.title)
        );
        for (r, row) in self.cells.iter().enumerate() {
            // Row 0 at the bottom.
            let y = TOP + (nr - 1 - r) * CELL_H;
            let _ = writeln!(
                s,
                r#"<text x="{}" y="{}" text-anchor="end">{}</text>"#,
                LEFT - 8,
                y + CELL_H / 2 + 5,
                escape(&self.rows[r])
            );
            for (c, cell) in row.iter().enumerate() {
                let x = LEFT + c * CELL_W;
                let (fill, label) = match cell {
                    Cell::Value(v, label) => (hex(scale_colour(*v, self.scale_max)), label.clone()),
                    Cell::Category(i) => match self.categories.get(*i) {
                        Some((name, colour)) => (colour.clone(), name.clone()),
                        None => (EMPTY_FILL.to_string(), "?".to_string()),
                    },
                    Cell::Empty => (EMPTY_FILL.to_string(), "-".to_string()),
                };
                let _ = writeln!(
                    s,
                    r#"<rect x="{x}" y="{y}" width="{CELL_W}" height="{CELL_H}" fill="{fill}" stroke="white"/><text x="{}" y="{}" text-anchor="middle" fill="{}">{}</text>"#,
                    x + CELL_W / 2,
                    y + CELL_H / 2 + 5,
                    label_colour(&fill),
                    escape(&label)
                );
            }
        }
        let base = TOP + nr * CELL_H;
        for (c, name) in self.columns.iter().enumerate() {
            let _ = writeln!(
                s,
                r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
                LEFT + c * CELL_W + CELL_W / 2,
                base + 20,
                escape(name)
            );
        }
        let _ = writeln!(
            s,
            r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
            LEFT + nc * CELL_W / 2,
            base + 50,
            escape(&self.x_label)
        );
        let _ = writeln!(
            s,
            r#"<text x="20" y="{}" text-anchor="middle" transform="rotate(-90 20 {})">{}</text>"#,
            TOP + nr * CELL_H / 2,
            TOP + nr * CELL_H / 2,
            escape(&self.y_label)
        );
        let lx = LEFT + nc * CELL_W + 24;
        if self.categories.is_empty() {
            for (i, f) in [1.0, 0.75, 0.5, 0.25, 0.0].iter().enumerate() {
                let fill = hex(scale_colour(f * self.scale_max, self.scale_max));
                let y = TOP + i * 24;
                let _ = writeln!(
                    s,
                    r#"<rect x="{lx}" y="{y}" width="20" height="20" fill="{fill}"/><text x="{}" y="{}">{}{:.3}</text>"#,
                    lx + 28,
                    y + 15,
                    if *f == 1.0 { "≥ " } else { "" },
                    f * self.scale_max
                );
            }
        } else {
            for (i, (name, colour)) in self.categories.iter().enumerate() {
                let y = TOP + i * 24;
                let _ = writeln!(
                    s,
                    r#"<rect x="{lx}" y="{y}" width="20" height="20" fill="{colour}"/><text x="{}" y="{}">{}</text>"#,
                    lx + 28,
                    y + 15,
                    escape(name)
                );
            }
        }
        s.push_str("</svg>\n");
        Ok(s)
    }

    /// Writes the SVG to `path`.
    pub fn write(&self, path: &Path) -> Result<(), PlotError> {
        let svg = self.to_svg()?;
        std::fs::write(path, svg).map_err(|source| PlotError::Write {
            path: path.to_path_buf(),
            source,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(cells: Vec<Vec<Cell>>) -> Heatmap {
        Heatmap {
            title: "NRMSE <u>".into(),
            x_label: "speed".into(),
            y_label: "scale".into(),
            columns: vec!["4".into(), "6".into()],
            rows: vec!["0.01".into()],
            cells,
            scale_max: 0.1,
            categories: vec![],
        }
    }

    #[test]
    fn cells_are_coloured_on_the_scale_and_labelled() {
        let svg = map(vec![vec![
            Cell::Value(0.0, "0.000".into()),
            Cell::Value(0.5, "0.500".into()),
        ]])
        .to_svg()
        .unwrap();
        // Bottom of the scale and beyond its top.
        assert!(svg.contains("#ffffcc"), "{svg}");
        assert!(svg.contains("#800026"), "{svg}");
        assert!(svg.contains(">0.500<"));
        assert!(svg.contains("NRMSE &lt;u&gt;"));
    }

    #[test]
    fn a_ragged_grid_is_an_error() {
        let e = map(vec![vec![Cell::Empty]]).to_svg().unwrap_err();
        assert!(e.to_string().contains("1 rows × 2 columns"), "{e}");
    }

    #[test]
    fn scale_midpoints_interpolate() {
        // Half way between the stops at 0.33 and 0.66.
        // (253, 174, 97) and (240, 59, 32) averaged, ±1 for the rounding
        // of a weight that is 0.5 only up to rounding.
        let c = scale_colour(0.495, 1.0);
        for (got, want) in c.iter().zip([246.5, 116.5, 64.5]) {
            assert!((f64::from(*got) - want).abs() <= 0.5 + 1e-9, "{c:?}");
        }
        assert_eq!(label_colour("#ffffcc"), "#000");
        assert_eq!(label_colour("#800026"), "#fff");
    }
}
