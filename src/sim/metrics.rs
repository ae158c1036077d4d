//! Step-response metrics of a run, computed frame by frame.
//!
//! Per state, on the error `e(t) = x(t) − x_ref(t)` from the reference trim
//! (the true state, not the noisy measurement):
//!
//! - **band**: `max(2 % of the peak |e| over the run, floor)`. The peak
//!   includes the initial offset, so for an offset state the band is 2 % of
//!   that offset; the absolute floor (per dimension, [`floor_si`]) keeps a
//!   state that starts at zero and barely moves from having a band of
//!   nothing.
//! - **settling time**: the time of the first frame after the last frame
//!   with `|e| > band`; `Some(0)` when `|e|` never leaves the band, `None`
//!   when the last frame is still outside (not settled within the run).
//! - **overshoot**: for a state with an initial error above the floor, the
//!   largest excursion to the other side of zero, as a fraction of `|e(0)|`
//!   (`0` when it never crosses); `None` for a state that starts inside the
//!   floor (use the peak instead).
//! - **peak**: max `|e|` (the paper's "peak |q|" is the peak of `q`).
//! - **final error**: `e` at the last frame.
//!
//! Per plant command field: the **saturation time**, frames clipped × dt,
//! and the **RMS command rate**, `√(mean ((c_k − c_{k−1}) / dt)²)` over the
//! frames after the first (in the field's unit per second): what the servo
//! is asked to move, the quantity sensor noise drives (`design::noise`
//! predicts it for a design).
//!
//! The settling time needs the last exceedance of a band known only at the
//! end; it is found exactly with a stack of suffix maxima of `|e|` (each new
//! sample pops the smaller ones before it), holding only samples above the
//! floor, so a settled run keeps almost nothing.

use crate::model::Signal;
use crate::units::{si_factor, Dimension};

/// Fraction of the peak error that defines the settling band.
pub const SETTLE_FRACTION: f64 = 0.02;

/// Absolute floor of the settling band, in the SI unit of the dimension:
/// 1 cm/s, 1 mrad/s (0.06 deg/s), 1 mrad, 1 cm, 1e-3. Below these a
/// small-helicopter state is indistinguishable from sensor noise.
pub fn floor_si(d: Dimension) -> f64 {
    match d {
        Dimension::Speed => 0.01,
        Dimension::AngularRate => 1e-3,
        Dimension::Angle => 1e-3,
        Dimension::Length => 0.01,
        Dimension::Dimensionless => 1e-3,
    }
}

/// Each state's name with its settling floor ([`floor_si`]) in the
/// state's own unit: what the metrics and the limit-cycle detector take.
pub fn state_floors(states: &[Signal]) -> Vec<(String, f64)> {
    states
        .iter()
        .map(|s| {
            let (d, f) = si_factor(s.unit);
            (s.name.clone(), floor_si(d) / f)
        })
        .collect()
}

/// Metrics of one state.
#[derive(Debug, Clone, PartialEq)]
pub struct StateMetrics {
    pub name: String,
    pub band: f64,
    pub settling_time_s: Option<f64>,
    pub overshoot: Option<f64>,
    pub peak_abs: f64,
    pub final_error: f64,
}

/// Accumulates one state's metrics over the frames of a run.
#[derive(Debug, Clone)]
pub struct StateTracker {
    name: String,
    floor: f64,
    dt_s: f64,
    initial: Option<f64>,
    peak_abs: f64,
    opposite_peak: f64,
    /// Suffix maxima `(t, |e|)`: strictly decreasing `|e|`, increasing `t`.
    above_floor: Vec<(f64, f64)>,
    last: Option<(f64, f64)>,
}

impl StateTracker {
    /// `floor` is in the state's unit; `dt_s` is the frame period.
    pub fn new(name: impl Into<String>, floor: f64, dt_s: f64) -> Self {
        StateTracker {
            name: name.into(),
            floor,
            dt_s,
            initial: None,
            peak_abs: 0.0,
            opposite_peak: 0.0,
            above_floor: vec![],
            last: None,
        }
    }

    /// Adds the error `e` at time `t_s` (times must increase).
    pub fn push(&mut self, t_s: f64, e: f64) {
        let a = e.abs();
        let e0 = *self.initial.get_or_insert(e);
        self.peak_abs = self.peak_abs.max(a);
        if e0.abs() > self.floor && e * e0 < 0.0 {
            self.opposite_peak = self.opposite_peak.max(a);
        }
        if a > self.floor {
            while self.above_floor.last().is_some_and(|&(_, prev)| prev <= a) {
                self.above_floor.pop();
            }
            self.above_floor.push((t_s, a));
        }
        self.last = Some((t_s, e));
    }

    /// The metrics so far (`None` before any sample).
    pub fn finish(&self) -> Option<StateMetrics> {
        let (t_last, e_last) = self.last?;
        let e0 = self.initial?;
        let band = (SETTLE_FRACTION * self.peak_abs).max(self.floor);
        // Entries above the band form a prefix of the decreasing stack.
        let above = self.above_floor.partition_point(|&(_, a)| a > band);
        let settling_time_s = match above {
            0 => Some(0.0),
            n => {
                let t_exit = self.above_floor[n - 1].0;
                (t_exit < t_last).then_some(t_exit + self.dt_s)
            }
        };
        let overshoot = (e0.abs() > self.floor).then(|| self.opposite_peak / e0.abs());
        Some(StateMetrics {
            name: self.name.clone(),
            band,
            settling_time_s,
            overshoot,
            peak_abs: self.peak_abs,
            final_error: e_last,
        })
    }
}

/// Saturation time of one plant command field.
#[derive(Debug, Clone, PartialEq)]
pub struct SaturationMetrics {
    pub field: String,
    pub saturated_s: f64,
}

/// RMS rate of one plant command field (its unit per second; `None`
/// with fewer than two frames of commands).
#[derive(Debug, Clone, PartialEq)]
pub struct CommandRateMetrics {
    pub field: String,
    pub rms_per_s: Option<f64>,
}

/// All metrics of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Metrics {
    pub states: Vec<StateMetrics>,
    pub saturation: Vec<SaturationMetrics>,
    pub command_rate: Vec<CommandRateMetrics>,
}

impl Metrics {
    /// The metrics of the state called `name`.
    pub fn state(&self, name: &str) -> Option<&StateMetrics> {
        self.states.iter().find(|s| s.name == name)
    }
}

/// Accumulates every metric of a run.
#[derive(Debug, Clone)]
pub struct MetricsTracker {
    states: Vec<StateTracker>,
    saturation_frames: Vec<u64>,
    command_fields: Vec<String>,
    dt_s: f64,
    /// The previous frame's commands, and per field Σ (Δc/dt)² over `steps`.
    last_commands: Option<Vec<f64>>,
    rate_sum_sq: Vec<f64>,
    steps: u64,
}

impl MetricsTracker {
    /// `states` are (name, floor in the state's unit).
    pub fn new(states: &[(String, f64)], command_fields: &[String], dt_s: f64) -> Self {
        MetricsTracker {
            states: states
                .iter()
                .map(|(n, f)| StateTracker::new(n.clone(), *f, dt_s))
                .collect(),
            saturation_frames: vec![0; command_fields.len()],
            command_fields: command_fields.to_vec(),
            dt_s,
            last_commands: None,
            rate_sum_sq: vec![0.0; command_fields.len()],
            steps: 0,
        }
    }

    /// Adds one frame's commands (per command field, after limits).
    pub fn push_commands(&mut self, commands: &[f64]) {
        if let Some(last) = &self.last_commands {
            for (s, (c, l)) in self.rate_sum_sq.iter_mut().zip(commands.iter().zip(last)) {
                *s += ((c - l) / self.dt_s).powi(2);
            }
            self.steps += 1;
        }
        self.last_commands = Some(commands.to_vec());
    }

    /// Adds one frame's state errors (in tracker order).
    pub fn push_errors(&mut self, t_s: f64, errors: &[f64]) {
        for (s, e) in self.states.iter_mut().zip(errors) {
            s.push(t_s, *e);
        }
    }

    /// Adds one frame's saturation flags (per command field).
    pub fn push_saturation(&mut self, saturated: &[bool]) {
        for (n, s) in self.saturation_frames.iter_mut().zip(saturated) {
            *n += u64::from(*s);
        }
    }

    pub fn finish(&self) -> Metrics {
        Metrics {
            states: self
                .states
                .iter()
                .filter_map(StateTracker::finish)
                .collect(),
            saturation: self
                .command_fields
                .iter()
                .zip(&self.saturation_frames)
                .map(|(f, n)| SaturationMetrics {
                    field: f.clone(),
                    saturated_s: *n as f64 * self.dt_s,
                })
                .collect(),
            command_rate: self
                .command_fields
                .iter()
                .zip(&self.rate_sum_sq)
                .map(|(f, s)| CommandRateMetrics {
                    field: f.clone(),
                    rms_per_s: (self.steps > 0).then(|| (s / self.steps as f64).sqrt()),
                })
                .collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hand-computed values on exact binary fractions: exact up to rounding.
    const TOL: f64 = 1e-12;

    fn run(errors: &[f64], floor: f64, dt: f64) -> StateMetrics {
        let mut t = StateTracker::new("x", floor, dt);
        for (k, e) in errors.iter().enumerate() {
            t.push(k as f64 * dt, *e);
        }
        t.finish().unwrap()
    }

    #[test]
    fn decaying_signal_with_overshoot() {
        // e = 1, 0.5, −0.25, 0.1, 0.01, 0.015, 0.005 with dt = 0.5 s:
        // peak 1 → band max(0.02, floor 0.001) = 0.02; the last sample above
        // 0.02 is 0.1 at t = 1.5 s, so settling is at t = 2.0 s. The largest
        // opposite-side excursion is 0.25 of the initial 1.
        let m = run(&[1.0, 0.5, -0.25, 0.1, 0.01, 0.015, 0.005], 0.001, 0.5);
        assert!((m.band - 0.02).abs() < TOL);
        assert_eq!(m.settling_time_s, Some(2.0));
        assert!((m.overshoot.unwrap() - 0.25).abs() < TOL);
        assert_eq!(m.peak_abs, 1.0);
        assert_eq!(m.final_error, 0.005);
    }

    #[test]
    fn peak_later_than_start_sets_the_band() {
        // A state starting at zero: peak 2 at t = 0.1 → band 0.04; last
        // exceedance 0.05 at t = 0.3, settled at t = 0.4; no overshoot
        // defined (starts inside the floor).
        let m = run(&[0.0, 2.0, -1.0, 0.05, 0.03, 0.0], 0.001, 0.1);
        assert!((m.band - 0.04).abs() < TOL);
        assert!((m.settling_time_s.unwrap() - 0.4).abs() < TOL);
        assert_eq!(m.overshoot, None);
        assert_eq!(m.peak_abs, 2.0);
    }

    #[test]
    fn unsettled_and_never_leaving_cases() {
        // Still outside the band at the last sample: not settled.
        let m = run(&[1.0, 0.5, 0.8], 0.001, 1.0);
        assert_eq!(m.settling_time_s, None);
        // Within the floor throughout: settled from the start.
        let m = run(&[0.0005, -0.0008, 0.0002], 0.001, 1.0);
        assert_eq!(m.settling_time_s, Some(0.0));
        assert!((m.band - 0.001).abs() < TOL);
        // A positive offset that decays monotonically never overshoots.
        let m = run(&[1.0, 0.5, 0.25, 0.0], 0.001, 1.0);
        assert_eq!(m.overshoot, Some(0.0));
        assert_eq!(m.settling_time_s, Some(3.0));
    }

    #[test]
    fn suffix_stack_matches_a_brute_force_scan() {
        // Pseudo-random signal; settling from the full record must match.
        let dt = 0.01;
        let e: Vec<f64> = (0..500)
            .map(|k| {
                let t = k as f64 * dt;
                (-t).exp() * (7.0 * t).cos() + 0.003 * ((k * 7919) % 13) as f64 / 13.0
            })
            .collect();
        let m = run(&e, 0.001, dt);
        let peak = e.iter().fold(0.0f64, |p, v| p.max(v.abs()));
        let band = (0.02 * peak).max(0.001);
        let last = e.iter().rposition(|v| v.abs() > band).unwrap();
        assert!(last < e.len() - 1);
        assert!((m.settling_time_s.unwrap() - (last + 1) as f64 * dt).abs() < TOL);
    }

    #[test]
    fn saturation_time_counts_frames() {
        let mut t = MetricsTracker::new(&[("u".into(), 0.01)], &["a".into(), "b".into()], 0.25);
        for flags in [[true, false], [true, true], [false, false]] {
            t.push_saturation(&flags);
        }
        t.push_errors(0.0, &[1.0]);
        let m = t.finish();
        assert_eq!(m.saturation[0].saturated_s, 0.5);
        assert_eq!(m.saturation[1].saturated_s, 0.25);
        assert!(m.state("u").is_some());
        assert_eq!(m.command_rate[0].rms_per_s, None, "no commands pushed");
    }

    #[test]
    fn command_rate_is_the_rms_of_the_frame_differences() {
        // a: 0, 1, 0 at dt 0.5 → rates ±2, RMS 2; b: constant → 0.
        let mut t = MetricsTracker::new(&[], &["a".into(), "b".into()], 0.5);
        for c in [[0.0, 3.0], [1.0, 3.0], [0.0, 3.0]] {
            t.push_commands(&c);
        }
        let m = t.finish();
        assert_eq!(m.command_rate[0].rms_per_s, Some(2.0));
        assert_eq!(m.command_rate[1].rms_per_s, Some(0.0));
    }
}
