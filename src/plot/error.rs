//! The errors of building and rendering a figure.

use crate::log::LogError;
use std::path::PathBuf;

/// Why a figure could not be rendered. Every variant names the offending
/// input so the message alone is enough to fix the call.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The output path's extension picks no image format we write.
    #[error("cannot render to {path:?}: unknown image extension {extension:?} (use .png or .svg)")]
    UnsupportedExtension { path: PathBuf, extension: String },

    /// A figure without panels would be an empty picture: almost certainly a
    /// caller bug (e.g. a log with none of the expected channels).
    #[error("figure {title:?} has no panels to draw")]
    NoPanels { title: String },

    /// The picture grows with the panel count; past the cap it is no longer
    /// readable and the bitmap would take hundreds of megabytes.
    #[error("figure {title:?} has {count} panels; at most {max} fit in one readable picture")]
    TooManyPanels {
        title: String,
        count: usize,
        max: usize,
    },

    /// The time axis must be a finite, non-empty interval.
    #[error("time range {lo} s to {hi} s is not a finite interval with start < end")]
    BadTimeRange { lo: f64, hi: f64 },

    /// A series' time and value vectors must pair sample by sample.
    #[error("series {series:?} in panel {panel:?} has {t_len} time samples but {y_len} values")]
    LengthMismatch {
        panel: String,
        series: String,
        t_len: usize,
        y_len: usize,
    },

    /// The embedded font failed to parse: a broken build, not a user error.
    #[error("the embedded font {name} could not be loaded")]
    Font { name: &'static str },

    /// plotters reported a failure while drawing into the in-memory canvas.
    #[error("drawing {path:?} failed: {reason}")]
    Draw { path: PathBuf, reason: String },

    /// plotters could not lay out a panel (to find its width in pixels).
    #[error("laying out the panels failed: {reason}")]
    Layout { reason: String },

    /// A log could not be read (see [`LogError`] for the damage).
    #[error(transparent)]
    Log(#[from] LogError),

    /// A log read twice (once to find the axes, once to draw) changed in
    /// between.
    #[error("{path:?} changed while it was being plotted: {what}")]
    Changed { path: PathBuf, what: String },

    /// A command's per-frame trim pairs `/actuators` frame k with
    /// `/controller` frame k; one ran too far ahead of the other to pair in
    /// bounded memory (heli's logs interleave them frame by frame).
    #[error("{path:?}: /actuators and /controller are more than {lead_frames} frames apart; they cannot be paired in bounded memory")]
    TooFarApart { path: PathBuf, lead_frames: usize },

    /// The PNG encoder rejected the canvas.
    #[error("encoding {path:?} as PNG failed: {source}")]
    Encode {
        path: PathBuf,
        source: image::ImageError,
    },

    /// A grid figure's cells do not fill its rows × columns.
    #[error("grid figure {title:?}: the cells do not form {rows} rows × {columns} columns")]
    GridShape {
        title: String,
        rows: usize,
        columns: usize,
    },

    /// The finished image could not be written to disk.
    #[error("writing {path:?} failed: {source}")]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
}
