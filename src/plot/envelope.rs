//! A long series thinned while it streams: its envelope per pixel column.
//!
//! [`super::decimate`] thins a line already in memory; a streamed log never
//! is. An [`Envelope`] takes the samples one by one and keeps, per pixel
//! column of the panel's time axis (the same columns as `decimate`'s), per
//! unbroken run of samples in it, six samples: the first and last to
//! arrive, the lowest and highest, the earliest and latest. So every
//! extreme a pixel can show survives — a spike of one frame among millions
//! is drawn — and the panel's axes, which come from the extremes, are
//! those of the whole series. Outside the time axis only the samples that
//! lines into the panel need are kept: the last one before it and the
//! first one after it.
//!
//! A non-plottable sample ([`super::segments`]) breaks the line, as in the
//! whole series: the envelope keeps the break. Within one pixel column at
//! most [`RUNS_PER_COLUMN`] runs are kept; later breaks in the same column
//! join its last run (a gap narrower than a pixel). So an envelope holds at
//! most `RUNS_PER_COLUMN × 6` samples per column plus two, whatever the
//! series' length. Samples out of time order are kept the same way, by
//! column, and drawn column by column.

use super::decimate::column_of;
use super::segments::is_plottable;

/// Unbroken runs of samples kept per pixel column (see the module doc).
pub(crate) const RUNS_PER_COLUMN: usize = 2;

/// Samples kept per run: first, last, lowest, highest, earliest, latest.
pub(crate) const SAMPLES_PER_RUN: usize = 6;

/// A sample with its place in the series.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Pick {
    index: u64,
    point: (f64, f64),
}

/// One unbroken run of samples inside one pixel column.
#[derive(Debug, Clone, Copy)]
struct Run {
    /// first, last, lowest, highest, earliest, latest.
    picks: [Pick; SAMPLES_PER_RUN],
    /// The line breaks between what is drawn before this run and it.
    broken_before: bool,
}

impl Run {
    fn new(pick: Pick, broken_before: bool) -> Self {
        Run {
            picks: [pick; SAMPLES_PER_RUN],
            broken_before,
        }
    }

    fn add(&mut self, pick: Pick) {
        let [_, last, low, high, early, late] = &mut self.picks;
        *last = pick;
        let (t, y) = pick.point;
        if y < low.point.1 {
            *low = pick;
        }
        if y > high.point.1 {
            *high = pick;
        }
        if t < early.point.0 {
            *early = pick;
        }
        if t > late.point.0 {
            *late = pick;
        }
    }

    /// The run's samples in the order they arrived, each once.
    fn points(&self) -> impl Iterator<Item = (f64, f64)> {
        let mut picks = self.picks;
        picks.sort_unstable_by_key(|p| p.index);
        let mut last_index = None;
        picks.into_iter().filter_map(move |p| {
            let fresh = last_index != Some(p.index);
            last_index = Some(p.index);
            fresh.then_some(p.point)
        })
    }
}

/// The envelope of one series on a time axis of `columns` pixel columns.
#[derive(Debug, Clone)]
pub(crate) struct Envelope {
    x: (f64, f64),
    columns: usize,
    cells: Vec<Vec<Run>>,
    /// The last plottable sample before the axis.
    before: Option<(f64, f64)>,
    /// The first plottable sample after the axis, and whether the line
    /// breaks before it.
    after: Option<((f64, f64), bool)>,
    /// A non-plottable sample came since the last plottable one.
    pending_break: bool,
    next_index: u64,
}

impl Envelope {
    /// An empty envelope over the time axis `x` (`x.0 < x.1`) of `columns`
    /// pixel columns.
    pub fn new(x: (f64, f64), columns: usize) -> Self {
        let columns = columns.max(1);
        Envelope {
            x,
            columns,
            cells: vec![Vec::new(); columns],
            before: None,
            after: None,
            pending_break: false,
            next_index: 0,
        }
    }

    pub fn observe(&mut self, t: f64, y: f64) {
        let index = self.next_index;
        self.next_index += 1;
        if !(is_plottable(t) && is_plottable(y)) {
            self.pending_break = true;
            return;
        }
        let broken = std::mem::take(&mut self.pending_break);
        let point = (t, y);
        if t < self.x.0 {
            self.before = Some(point);
        } else if t > self.x.1 {
            self.after.get_or_insert((point, broken));
        } else {
            let cell = &mut self.cells[column_of(t, self.x, self.columns)];
            let pick = Pick { index, point };
            let full = cell.len() >= RUNS_PER_COLUMN;
            match cell.last_mut() {
                Some(run) if !broken || full => run.add(pick),
                _ => cell.push(Run::new(pick, broken)),
            }
        }
    }

    /// The kept samples `(t_s, y)` in drawing order, a NaN sample where the
    /// line breaks.
    pub fn into_series(self) -> (Vec<f64>, Vec<f64>) {
        let mut points: Vec<(f64, f64)> = Vec::new();
        let gap = (f64::NAN, f64::NAN);
        points.extend(self.before);
        for run in self.cells.iter().flatten() {
            if run.broken_before && !points.is_empty() {
                points.push(gap);
            }
            points.extend(run.points());
        }
        if let Some((point, broken)) = self.after {
            if broken && !points.is_empty() {
                points.push(gap);
            }
            points.push(point);
        }
        points.into_iter().unzip()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plot::segments::plottable_segments;
    use proptest::prelude::*;

    fn envelope_of(samples: &[(f64, f64)], x: (f64, f64), columns: usize) -> (Vec<f64>, Vec<f64>) {
        let mut e = Envelope::new(x, columns);
        for &(t, y) in samples {
            e.observe(t, y);
        }
        e.into_series()
    }

    #[test]
    fn a_one_sample_spike_among_a_million_is_kept() {
        let mut samples: Vec<(f64, f64)> = (0..1_000_000).map(|i| (i as f64 * 1e-3, 0.0)).collect();
        samples[612_345].1 = -3.0;
        let (t, y) = envelope_of(&samples, (0.0, 1000.0), 600);
        assert!(t.len() <= 600 * RUNS_PER_COLUMN * SAMPLES_PER_RUN + 2);
        let at = y
            .iter()
            .position(|&v| v == -3.0)
            .expect("the spike is kept");
        assert_eq!(t[at], samples[612_345].0);
    }

    #[test]
    fn lines_into_the_panel_keep_their_outside_ends() {
        let samples = [(-2.0, 5.0), (-1.0, 4.0), (0.5, 1.0), (3.0, 2.0), (4.0, 9.0)];
        let (t, y) = envelope_of(&samples, (0.0, 2.0), 4);
        assert_eq!(t, [-1.0, 0.5, 3.0]);
        assert_eq!(y, [4.0, 1.0, 2.0]);
    }

    #[test]
    fn a_gap_over_columns_stays_a_gap() {
        let samples: Vec<(f64, f64)> = (0..1000)
            .map(|i| {
                let t = i as f64 * 0.01;
                (
                    t,
                    if (3.0..6.0).contains(&t) {
                        f64::NAN
                    } else {
                        1.0
                    },
                )
            })
            .collect();
        let (t, y) = envelope_of(&samples, (0.0, 10.0), 10);
        let segments = plottable_segments(&t, &y);
        assert_eq!(segments.len(), 2, "{segments:?}");
        assert!(segments[0].last().unwrap().0 < 3.0 && segments[1][0].0 >= 6.0);
    }

    proptest! {
        /// Whatever the series: the envelope is bounded by its columns, keeps
        /// the extremes of the time and value of the samples inside the axis,
        /// and keeps only samples of the series.
        #[test]
        fn the_envelope_is_bounded_and_keeps_the_extremes(
            ys in prop::collection::vec(
                prop_oneof![8 => -1e3f64..1e3, 1 => Just(f64::NAN)],
                1..3000,
            ),
            columns in 1usize..50,
            shuffle in any::<u64>(),
        ) {
            // Mostly in time order, some samples swapped.
            let mut t: Vec<f64> = (0..ys.len()).map(|i| i as f64).collect();
            let n = t.len();
            t.swap((shuffle as usize) % n, (shuffle as usize / 7) % n);
            let x = (0.1 * n as f64, 0.9 * n as f64);
            let samples: Vec<(f64, f64)> = t.iter().copied().zip(ys.iter().copied()).collect();
            let (et, ey) = envelope_of(&samples, x, columns);
            prop_assert!(et.len() <= columns * RUNS_PER_COLUMN * (SAMPLES_PER_RUN + 1) + 3);
            let inside = |(t, y): &(f64, f64)| t.is_finite() && y.is_finite() && *t >= x.0 && *t <= x.1;
            let kept: Vec<(f64, f64)> = et.iter().copied().zip(ey.iter().copied()).filter(inside).collect();
            let all: Vec<(f64, f64)> = samples.iter().copied().filter(inside).collect();
            prop_assert!(kept.iter().all(|p| all.contains(p)));
            let max_by = |v: &[(f64, f64)], f: fn(&(f64, f64)) -> f64| v.iter().map(f).fold(f64::NEG_INFINITY, f64::max);
            for f in [|p: &(f64, f64)| p.0, |p: &(f64, f64)| -p.0, |p: &(f64, f64)| p.1, |p: &(f64, f64)| -p.1] {
                prop_assert_eq!(max_by(&kept, f), max_by(&all, f));
            }
        }
    }
}
