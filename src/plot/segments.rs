//! Which samples of a series can be drawn, and where its line breaks.
//!
//! A diverged run logs NaN or huge values; drawing them would either crash
//! the axis arithmetic or squash every other run into a flat line. Such a
//! sample is skipped and the line is broken there, so the plot shows a gap
//! exactly where the data stops making sense.

/// Magnitude past which a sample is treated like NaN. Far above any physical
/// state of this plant, and far enough below `f64::MAX` that axis spans and
/// margins computed from plottable values never overflow.
pub(crate) const PLOTTABLE_LIMIT: f64 = 1e150;

/// Whether a single coordinate can be placed on an axis.
pub(crate) fn is_plottable(v: f64) -> bool {
    v.is_finite() && v.abs() <= PLOTTABLE_LIMIT
}

/// Splits paired samples into maximal runs of plottable `(t, y)` points.
/// Pairs beyond the shorter of the two slices are ignored (the figure
/// validation rejects unequal lengths before drawing).
pub(crate) fn plottable_segments(t_s: &[f64], y: &[f64]) -> Vec<Vec<(f64, f64)>> {
    let mut segments = Vec::new();
    let mut current = Vec::new();
    for (&t, &v) in t_s.iter().zip(y) {
        if is_plottable(t) && is_plottable(v) {
            current.push((t, v));
        } else if !current.is_empty() {
            segments.push(std::mem::take(&mut current));
        }
    }
    if !current.is_empty() {
        segments.push(current);
    }
    segments
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn nan_and_huge_values_break_the_line() {
        let t = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0];
        let y = [1.0, 2.0, f64::NAN, 3.0, 1e200, f64::INFINITY, 4.0];
        let segments = plottable_segments(&t, &y);
        assert_eq!(
            segments,
            vec![
                vec![(0.0, 1.0), (1.0, 2.0)],
                vec![(3.0, 3.0)],
                vec![(6.0, 4.0)]
            ]
        );
    }

    #[test]
    fn a_non_finite_time_breaks_the_line_too() {
        let segments = plottable_segments(&[0.0, f64::NAN, 2.0], &[1.0, 1.0, 1.0]);
        assert_eq!(segments, vec![vec![(0.0, 1.0)], vec![(2.0, 1.0)]]);
    }

    #[test]
    fn empty_and_all_nan_series_have_no_segments() {
        assert!(plottable_segments(&[], &[]).is_empty());
        assert!(plottable_segments(&[0.0, 1.0], &[f64::NAN, f64::NAN]).is_empty());
    }

    proptest! {
        /// Segmentation keeps every plottable sample, in order, and nothing else.
        #[test]
        fn segments_are_exactly_the_plottable_samples(
            samples in prop::collection::vec(
                prop_oneof![4 => -1e3f64..1e3, 1 => Just(f64::NAN), 1 => Just(f64::NEG_INFINITY)],
                0..60,
            )
        ) {
            let t: Vec<f64> = (0..samples.len()).map(|i| i as f64).collect();
            let flattened: Vec<(f64, f64)> = plottable_segments(&t, &samples).concat();
            let expected: Vec<(f64, f64)> =
                t.iter().copied().zip(samples.iter().copied()).filter(|&(_, v)| is_plottable(v)).collect();
            prop_assert_eq!(flattened, expected);
        }
    }
}
