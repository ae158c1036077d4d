//! Time-history figures of a run: the data model and its PNG/SVG rendering.
//!
//! This module owns how a run *looks* on paper: a [`Figure`] of [`Panel`]s
//! of [`Series`], and [`render`] draws it. Only [`runs`], [`stream`] and
//! `source` know where the numbers come from (a run log read by
//! [`crate::log`]); the rest knows nothing of MCAP or the simulation.
//!
//! The default picture is the paper's Figures 3–5 folded into one grid
//! ([`PAPER_PANELS`]): the five states and the two rotor commands, JSBSim
//! solid and the linear prediction dashed, one colour per run.
//!
//! [`stream`] builds the same figure as [`runs::figure`] from logs read
//! from disk in memory bounded by the picture, not by the logs' length.
//!
//! [`heatmap`] draws grid figures (a value per cell of two swept
//! parameters) as SVG.

mod axis;
mod clip;
mod decimate;
mod envelope;
mod error;
mod figure;
mod font;
pub mod heatmap;
mod palette;
mod render;
mod segments;
mod settle;
mod source;

pub mod runs;
pub mod stream;

pub use error::PlotError;
pub use figure::{
    Figure, LineStyle, Mark, Panel, PanelSpec, Series, MAX_PANELS, PAPER_PANELS, TIME_LABEL,
};
pub use render::{render, ImageFormat};
