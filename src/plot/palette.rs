//! Run colours: one colour per run, shared by its solid and dashed lines.
//!
//! The Okabe–Ito palette is distinguishable under the common colour-vision
//! deficiencies; its yellow is left out because it vanishes on white.

use plotters::style::RGBColor;

const OKABE_ITO: [RGBColor; 7] = [
    RGBColor(0x00, 0x72, 0xB2), // blue
    RGBColor(0xD5, 0x5E, 0x00), // vermillion
    RGBColor(0x00, 0x9E, 0x73), // bluish green
    RGBColor(0xCC, 0x79, 0xA7), // reddish purple
    RGBColor(0xE6, 0x9F, 0x00), // orange
    RGBColor(0x56, 0xB4, 0xE9), // sky blue
    RGBColor(0x00, 0x00, 0x00), // black
];

/// The colour of run number `run`; runs past the palette wrap around.
pub(crate) fn run_colour(run: usize) -> RGBColor {
    OKABE_ITO[run % OKABE_ITO.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn neighbouring_runs_differ_and_indices_wrap() {
        for run in 0..OKABE_ITO.len() - 1 {
            assert_ne!(run_colour(run), run_colour(run + 1));
        }
        assert_eq!(run_colour(OKABE_ITO.len()), run_colour(0));
    }
}
