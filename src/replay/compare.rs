//! Per-state error metrics between two time series of the same signal: RMS
//! error, largest |error| and when it happened, and the normalized RMS
//! error used by the plant validation (`aircraft/xcell60/README.md`):
//!
//! `nrmse = RMS(other − truth) / (max − min of truth)`
//!
//! where `truth` is the logged plant signal. Frames where either value is
//! not finite (the log's `null`, e.g. the final state of a diverged run) are
//! left out and counted, so a metric is always a finite number or absent,
//! never NaN.

use crate::units::PhysUnit;

/// How one state's two series differ.
#[derive(Debug, Clone, PartialEq)]
pub struct StateError {
    /// The logged model-state name (`u_mps`).
    pub name: String,
    /// The unit of the name's suffix, when it has a known one.
    pub unit: Option<PhysUnit>,
    /// Frames compared (both values finite).
    pub frames: usize,
    /// Frames left out because a value was not finite.
    pub skipped: usize,
    /// Root mean square of `other − truth`; `None` without a frame compared.
    pub rms: Option<f64>,
    /// Largest `|other − truth|` and the time of its first occurrence.
    pub max_abs: Option<f64>,
    pub t_max_s: Option<f64>,
    /// `rms / (max − min of truth)`; `None` when it is undefined: no frame,
    /// or a constant truth with a non-zero error (a constant truth with no
    /// error is 0).
    pub nrmse: Option<f64>,
}

/// One state's error, accumulated frame by frame: what [`StateError`] needs
/// and nothing per frame, so a replay's memory does not grow with the log.
#[derive(Debug, Clone)]
pub struct ErrorSums {
    /// Pairs offered, finite or not.
    offered: usize,
    frames: usize,
    sum_sq: f64,
    max_abs: f64,
    t_max_s: f64,
    lo: f64,
    hi: f64,
}

impl Default for ErrorSums {
    fn default() -> Self {
        ErrorSums {
            offered: 0,
            frames: 0,
            sum_sq: 0.0,
            max_abs: -1.0,
            t_max_s: f64::NAN,
            lo: f64::INFINITY,
            hi: f64::NEG_INFINITY,
        }
    }
}

impl ErrorSums {
    /// Adds the frame at `t_s` where the truth is `truth` and the other
    /// series `other`.
    pub fn push(&mut self, t_s: f64, truth: f64, other: f64) {
        self.offered += 1;
        let e = other - truth;
        if !e.is_finite() {
            return;
        }
        self.frames += 1;
        self.sum_sq += e * e;
        if e.abs() > self.max_abs {
            self.max_abs = e.abs();
            self.t_max_s = t_s;
        }
        self.lo = self.lo.min(truth);
        self.hi = self.hi.max(truth);
    }

    /// The metrics of the frames pushed so far.
    pub fn finish(&self, name: &str, unit: Option<PhysUnit>) -> StateError {
        let (frames, skipped) = (self.frames, self.offered - self.frames);
        if frames == 0 {
            return StateError {
                name: name.to_string(),
                unit,
                frames,
                skipped,
                rms: None,
                max_abs: None,
                t_max_s: None,
                nrmse: None,
            };
        }
        let rms = (self.sum_sq / frames as f64).sqrt();
        let range = self.hi - self.lo;
        let nrmse = if range > 0.0 {
            Some(rms / range)
        } else if rms == 0.0 {
            Some(0.0)
        } else {
            None
        };
        StateError {
            name: name.to_string(),
            unit,
            frames,
            skipped,
            rms: Some(rms),
            max_abs: Some(self.max_abs),
            t_max_s: Some(self.t_max_s),
            nrmse,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// `other` against `truth`, both sampled at `t_s`.
    fn state_error(
        name: &str,
        unit: Option<PhysUnit>,
        t_s: &[f64],
        truth: &[f64],
        other: &[f64],
    ) -> StateError {
        let mut sums = ErrorSums::default();
        for ((&t, &x), &y) in t_s.iter().zip(truth).zip(other) {
            sums.push(t, x, y);
        }
        sums.finish(name, unit)
    }

    #[test]
    fn hand_computed_metrics() {
        // truth 0, 1, 2, 3; other 0, 1.5, 2, 2: errors 0, 0.5, 0, −1.
        // RMS = sqrt((0.25 + 1) / 4) = sqrt(0.3125); range 3.
        let e = state_error(
            "u_mps",
            Some(PhysUnit::MetresPerSecond),
            &[0.0, 0.1, 0.2, 0.3],
            &[0.0, 1.0, 2.0, 3.0],
            &[0.0, 1.5, 2.0, 2.0],
        );
        let rms = 0.3125f64.sqrt();
        assert_eq!(e.rms, Some(rms));
        assert_eq!(e.max_abs, Some(1.0));
        assert_eq!(e.t_max_s, Some(0.3));
        assert_eq!(e.nrmse, Some(rms / 3.0));
        assert_eq!((e.frames, e.skipped), (4, 0));
    }

    #[test]
    fn non_finite_frames_are_skipped_and_constant_truth_is_handled() {
        let t = [0.0, 1.0, 2.0];
        let e = state_error("q", None, &t, &[1.0, 1.0, f64::NAN], &[1.0, 3.0, 0.0]);
        assert_eq!((e.frames, e.skipped), (2, 1));
        assert_eq!(e.rms, Some(2.0f64.sqrt()));
        // Constant truth with an error: no range to normalize by.
        assert_eq!(e.nrmse, None);
        let same = state_error("q", None, &t, &[1.0; 3], &[1.0; 3]);
        assert_eq!(same.nrmse, Some(0.0));
        let none = state_error("q", None, &t, &[f64::NAN; 3], &[1.0; 3]);
        assert_eq!((none.rms, none.nrmse, none.skipped), (None, None, 3));
    }

    proptest! {
        /// Identities: a series against itself has no error; a constant
        /// offset c gives rms = max_abs = |c|.
        #[test]
        fn offset_series_have_the_offset_as_error(
            truth in proptest::collection::vec(-1e3f64..1e3, 1..50),
            c in -10.0f64..10.0,
        ) {
            let t: Vec<f64> = (0..truth.len()).map(|k| k as f64).collect();
            let zero = state_error("x", None, &t, &truth, &truth);
            prop_assert_eq!(zero.rms, Some(0.0));
            let shifted: Vec<f64> = truth.iter().map(|x| x + c).collect();
            let e = state_error("x", None, &t, &truth, &shifted);
            // x + c − x rounds to c within a few ulps of |x| ≤ 1e3.
            const ROUNDING: f64 = 1e-9;
            prop_assert!((e.rms.unwrap() - c.abs()).abs() < ROUNDING);
            prop_assert!((e.max_abs.unwrap() - c.abs()).abs() < ROUNDING);
        }
    }
}
