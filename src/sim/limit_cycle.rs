//! Limit-cycle detection: a run that keeps chattering between its actuator
//! stops, or keeps a state oscillating, has not settled even when nothing
//! diverged. The detector is fed every frame with the commands (with their
//! limits) and the controller's state errors, and reports the first
//! sustained cycle it finds.
//!
//! # Criterion
//!
//! Time is cut into consecutive windows of [`Criteria::window_s`] from the
//! run's start. A cycle is reported at the end of the
//! [`Criteria::windows`]-th consecutive window in which one of these holds:
//!
//! - **Chatter between the stops** (per command field with finite limits):
//!   the command is *at a stop* in a frame when it is at or beyond its lower
//!   or upper limit (the law clips it there). A *reversal* is a frame at one
//!   stop after the last frame at a stop was at the other one. The window
//!   counts when it holds at least [`Criteria::reversals`] reversals.
//! - **Sustained oscillation** (per state error `e = x − x_trim`): `e` is
//!   detrended by its exponential running mean (time constant one window), so
//!   a cycle about a non-zero mean counts too, and passed through a Schmitt
//!   trigger at `±h`, `h = max(floor, HYSTERESIS_FRACTION · peak |e|)` over
//!   the run so far (the floor is the state's settling floor,
//!   [`crate::sim::metrics::floor_si`]): noise and rounding inside the band
//!   never cross. The window counts when it holds at least
//!   [`Criteria::crossings`] crossings (two full cycles for 4) and its
//!   largest detrended |e| is at least [`Criteria::sustain`] times that of
//!   the first window of the streak: the oscillation is not decaying.
//!
//! A damped response crosses too, but its amplitude falls by more than the
//! sustain ratio over the streak (a mode of damping ratio 0.1 loses 47 % per
//! cycle), and an initial transient that bangs between the stops once or
//! twice does not fill [`Criteria::windows`] windows in a row.
//!
//! The windows make that count blind below `crossings / (2 · window_s)`
//! (4 Hz with the defaults), so a slow oscillation is also judged cycle by
//! cycle, at any frequency:
//!
//! - **Growing oscillation** (per state error, through the same Schmitt
//!   trigger): a *half-cycle* runs from one crossing to the next, and its
//!   peak is the largest detrended |e| in it. A half-cycle *grows* when its
//!   peak exceeds that of the half-cycle of the same sign before it (one
//!   period earlier, so a cycle about an offset mean compares like with
//!   like). A cycle is reported at the crossing that ends the
//!   [`Criteria::growing_half_cycles`]-th growing half-cycle in a row when
//!   the streak's last peak is at least [`Criteria::growth`] times the peak
//!   it grew from. A negatively damped
//!   mode is unstable however slowly it grows: the run is not flying a
//!   stable loop although it may stay inside the divergence limits for its
//!   whole duration. A damped mode never grows, and a response that passes
//!   energy from one state to another grows for a half-cycle or two, not for
//!   a streak. Two lightly damped modes of close frequencies beat, and half
//!   a beat can fill a streak: a ringing that slow to die has not settled
//!   either.

use std::fmt;

/// Fraction of the peak |e| so far below which the detrended error is
/// inside the Schmitt trigger's band.
pub const HYSTERESIS_FRACTION: f64 = 0.05;

/// The detection thresholds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Criteria {
    /// Window length (s).
    pub window_s: f64,
    /// Consecutive windows the cycle must fill.
    pub windows: u32,
    /// Stop-to-stop reversals per window that make a window chatter.
    pub reversals: u32,
    /// Schmitt-trigger crossings per window that make a window oscillate.
    pub crossings: u32,
    /// Smallest ratio of a window's amplitude to the streak's first one.
    pub sustain: f64,
    /// Growing half-cycles in a row that make a growing oscillation.
    pub growing_half_cycles: u32,
    /// Smallest growth of the peak over that streak.
    pub growth: f64,
}

impl Default for Criteria {
    /// 0.5 s windows, three in a row (1.5 s sustained): 2 reversals per
    /// window, or 4 crossings per window whose amplitude stays above half
    /// the first window's. A growing oscillation: 8 growing half-cycles in
    /// a row (four periods, each sign's peak growing four times) that at
    /// least double the peak. Doubling in four periods is a growth of ln 2 / 4 = 0.17 per
    /// period, a damping ratio of −0.028: slower growth is caught by the
    /// next streak, or not at all in a short run.
    fn default() -> Self {
        Criteria {
            window_s: 0.5,
            windows: 3,
            reversals: 2,
            crossings: 4,
            sustain: 0.5,
            growing_half_cycles: 8,
            growth: 2.0,
        }
    }
}

/// What was found.
#[derive(Debug, Clone, PartialEq)]
pub enum Cycle {
    /// A command chattering between its stops.
    Chatter { field: String, reversals: u64 },
    /// A state error oscillating without decay; `amplitude` in the state's unit.
    Oscillation {
        state: String,
        crossings: u64,
        amplitude: f64,
    },
    /// A state error oscillating with a growing amplitude; `peak` (the last
    /// half-cycle's, in the state's unit) is `growth` times the one the
    /// streak grew from.
    Growing {
        state: String,
        half_cycles: u32,
        period_s: f64,
        peak: f64,
        growth: f64,
    },
}

/// A sustained limit cycle: what, from when (start of the streak's first
/// window) until its detection.
#[derive(Debug, Clone, PartialEq)]
pub struct LimitCycle {
    pub cycle: Cycle,
    pub since_s: f64,
    pub detected_s: f64,
}

impl fmt::Display for LimitCycle {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let span = self.detected_s - self.since_s;
        match &self.cycle {
            Cycle::Chatter { field, reversals } => write!(
                f,
                "limit cycle: {field} reversed between its limits {reversals} times in {span:.2} s from t = {:.2} s",
                self.since_s
            ),
            Cycle::Oscillation {
                state,
                crossings,
                amplitude,
            } => write!(
                f,
                "limit cycle: {state} oscillated ({crossings} crossings in {span:.2} s from t = {:.2} s) with amplitude {amplitude:.3e} not decaying",
                self.since_s
            ),
            Cycle::Growing {
                state,
                half_cycles,
                period_s,
                peak,
                growth,
            } => write!(
                f,
                "limit cycle: {state} oscillated with a growing amplitude (period {period_s:.2} s; its peak grew {growth:.2}-fold to {peak:.3e} over {half_cycles} half-cycles in {span:.2} s from t = {:.2} s)",
                self.since_s
            ),
        }
    }
}

/// Which stop a command was last at.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Stop {
    Lower,
    Upper,
}

/// One command field's chatter count.
#[derive(Debug, Clone)]
struct CommandWatch {
    field: String,
    lo: f64,
    hi: f64,
    last_stop: Option<Stop>,
    in_window: u32,
    /// Consecutive chattering windows and their reversals.
    streak: u32,
    streak_reversals: u64,
}

/// One state error's oscillation count.
#[derive(Debug, Clone)]
struct StateWatch {
    name: String,
    floor: f64,
    peak_abs: f64,
    mean: Option<f64>,
    /// +1 / −1: the side of the band last left through; 0 before.
    side: i8,
    in_window: u32,
    amplitude: f64,
    streak: u32,
    streak_crossings: u64,
    first_amplitude: f64,
    /// The half-cycle under way: its peak detrended |e| and first frame.
    half_peak: f64,
    half_start: u64,
    /// The last finished half-cycle's peak per sign (index [`sign_index`]).
    last_peak: [Option<f64>; 2],
    growing: Growing,
}

/// The streak of growing half-cycles of one state.
#[derive(Debug, Clone, Copy, Default)]
struct Growing {
    half_cycles: u32,
    /// The peak the streak grew from, and when the streak began (frame).
    from_peak: f64,
    since_frame: u64,
}

fn sign_index(side: i8) -> usize {
    usize::from(side < 0)
}

/// Watches one run, frame by frame.
#[derive(Debug, Clone)]
pub struct Detector {
    criteria: Criteria,
    frames_per_window: u64,
    /// Weight of a new sample in the running mean.
    alpha: f64,
    dt_s: f64,
    frame: u64,
    commands: Vec<CommandWatch>,
    states: Vec<StateWatch>,
    found: Option<LimitCycle>,
}

impl Detector {
    /// `limits` per command field `(field, lo, hi)` (infinite: unlimited);
    /// `states` per state error `(name, floor in its unit)`; `dt_s` the frame.
    pub fn new(
        criteria: Criteria,
        dt_s: f64,
        limits: &[(String, f64, f64)],
        states: &[(String, f64)],
    ) -> Self {
        let frames_per_window = ((criteria.window_s / dt_s).round() as u64).max(1);
        Detector {
            criteria,
            frames_per_window,
            alpha: (dt_s / criteria.window_s).min(1.0),
            dt_s,
            frame: 0,
            commands: limits
                .iter()
                .filter(|(_, lo, hi)| lo.is_finite() || hi.is_finite())
                .map(|(field, lo, hi)| CommandWatch {
                    field: field.clone(),
                    lo: *lo,
                    hi: *hi,
                    last_stop: None,
                    in_window: 0,
                    streak: 0,
                    streak_reversals: 0,
                })
                .collect(),
            states: states
                .iter()
                .map(|(name, floor)| StateWatch {
                    name: name.clone(),
                    floor: *floor,
                    peak_abs: 0.0,
                    mean: None,
                    side: 0,
                    in_window: 0,
                    amplitude: 0.0,
                    streak: 0,
                    streak_crossings: 0,
                    first_amplitude: 0.0,
                    half_peak: 0.0,
                    half_start: 0,
                    last_peak: [None; 2],
                    growing: Growing::default(),
                })
                .collect(),
            found: None,
        }
    }

    /// The cycle found so far.
    pub fn found(&self) -> Option<&LimitCycle> {
        self.found.as_ref()
    }

    /// Adds one frame: `commands` as sent (per limit given to
    /// [`Detector::new`], in that order including unlimited ones), `errors`
    /// per state. Returns the cycle when this frame completes its detection.
    pub fn push(&mut self, commands: &[f64], errors: &[f64]) -> Option<&LimitCycle> {
        let was_found = self.found.is_some();
        let mut c = commands.iter();
        for w in &mut self.commands {
            let Some(&v) = c.next() else { break };
            let stop = if v <= w.lo {
                Some(Stop::Lower)
            } else if v >= w.hi {
                Some(Stop::Upper)
            } else {
                None
            };
            if let Some(s) = stop {
                if w.last_stop.is_some_and(|l| l != s) {
                    w.in_window += 1;
                }
                w.last_stop = Some(s);
            }
        }
        for (w, &e) in self.states.iter_mut().zip(errors) {
            if !e.is_finite() {
                continue;
            }
            w.peak_abs = w.peak_abs.max(e.abs());
            let mean = w.mean.get_or_insert(e);
            *mean += self.alpha * (e - *mean);
            let d = e - *mean;
            w.amplitude = w.amplitude.max(d.abs());
            let h = w.floor.max(HYSTERESIS_FRACTION * w.peak_abs);
            let side = if d > h {
                1
            } else if d < -h {
                -1
            } else {
                0
            };
            if side != 0 && side != w.side {
                if w.side == 0 {
                    // The first half-cycle starts when the error first leaves the band.
                    w.half_start = self.frame;
                    w.half_peak = 0.0;
                } else {
                    w.in_window += 1;
                    if let Some(lc) = w.end_half_cycle(self.frame, &self.criteria, self.dt_s) {
                        self.found.get_or_insert(lc);
                    }
                }
                w.side = side;
            }
            w.half_peak = w.half_peak.max(d.abs());
        }
        self.frame += 1;
        if self.frame.is_multiple_of(self.frames_per_window) {
            self.close_window();
        }
        if was_found {
            None
        } else {
            self.found.as_ref()
        }
    }

    fn close_window(&mut self) {
        let cr = self.criteria;
        let end_s = self.frame as f64 * self.dt_s;
        let since =
            |streak: u32| end_s - f64::from(streak) * self.frames_per_window as f64 * self.dt_s;
        for w in &mut self.commands {
            if w.in_window >= cr.reversals {
                w.streak += 1;
                w.streak_reversals += u64::from(w.in_window);
            } else {
                w.streak = 0;
                w.streak_reversals = 0;
            }
            w.in_window = 0;
            if self.found.is_none() && w.streak >= cr.windows {
                self.found = Some(LimitCycle {
                    cycle: Cycle::Chatter {
                        field: w.field.clone(),
                        reversals: w.streak_reversals,
                    },
                    since_s: since(w.streak),
                    detected_s: end_s,
                });
            }
        }
        for w in &mut self.states {
            if w.in_window < cr.crossings {
                w.streak = 0;
                w.streak_crossings = 0;
            } else if w.streak == 0 || w.amplitude < cr.sustain * w.first_amplitude {
                // A decayed oscillation starts a new streak of its own.
                w.streak = 1;
                w.streak_crossings = u64::from(w.in_window);
                w.first_amplitude = w.amplitude;
            } else {
                w.streak += 1;
                w.streak_crossings += u64::from(w.in_window);
            }
            if self.found.is_none() && w.streak >= cr.windows {
                self.found = Some(LimitCycle {
                    cycle: Cycle::Oscillation {
                        state: w.name.clone(),
                        crossings: w.streak_crossings,
                        amplitude: w.amplitude,
                    },
                    since_s: since(w.streak),
                    detected_s: end_s,
                });
            }
            w.in_window = 0;
            w.amplitude = 0.0;
        }
    }
}

impl StateWatch {
    /// Ends the half-cycle under way at `frame` (a crossing of the band)
    /// and returns the growing oscillation this completes, if any.
    fn end_half_cycle(&mut self, frame: u64, cr: &Criteria, dt_s: f64) -> Option<LimitCycle> {
        let peak = std::mem::take(&mut self.half_peak);
        let started = std::mem::replace(&mut self.half_start, frame);
        let before = self.last_peak[sign_index(self.side)].replace(peak)?;
        let g = &mut self.growing;
        if peak <= before {
            *g = Growing::default();
            return None;
        }
        if g.half_cycles == 0 {
            *g = Growing {
                half_cycles: 0,
                from_peak: before,
                since_frame: started,
            };
        }
        g.half_cycles += 1;
        let growth = peak / g.from_peak;
        (g.half_cycles >= cr.growing_half_cycles && growth >= cr.growth).then(|| {
            let span_frames = frame - g.since_frame;
            LimitCycle {
                cycle: Cycle::Growing {
                    state: self.name.clone(),
                    half_cycles: g.half_cycles,
                    period_s: 2.0 * span_frames as f64 * dt_s / f64::from(g.half_cycles),
                    peak,
                    growth,
                },
                since_s: g.since_frame as f64 * dt_s,
                detected_s: (frame + 1) as f64 * dt_s,
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 0.002;

    fn detector() -> Detector {
        Detector::new(
            Criteria::default(),
            DT,
            &[
                ("delta_coll_rad".into(), -0.2, 0.3),
                ("delta_lat_rad".into(), f64::NEG_INFINITY, f64::INFINITY),
            ],
            &[("w".into(), 0.01), ("q".into(), 1e-3)],
        )
    }

    /// Feeds `frames` frames of `(command, w error, q error)` at time `t`.
    fn feed(d: &mut Detector, frames: u64, f: impl Fn(f64) -> (f64, f64, f64)) {
        for k in 0..frames {
            let (c, w, q) = f(k as f64 * DT);
            d.push(&[c, 0.0], &[w, q]);
        }
    }

    #[test]
    fn collective_chattering_between_its_stops_is_found() {
        // Bang-bang at 10 Hz between the stops: 20 reversals a second,
        // states held still (a plant that does not follow).
        let mut d = detector();
        feed(&mut d, 4000, |t| {
            let c = if (t * 20.0).floor() as i64 % 2 == 0 {
                0.3
            } else {
                -0.2
            };
            (c, 0.0, 0.0)
        });
        let lc = d.found().expect("chatter found");
        match &lc.cycle {
            Cycle::Chatter { field, reversals } => {
                assert_eq!(field, "delta_coll_rad");
                // Three 0.5 s windows of 10 reversals each (the first has 9:
                // the first stop reached is no reversal).
                assert!((29..=30).contains(reversals), "{reversals}");
            }
            c => panic!("{c:?}"),
        }
        // Found at the end of the third window, from the start.
        assert!((lc.detected_s - 1.5).abs() < 1e-9, "{}", lc.detected_s);
        assert!(lc.since_s.abs() < 1e-9);
        assert!(lc.to_string().contains("delta_coll_rad reversed"), "{lc}");
    }

    #[test]
    fn sustained_oscillation_of_a_state_is_found() {
        // q oscillates at 4 Hz with a constant 0.05 rad/s amplitude about a
        // non-zero mean, the commands inside their limits.
        let mut d = detector();
        feed(&mut d, 4000, |t| {
            (
                0.0,
                0.0,
                0.02 + 0.05 * (std::f64::consts::TAU * 4.0 * t).sin(),
            )
        });
        let lc = d.found().expect("oscillation found");
        assert!(
            matches!(&lc.cycle, Cycle::Oscillation { state, .. } if state == "q"),
            "{lc:?}"
        );
    }

    #[test]
    fn settling_responses_are_not_cycles() {
        // A damped 4 Hz oscillation (ζ = 0.1) from a 0.5 rad/s offset, a
        // collective that starts pinned at the upper stop, bangs to the lower
        // one and back during the first 0.2 s (an initial transient), then
        // settles; and an exponential decay of w.
        let mut d = detector();
        let wn = std::f64::consts::TAU * 4.0;
        let zeta: f64 = 0.1;
        let wd = wn * (1.0 - zeta * zeta).sqrt();
        feed(&mut d, 4000, |t| {
            let c = match t {
                t if t < 0.05 => 0.3,
                t if t < 0.1 => -0.2,
                t if t < 0.15 => 0.3,
                _ => 0.05 * (-t).exp(),
            };
            let q = 0.5 * (-zeta * wn * t).exp() * (wd * t).cos();
            (c, 0.2 * (-3.0 * t).exp(), q)
        });
        assert_eq!(d.found(), None);
    }

    /// `frames` frames of q = `amplitude(t)` · sin(2π f t), the rest still.
    fn oscillate_q(d: &mut Detector, frames: u64, f_hz: f64, amplitude: impl Fn(f64) -> f64) {
        feed(d, frames, |t| {
            (
                0.0,
                0.0,
                amplitude(t) * (std::f64::consts::TAU * f_hz * t).sin(),
            )
        });
    }

    #[test]
    fn a_slowly_growing_oscillation_is_found_below_the_windows_reach() {
        // 0.65 Hz, growing 1.33-fold per period from 0.02 rad/s: the
        // window count never sees 4 crossings in 0.5 s, the half-cycles do.
        let mut d = detector();
        let f_hz = 0.65;
        let sigma = 1.33f64.ln() * f_hz;
        oscillate_q(&mut d, 10_000, f_hz, |t| 0.02 * (sigma * t).exp());
        let lc = d.found().expect("growth found");
        let Cycle::Growing {
            state,
            half_cycles,
            period_s,
            growth,
            ..
        } = &lc.cycle
        else {
            panic!("{lc:?}")
        };
        assert_eq!(state, "q");
        assert!(*half_cycles >= 8, "{half_cycles}");
        assert!(*growth >= 2.0, "{growth}");
        // The crossings are those of a sine: the period is the sine's within
        // a frame per half-cycle.
        assert!((period_s - 1.0 / f_hz).abs() < 4.0 * DT, "{period_s}");
        // Doubling at 1.33 per period takes 2.4 periods of growth beyond the
        // first half-cycle's comparison, and eight half-cycles take four:
        // found in the sixth period at the latest.
        assert!(lc.detected_s < 6.0 / f_hz, "{}", lc.detected_s);
        assert!(lc.to_string().contains("growing amplitude"), "{lc}");
    }

    #[test]
    fn a_slowly_decaying_oscillation_is_not_found() {
        // 0.65 Hz at a damping ratio of 0.02 (12 % lost per period): no
        // half-cycle outgrows the one a period before.
        let mut d = detector();
        let f_hz = 0.65;
        let sigma = 0.02 * std::f64::consts::TAU * f_hz;
        oscillate_q(&mut d, 10_000, f_hz, |t| 0.5 * (-sigma * t).exp());
        assert_eq!(d.found(), None);
    }

    #[test]
    fn noise_inside_the_floor_never_crosses() {
        // ±0.9 mrad/s alternating every frame (below q's 1 mrad/s floor).
        let mut d = detector();
        feed(&mut d, 4000, |t| {
            let k = (t / DT).round() as i64;
            (0.0, 0.0, if k % 2 == 0 { 9e-4 } else { -9e-4 })
        });
        assert_eq!(d.found(), None);
    }

    #[test]
    fn a_chatter_that_stops_ends_its_streak() {
        // Two windows of chatter, then quiet, then two more: never three in
        // a row.
        let mut d = detector();
        feed(&mut d, 4000, |t| {
            let chatter = !(1.0..2.0).contains(&t) && t < 3.0;
            let c = if chatter && (t * 20.0).floor() as i64 % 2 == 0 {
                0.3
            } else if chatter {
                -0.2
            } else {
                0.0
            };
            (c, 0.0, 0.0)
        });
        assert_eq!(d.found(), None);
    }
}
