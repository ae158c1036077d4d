//! A series' time extent and settling time, accumulated sample by sample.
//!
//! The settling time (the last time a sample is outside
//! [`SETTLE_FRACTION`] of the series' largest excursion from its final
//! value) needs the final value and the largest excursion before the
//! samples can be judged, so it takes two passes over the samples:
//! [`SeriesStats`] (count, time extent, final value, value extent: O(1)
//! memory), then [`Settling`] with the band the first pass gives. The
//! largest excursion is `max(y_max − last, last − y_min)`, which is the
//! largest `|y − last|` exactly: rounding is monotone and symmetric. A
//! whole series in memory ([`super::runs::figure`]) and a streamed log
//! ([`super::stream`]) go through the same two accumulators.

use super::axis::extent;

/// A series has settled once it stays within this fraction of its largest
/// excursion from its final value (the 2 % band of a settling time).
pub const SETTLE_FRACTION: f64 = 0.02;

/// What one pass over a series' samples learns.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct SeriesStats {
    /// Samples seen, plottable or not.
    pub samples: usize,
    /// The smallest and largest finite time (the automatic time axis).
    pub t_finite: Option<(f64, f64)>,
    /// The smallest and largest plottable time (a panel's x axis when the
    /// figure has no time axis).
    pub t_plottable: Option<(f64, f64)>,
    /// The time of the first sample finite in both time and value.
    first_t: Option<f64>,
    /// The value of the last such sample.
    last_y: f64,
    /// The smallest and largest value of those samples.
    y_range: (f64, f64),
}

/// Widens `range` to hold `v`.
fn widen(range: &mut Option<(f64, f64)>, v: f64) {
    *range = Some(match *range {
        None => (v, v),
        Some((lo, hi)) => (lo.min(v), hi.max(v)),
    });
}

impl SeriesStats {
    pub fn observe(&mut self, t: f64, y: f64) {
        self.samples += 1;
        if !t.is_finite() {
            return;
        }
        widen(&mut self.t_finite, t);
        if extent([t]).is_some() {
            widen(&mut self.t_plottable, t);
        }
        if !y.is_finite() {
            return;
        }
        if self.first_t.is_none() {
            self.first_t = Some(t);
            self.y_range = (y, y);
        }
        self.y_range = (self.y_range.0.min(y), self.y_range.1.max(y));
        self.last_y = y;
    }

    /// The settling pass this pass allows; None when no sample is finite.
    pub fn settling(&self) -> Option<Settling> {
        let first_t = self.first_t?;
        let (lo, hi) = self.y_range;
        let peak = (hi - self.last_y).max(self.last_y - lo).max(0.0);
        Some(Settling {
            last: self.last_y,
            band: SETTLE_FRACTION * peak,
            settled_t: first_t,
        })
    }

    /// The stats of `samples`.
    pub fn of(samples: impl IntoIterator<Item = (f64, f64)>) -> Self {
        let mut stats = SeriesStats::default();
        for (t, y) in samples {
            stats.observe(t, y);
        }
        stats
    }
}

/// The second pass: the last sample outside the band around the final value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Settling {
    last: f64,
    band: f64,
    /// The settling time so far: the first finite sample's time until a
    /// sample outside the band is seen.
    settled_t: f64,
}

impl Settling {
    pub fn observe(&mut self, t: f64, y: f64) {
        if t.is_finite() && y.is_finite() && (y - self.last).abs() > self.band {
            self.settled_t = t;
        }
    }

    pub fn settled_t(&self) -> f64 {
        self.settled_t
    }
}

/// Samples up to this index get a block of their own in [`SettleBlocks`].
const SINGLE_SAMPLE_BLOCKS: u64 = 100;

/// Past them, each block holds this fraction more samples than the one
/// before (so, from time 0 at a fixed rate, brackets a time to 1 %).
const BLOCK_GROWTH: f64 = 0.01;

/// The first pass's bracket of the settling time: per block of samples
/// (one sample each up to [`SINGLE_SAMPLE_BLOCKS`], then blocks growing by
/// [`BLOCK_GROWTH`], so about 1,150 blocks for 3.6 M samples and at most
/// about 4,100 for 2⁶⁴), the extent of the finite samples' values and
/// times. Once the band is known, the last block with a value outside it
/// holds the settling time: [`SettleBlocks::bracket`].
#[derive(Debug, Clone, Default)]
pub(crate) struct SettleBlocks {
    /// Per block: (y_min, y_max, t_min, t_max), None while empty.
    blocks: Vec<Option<(f64, f64, f64, f64)>>,
    next_index: u64,
}

impl SettleBlocks {
    fn block_of(index: u64) -> usize {
        if index < SINGLE_SAMPLE_BLOCKS {
            return index as usize;
        }
        let growth = (index as f64 / SINGLE_SAMPLE_BLOCKS as f64).ln() / BLOCK_GROWTH.ln_1p();
        SINGLE_SAMPLE_BLOCKS as usize + growth.floor() as usize
    }

    pub fn observe(&mut self, t: f64, y: f64) {
        let b = Self::block_of(self.next_index);
        self.next_index += 1;
        if !(t.is_finite() && y.is_finite()) {
            return;
        }
        if self.blocks.len() <= b {
            self.blocks.resize(b + 1, None);
        }
        let block = &mut self.blocks[b];
        *block = Some(match *block {
            None => (y, y, t, t),
            Some((y0, y1, t0, t1)) => (y0.min(y), y1.max(y), t0.min(t), t1.max(t)),
        });
    }

    /// The interval holding the settling time `settling` will find over
    /// the same samples (exact when no sample leaves the band). A value
    /// `|y − last|` is monotone in `y` on each side of `last`, so a block
    /// has a value outside the band exactly when one of its extremes has.
    pub fn bracket(&self, settling: &Settling) -> (f64, f64) {
        let outside = |y: f64| (y - settling.last).abs() > settling.band;
        self.blocks
            .iter()
            .rev()
            .flatten()
            .find(|(y0, y1, _, _)| outside(*y0) || outside(*y1))
            .map_or(
                (settling.settled_t, settling.settled_t),
                |&(_, _, t0, t1)| (t0, t1),
            )
    }
}

/// The settling time of samples in memory: both passes over them. None when
/// no sample is finite.
pub(crate) fn settling_time(t_s: &[f64], y: &[f64]) -> Option<f64> {
    let samples = || t_s.iter().copied().zip(y.iter().copied());
    let mut settling = SeriesStats::of(samples()).settling()?;
    for (t, v) in samples() {
        settling.observe(t, v);
    }
    Some(settling.settled_t())
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The definition, straight: the last finite sample outside the band of
    /// the largest `|y − last|`, else the first finite sample's time.
    fn by_definition(t_s: &[f64], y: &[f64]) -> Option<f64> {
        let finite: Vec<(f64, f64)> = t_s
            .iter()
            .zip(y)
            .filter(|(t, y)| t.is_finite() && y.is_finite())
            .map(|(t, y)| (*t, *y))
            .collect();
        let &(_, last) = finite.last()?;
        let peak = finite
            .iter()
            .map(|(_, y)| (y - last).abs())
            .fold(0.0, f64::max);
        let band = SETTLE_FRACTION * peak;
        Some(
            finite
                .iter()
                .rev()
                .find(|(_, y)| (y - last).abs() > band)
                .map_or(finite[0].0, |(t, _)| *t),
        )
    }

    #[test]
    fn a_decay_settles_where_it_enters_the_band() {
        // exp(-10 t) on 15 s: within 2 % of its start after ln(50)/10 = 0.39 s.
        let t: Vec<f64> = (0..=1500).map(|i| i as f64 * 0.01).collect();
        let y: Vec<f64> = t.iter().map(|t| (-10.0 * t).exp()).collect();
        let settled = settling_time(&t, &y).unwrap();
        assert!((settled - 0.39).abs() < 0.011, "{settled}");
        assert_eq!(settling_time(&[f64::NAN], &[1.0]), None);
    }

    proptest! {
        /// The first pass's bracket holds the second pass's time.
        #[test]
        fn the_bracket_holds_the_settling_time(
            ys in prop::collection::vec(
                prop_oneof![8 => -1e3f64..1e3, 1 => Just(f64::NAN)],
                1..3000,
            ),
            decay in 0.0f64..0.05,
        ) {
            let t: Vec<f64> = (0..ys.len()).map(|i| i as f64 * 0.1).collect();
            let y: Vec<f64> = ys.iter().zip(&t).map(|(v, t)| v * (-decay * t).exp()).collect();
            let stats = SeriesStats::of(t.iter().copied().zip(y.iter().copied()));
            let mut blocks = SettleBlocks::default();
            for (&t, &v) in t.iter().zip(&y) {
                blocks.observe(t, v);
            }
            if let Some(settling) = stats.settling() {
                let (lo, hi) = blocks.bracket(&settling);
                let exact = settling_time(&t, &y).unwrap();
                prop_assert!(lo <= exact && exact <= hi, "{lo} {exact} {hi}");
            }
        }

        /// Two streaming passes give the definition's time exactly.
        #[test]
        fn two_passes_match_the_definition(
            ys in prop::collection::vec(
                prop_oneof![8 => -1e3f64..1e3, 1 => Just(f64::NAN), 1 => Just(f64::INFINITY)],
                0..200,
            ),
            nan_t in prop::collection::vec(any::<bool>(), 0..200),
        ) {
            let t: Vec<f64> = (0..ys.len())
                .map(|i| if nan_t.get(i) == Some(&true) { f64::NAN } else { i as f64 * 0.1 })
                .collect();
            prop_assert_eq!(settling_time(&t, &ys), by_definition(&t, &ys));
        }
    }
}
