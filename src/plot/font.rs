//! The font embedded in the binary for every text on a figure.
//!
//! plotters' `ab_glyph` text support never looks at system fonts, so the
//! picture renders identically on a bare machine. DejaVu Sans (licence in
//! `assets/fonts/DejaVuSans-LICENSE.txt`, redistribution allowed) covers the
//! Greek letters of the state names (θ, δ).

use std::sync::OnceLock;

use plotters::style::{register_font, FontStyle};

use super::PlotError;

/// The family name text styles ask for. Registering our font under the
/// generic CSS name keeps an SVG meaningful in viewers that do not have it.
pub(crate) const FAMILY: &str = "sans-serif";

const FONT_NAME: &str = "DejaVuSans.ttf";
static FONT_BYTES: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

/// Registers the embedded font with plotters once per process; later calls
/// return the first outcome.
pub(crate) fn ensure_registered() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok =
        *REGISTERED.get_or_init(|| register_font(FAMILY, FontStyle::Normal, FONT_BYTES).is_ok());
    if ok {
        Ok(())
    } else {
        Err(PlotError::Font { name: FONT_NAME })
    }
}
