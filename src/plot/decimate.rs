//! Thinning a long line to what the pixels can show.
//!
//! A 60 s run at 1000 frames/s has 60,000 samples per line, some 50 per
//! pixel column of a panel. Drawing them all makes an SVG of many megabytes
//! that looks the same as one drawn from each column's extremes. Per column
//! we keep the first, lowest, highest and last sample, in time order — the
//! standard min/max decimation, which keeps every peak a pixel can show.

/// Lines with at most this many samples per pixel column are drawn as they
/// are: thinning would save little.
pub(crate) const SAMPLES_PER_COLUMN_KEPT: usize = 4;

/// Thins `points` (finite, in time order) to at most 4 per pixel column of
/// a plot `columns` pixels wide spanning `x_lo..x_hi`. Points out of time
/// order are still drawn faithfully, only thinned less: columns are taken
/// over consecutive points.
pub(crate) fn decimate(
    points: Vec<(f64, f64)>,
    (x_lo, x_hi): (f64, f64),
    columns: usize,
) -> Vec<(f64, f64)> {
    let columns = columns.max(1);
    if points.len() <= SAMPLES_PER_COLUMN_KEPT * columns || x_hi <= x_lo {
        return points;
    }
    let column_of = |x: f64| column_of(x, (x_lo, x_hi), columns);
    let mut kept = Vec::with_capacity(SAMPLES_PER_COLUMN_KEPT * columns);
    let mut start = 0;
    while start < points.len() {
        let column = column_of(points[start].0);
        let end = start
            + points[start..]
                .iter()
                .take_while(|p| column_of(p.0) == column)
                .count();
        keep_extremes(&points[start..end], start, &mut kept);
        start = end;
    }
    kept.sort_unstable_by_key(|&(index, _)| index);
    kept.dedup_by_key(|&mut (index, _)| index);
    kept.into_iter().map(|(_, p)| p).collect()
}

/// The pixel column (of `columns` spanning `x_lo..x_hi`, `x_lo < x_hi`)
/// holding `x`; points left or right of the span fall in the end columns.
pub(crate) fn column_of(x: f64, (x_lo, x_hi): (f64, f64), columns: usize) -> usize {
    (((x - x_lo) / (x_hi - x_lo) * columns as f64)
        .floor()
        .max(0.0) as usize)
        .min(columns.max(1) - 1)
}

/// Pushes the first, lowest, highest and last point of one column, tagged
/// with their index in the whole line so the caller can restore time order.
fn keep_extremes(column: &[(f64, f64)], offset: usize, kept: &mut Vec<(usize, (f64, f64))>) {
    let by_y = |a: &(usize, &(f64, f64)), b: &(usize, &(f64, f64))| a.1 .1.total_cmp(&b.1 .1);
    let indexed = || column.iter().enumerate();
    let picks = [
        Some(0),
        indexed().min_by(by_y).map(|(i, _)| i),
        indexed().max_by(by_y).map(|(i, _)| i),
        column.len().checked_sub(1),
    ];
    kept.extend(picks.into_iter().flatten().map(|i| (offset + i, column[i])));
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn short_lines_are_untouched() {
        let points: Vec<_> = (0..40).map(|i| (i as f64, (i * i) as f64)).collect();
        assert_eq!(decimate(points.clone(), (0.0, 39.0), 10), points);
    }

    #[test]
    fn a_spike_inside_a_column_survives() {
        let mut points: Vec<_> = (0..10_000).map(|i| (i as f64 * 1e-3, 0.0)).collect();
        points[5_003].1 = 7.0;
        let thinned = decimate(points, (0.0, 10.0), 100);
        assert!(thinned.len() <= 4 * 100);
        assert!(thinned.contains(&(5.003, 7.0)));
    }

    proptest! {
        /// The result is an in-order subset of the input that keeps both ends
        /// and the overall extremes, with at most 4 points per column.
        #[test]
        fn thinning_keeps_order_ends_and_extremes(
            ys in prop::collection::vec(-1e3f64..1e3, 1..3000),
            columns in 1usize..200,
        ) {
            let points: Vec<(f64, f64)> = ys.iter().enumerate().map(|(i, &y)| (i as f64, y)).collect();
            let x_hi = (points.len() - 1) as f64;
            let thinned = decimate(points.clone(), (0.0, x_hi), columns);
            prop_assert!(thinned.len() <= points.len().max(4 * columns));
            prop_assert_eq!(thinned.first(), points.first());
            prop_assert_eq!(thinned.last(), points.last());
            prop_assert!(thinned.windows(2).all(|w| w[0].0 < w[1].0));
            prop_assert!(thinned.iter().all(|p| points[p.0 as usize] == *p));
            let max = |v: &[(f64, f64)]| v.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
            let min = |v: &[(f64, f64)]| v.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
            prop_assert_eq!(max(&thinned), max(&points));
            prop_assert_eq!(min(&thinned), min(&points));
        }
    }
}
