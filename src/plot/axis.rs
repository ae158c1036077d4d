//! Automatic axes: ranges that are always finite, non-empty and padded, and
//! tick labels as short as the tick spacing allows.
//!
//! plotters needs `lo < hi` with both finite; a flat series (a state that
//! stays at trim), an empty one, or a single sample must still give an axis
//! a reader can make sense of. Its default labels print rounding noise as
//! `-0.0`; ours do not.

use std::ops::Range;

use super::segments::is_plottable;

/// Fraction of the data span added above and below the data on a y axis, so
/// that extremes do not sit on the frame.
pub(crate) const Y_MARGIN_FRACTION: f64 = 0.05;

/// Half-width of the axis around a flat series at zero (no scale to borrow).
const FLAT_ZERO_HALF_WIDTH: f64 = 1.0;

/// Half-width of the axis around a flat non-zero series, relative to its value.
const FLAT_RELATIVE_HALF_WIDTH: f64 = 0.1;

/// A span smaller than this fraction of the values' magnitude is rounding
/// noise around a constant: the tick labels could not tell its ends apart.
const FLAT_RELATIVE_SPAN: f64 = 1e-9;

/// Values all smaller than this are zero for plotting purposes: a span of
/// subnormal numbers breaks tick arithmetic and means nothing to a reader.
const NEGLIGIBLE_MAGNITUDE: f64 = 1e-150;

/// Axis used when a panel has no plottable sample at all.
const EMPTY_AXIS: Range<f64> = 0.0..1.0;

/// The smallest and largest plottable values, or `None` if there are none.
pub(crate) fn extent(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .into_iter()
        .filter(|v| is_plottable(*v))
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// The axis range for data spanning `extent`, widened by `margin_fraction`
/// of the span on each side.
pub(crate) fn axis_range(extent: Option<(f64, f64)>, margin_fraction: f64) -> Range<f64> {
    let Some((lo, hi)) = extent else {
        return EMPTY_AXIS;
    };
    let magnitude = lo.abs().max(hi.abs());
    if magnitude < NEGLIGIBLE_MAGNITUDE {
        return -FLAT_ZERO_HALF_WIDTH..FLAT_ZERO_HALF_WIDTH;
    }
    if hi - lo <= FLAT_RELATIVE_SPAN * magnitude {
        let centre = 0.5 * (lo + hi);
        let half_width = FLAT_RELATIVE_HALF_WIDTH * magnitude;
        return (centre - half_width)..(centre + half_width);
    }
    let margin = margin_fraction * (hi - lo);
    (lo - margin)..(hi + margin)
}

/// Most tick labels per axis. plotters picks a 1-2-5 step that yields at
/// most this many ticks, so `span / MAX_TICKS` bounds the step from below.
pub(crate) const MAX_TICKS: usize = 10;

/// Longest fixed-point label magnitude before switching to `1.2e5` notation.
const FIXED_POINT_LIMIT: f64 = 1e5;
/// Finest tick step written in fixed point before switching to `1.2e-5`.
const FIXED_POINT_FINEST_STEP: f64 = 1e-4;
/// Digits after the point never needed beyond this (`f64` has ~16).
const MAX_DECIMALS: usize = 12;

/// How the tick labels of one axis are written: just enough digits to tell
/// neighbouring ticks apart.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum TickFormat {
    Fixed { decimals: usize },
    Scientific { decimals: usize },
}

impl TickFormat {
    /// The format for an axis spanning `range` with at most [`MAX_TICKS`] ticks.
    pub(crate) fn for_range(range: &Range<f64>) -> Self {
        let step = (range.end - range.start) / MAX_TICKS as f64;
        let magnitude = range.start.abs().max(range.end.abs());
        let digits_below =
            |scale: f64| ((scale / step).log10().ceil().max(0.0) as usize).min(MAX_DECIMALS);
        if magnitude >= FIXED_POINT_LIMIT || step < FIXED_POINT_FINEST_STEP {
            Self::Scientific {
                decimals: digits_below(magnitude),
            }
        } else {
            Self::Fixed {
                decimals: digits_below(1.0),
            }
        }
    }

    pub(crate) fn label(&self, v: f64) -> String {
        let text = match *self {
            Self::Fixed { decimals } => format!("{v:.decimals$}"),
            Self::Scientific { decimals } => format!("{v:.decimals$e}"),
        };
        // A tick a rounding error below zero would print as "-0.0".
        match text.strip_prefix('-') {
            Some(rest)
                if rest
                    .chars()
                    .take_while(|c| *c != 'e')
                    .all(|c| c == '0' || c == '.') =>
            {
                rest.to_owned()
            }
            _ => text,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::segments::PLOTTABLE_LIMIT;
    use proptest::prelude::*;

    #[test]
    fn empty_data_gets_the_unit_axis() {
        assert_eq!(axis_range(extent([]), Y_MARGIN_FRACTION), EMPTY_AXIS);
        assert_eq!(
            axis_range(extent([f64::NAN, f64::INFINITY]), Y_MARGIN_FRACTION),
            EMPTY_AXIS
        );
    }

    #[test]
    fn flat_data_is_centred_in_a_visible_window() {
        assert_eq!(axis_range(extent([0.0, 0.0]), Y_MARGIN_FRACTION), -1.0..1.0);
        let r = axis_range(extent([5.0; 3]), Y_MARGIN_FRACTION);
        assert!(
            (r.start - 4.5).abs() < 1e-12 && (r.end - 5.5).abs() < 1e-12,
            "{r:?}"
        );
    }

    #[test]
    fn margin_is_a_fraction_of_the_span() {
        // Span 10, 5 % margin: 0.5 on each side.
        let r = axis_range(extent([-2.0, 8.0, f64::NAN]), Y_MARGIN_FRACTION);
        assert!(
            (r.start + 2.5).abs() < 1e-12 && (r.end - 8.5).abs() < 1e-12,
            "{r:?}"
        );
    }

    #[test]
    fn tick_labels_use_the_digits_the_step_needs() {
        // Span 7 over at most 10 ticks: step >= 0.7, one decimal suffices.
        let u = TickFormat::for_range(&(-2.3..4.7));
        assert_eq!(u, TickFormat::Fixed { decimals: 1 });
        assert_eq!(u.label(-1.0e-17), "0.0");
        assert_eq!(u.label(-0.5), "-0.5");
        // Span 0.02: step >= 0.002, three decimals.
        assert_eq!(TickFormat::for_range(&(0.09..0.11)).label(0.092), "0.092");
        // Long runs and a diverged state switch to scientific notation.
        let big = TickFormat::for_range(&(0.0..2e12));
        assert_eq!(big.label(1.2e12), "1.2e12");
        assert_eq!(big.label(-0.0), "0.0e0");
        assert_eq!(TickFormat::for_range(&(0.0..1e-5)).label(4e-6), "4.0e-6");
    }

    proptest! {
        /// Whatever the data, the axis is finite, non-empty and holds every
        /// plottable sample.
        #[test]
        fn axis_is_finite_nonempty_and_covers_the_data(
            values in prop::collection::vec(
                prop_oneof![
                    4 => -1e3f64..1e3,
                    1 => -PLOTTABLE_LIMIT..PLOTTABLE_LIMIT,
                    1 => Just(f64::NAN),
                    1 => Just(7.25),
                    1 => -1e-300f64..1e-300,
                ],
                0..40,
            ),
            margin in 0.0f64..0.2,
        ) {
            let r = axis_range(extent(values.iter().copied()), margin);
            prop_assert!(r.start.is_finite() && r.end.is_finite());
            prop_assert!(r.start < r.end, "{:?}", r);
            for v in values.into_iter().filter(|v| is_plottable(*v)) {
                prop_assert!(r.start <= v && v <= r.end, "{} outside {:?}", v, r);
            }
        }
    }
}
