//! Stability margins of a sampled state-feedback loop: how far one input
//! loop's gain can be scaled, and how many extra frames of delay the loop
//! takes, before it stops being stable.
//!
//! The searches ([`gain_margin`], [`delay_margin`]) take any stability
//! oracle, so the same bisection judges the linear model (predicted,
//! [`DiscreteLoop`]) and the plant (measured, a flight per trial: `heli
//! validate`).
//!
//! # The discrete loop
//!
//! `x_{k+1} = Ad x_k + Bd u_{k−d}`, `u_k = −G K x_k`, with `(Ad, Bd)` the
//! ZOH discretization at the controller's frame, `d` the input delay in
//! frames (the plant applies a command `d` frames after it was computed) and
//! `G = diag(1, …, g, …, 1)` scaling input loop `i`.
//!
//! # Timing
//!
//! A plant may feel a command at two moments ([`Timing`]): the states in
//! `immediate` from the start of the frame it is applied in, the others a
//! lag `τ ≤ dt` later. That is the JSBSim host's step (`src/link/protocol.rs`,
//! "Timing"): the FCS states (flapping, servos) take the command in the
//! step it is written, the rigid body one integration step later. The input
//! then enters as `B_now u(t) + B_lag u(t − τ)` (`B_now`: the rows of `B`
//! of the immediate states, `B_lag` the others) and its exact ZOH
//! discretization (Åström & Wittenmark, *Computer-Controlled Systems*,
//! §2.3, systems with time delay) is
//!
//! ```text
//! x_{k+1} = Φ x_k + Γ0 u_{k−d} + Γ1 u_{k−d−1},
//! Φ = e^{A dt},  Γ(h) = ∫_0^h e^{A s} ds,
//! Γ0 = Γ(dt) B_now + Γ(dt − τ) B_lag,  Γ1 = e^{A (dt − τ)} Γ(τ) B_lag.
//! ```
//!
//! `τ = 0` is the plain loop above; `τ = dt` with no immediate state is one
//! more whole frame of delay. With the pending commands as extra states the
//! loop is the matrix (shown for `Γ1 = 0`; `Γ1` multiplies the next older
//! block)
//!
//! ```text
//! [ Ad    0  …  0   Bd ]
//! [ −GK   0  …  0   0  ]
//! [ 0     I  …  0   0  ]
//! [ …             …    ]
//! [ 0     0  …  I   0  ]
//! ```
//!
//! and is stable when its spectral radius is below `1 + NEUTRAL_TOL` (a
//! neutral mode, such as an integrator the law does not feed back, neither
//! diverges nor cycles).
//!
//! # Margins
//!
//! - Gain margin of loop `i`: the largest `g ≥ 1` with the loop stable,
//!   found by doubling `g` from 1 until it is unstable, then bisecting (in
//!   `log g`) to [`Search::rel_tol`], at most [`Search::max_trials`] trials
//!   and `g ≤ Search::gain_cap`. When the nominal loop (`g = 1`) is
//!   unstable, the same search runs downwards and the margin is the
//!   largest stable `g < 1` (the factor the gain must be cut by), `None`
//!   when none is stable down to `1 / gain_cap`.
//! - Delay margin: the largest number of extra frames `e` with the loop
//!   stable at delay `d + e` (every input loop of `K` delayed together; on
//!   the plant only the controller's commands are delayed, not the held or
//!   stabilizer ones: [`crate::sim::delayed`]), by doubling then bisecting
//!   on integers, up to [`Search::delay_cap_frames`]; `None` when the
//!   nominal loop is unstable.
//!
//! Both assume stability is lost once along the search direction (true of
//! a loop whose phase only falls with gain and delay); the bracket the
//! search ends with is reported so a reader sees its resolution.

use super::eig::eigenvalues;
use super::error::ControlError;
use super::zoh::{zoh_lagged, LaggedZoh, ZohError};
use nalgebra::DMatrix;
use thiserror::Error;

/// Spectral radius above 1 still counted as neutral, not unstable: far
/// above the rounding of an eigenvalue of a matrix of norm ~1 (~1e-15 · n)
/// and far below any growth a run of seconds would show.
pub const NEUTRAL_TOL: f64 = 1e-9;

/// Errors of the predicted margins.
#[derive(Debug, Error)]
pub enum MarginError {
    #[error("discretization: {0}")]
    Zoh(#[from] ZohError),
    #[error("closed-loop eigenvalues: {0}")]
    Control(#[from] ControlError),
    #[error("gain is {rows}×{cols}, expected {inputs}×{states} (inputs × model states)")]
    Shape {
        rows: usize,
        cols: usize,
        inputs: usize,
        states: usize,
    },
    #[error("input loop {input} does not exist ({inputs} inputs)")]
    NoInput { input: usize, inputs: usize },
    #[error("timing names {given} states, the model has {states}")]
    Immediate { given: usize, states: usize },
}

/// When a command computed in frame `k` reaches the plant's states
/// (module doc, "Timing").
#[derive(Debug, Clone, PartialEq)]
pub struct Timing {
    pub dt_s: f64,
    /// Whole frames of delay on every input.
    pub delay_frames: usize,
    /// The further lag of the states not in `immediate` (s, `0..=dt_s`).
    pub lag_s: f64,
    /// Per model state: whether it feels a command without the lag.
    pub immediate: Vec<bool>,
}

impl Timing {
    /// Whole frames of delay only (no lag).
    pub fn frames(dt_s: f64, delay_frames: usize) -> Self {
        Timing {
            dt_s,
            delay_frames,
            lag_s: 0.0,
            immediate: vec![],
        }
    }
}

/// `(Φ, Γ0, Γ1)` of the module doc ("Timing") of `(a, b)` with timing `t`.
fn timed_zoh(a: &DMatrix<f64>, b: &DMatrix<f64>, t: &Timing) -> Result<LaggedZoh, MarginError> {
    if !t.immediate.is_empty() && t.immediate.len() != a.nrows() {
        return Err(MarginError::Immediate {
            given: t.immediate.len(),
            states: a.nrows(),
        });
    }
    let lagged: Vec<bool> = (0..a.nrows())
        .map(|r| !t.immediate.get(r).copied().unwrap_or(false))
        .collect();
    Ok(zoh_lagged(a, b, t.dt_s, t.lag_s, &lagged)?)
}

/// The search limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Search {
    pub gain_cap: f64,
    /// Bisection stops when the bracket's ratio is below `1 + rel_tol`.
    pub rel_tol: f64,
    pub max_trials: u32,
    pub delay_cap_frames: usize,
}

impl Default for Search {
    /// Gains up to ×16, 5 % resolution (a quarter of the 20 % the predicted
    /// and measured margins are compared at; on the plant every trial is a
    /// flight, and 2 % cost `heli bench validate` two more flights per gain
    /// search), 24 trials, 32 extra frames.
    fn default() -> Self {
        Search {
            gain_cap: 16.0,
            rel_tol: 0.05,
            max_trials: 24,
            delay_cap_frames: 32,
        }
    }
}

/// A gain margin: the largest stable factor found, and the bracket.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GainMargin {
    /// Largest stable `g` found (`None`: no stable `g` down to 1 / cap).
    pub value: Option<f64>,
    /// The smallest unstable `g` above it (`None`: stable up to the cap).
    pub unstable_at: Option<f64>,
    /// Trials (stability checks) spent.
    pub trials: u32,
}

/// A delay margin in extra frames.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DelayMargin {
    /// Largest stable extra delay (`None`: unstable at the nominal delay).
    pub frames: Option<usize>,
    /// Whether the search stopped at its cap still stable.
    pub capped: bool,
    pub trials: u32,
}

/// The gain margin of one loop, `stable(g)` the oracle.
pub fn gain_margin<E>(
    search: &Search,
    mut stable: impl FnMut(f64) -> Result<bool, E>,
) -> Result<GainMargin, E> {
    let mut trials = 1;
    let up = stable(1.0)?;
    // (stable end, unstable end) of the bracket, each side's last value.
    let (mut good, mut bad) = (up.then_some(1.0), (!up).then_some(1.0));
    let factor = if up { 2.0 } else { 0.5 };
    let mut g = factor;
    while (good.is_none() || bad.is_none()) && trials < search.max_trials {
        if g > search.gain_cap || g < 1.0 / search.gain_cap {
            break;
        }
        trials += 1;
        if stable(g)? {
            good = Some(g);
            if !up {
                break;
            }
        } else {
            bad = Some(g);
            if up {
                break;
            }
        }
        g *= factor;
    }
    if let (Some(mut lo), Some(mut hi)) = (good, bad) {
        while (hi / lo - 1.0).abs() > search.rel_tol && trials < search.max_trials {
            let mid = (lo * hi).sqrt();
            trials += 1;
            if stable(mid)? {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        good = Some(lo);
        bad = Some(hi);
    }
    Ok(GainMargin {
        value: good,
        unstable_at: bad,
        trials,
    })
}

/// The delay margin, `stable(extra_frames)` the oracle.
pub fn delay_margin<E>(
    search: &Search,
    mut stable: impl FnMut(usize) -> Result<bool, E>,
) -> Result<DelayMargin, E> {
    let mut trials = 1;
    if !stable(0)? {
        return Ok(DelayMargin {
            frames: None,
            capped: false,
            trials,
        });
    }
    let (mut lo, mut hi) = (0usize, None);
    let mut e = 1usize;
    while e <= search.delay_cap_frames && trials < search.max_trials {
        trials += 1;
        if stable(e)? {
            lo = e;
            e *= 2;
        } else {
            hi = Some(e);
            break;
        }
    }
    if hi.is_none() && lo < search.delay_cap_frames && trials < search.max_trials {
        // Doubling stepped over the cap: the cap itself is the last trial.
        trials += 1;
        if stable(search.delay_cap_frames)? {
            lo = search.delay_cap_frames;
        } else {
            hi = Some(search.delay_cap_frames);
        }
    }
    if let Some(mut h) = hi {
        while h - lo > 1 && trials < search.max_trials {
            let mid = lo + (h - lo) / 2;
            trials += 1;
            if stable(mid)? {
                lo = mid;
            } else {
                h = mid;
            }
        }
    }
    Ok(DelayMargin {
        frames: Some(lo),
        capped: hi.is_none(),
        trials,
    })
}

/// A linear model's sampled loop with a state-feedback gain.
#[derive(Debug, Clone)]
pub struct DiscreteLoop {
    ad: DMatrix<f64>,
    /// Γ0 and Γ1 of the module doc ("Timing").
    now: DMatrix<f64>,
    lagged: Option<DMatrix<f64>>,
    k: DMatrix<f64>,
    delay_frames: usize,
    /// Per input: whether extra frames delay it (empty: every input).
    extra_on: Vec<bool>,
}

impl DiscreteLoop {
    /// `k` is inputs × states of the model `(a, b)`, in the model's units;
    /// the loop is sampled at `dt_s` with `delay_frames` of input delay.
    pub fn new(
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        k: &DMatrix<f64>,
        dt_s: f64,
        delay_frames: usize,
    ) -> Result<Self, MarginError> {
        Self::timed(a, b, k, &Timing::frames(dt_s, delay_frames))
    }

    /// [`DiscreteLoop::new`] with a lag on some states (module doc, "Timing").
    pub fn timed(
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        k: &DMatrix<f64>,
        timing: &Timing,
    ) -> Result<Self, MarginError> {
        if k.shape() != (b.ncols(), a.nrows()) {
            return Err(MarginError::Shape {
                rows: k.nrows(),
                cols: k.ncols(),
                inputs: b.ncols(),
                states: a.nrows(),
            });
        }
        let (ad, now, lagged) = timed_zoh(a, b, timing)?;
        Ok(DiscreteLoop {
            ad,
            now,
            lagged,
            k: k.clone(),
            delay_frames: timing.delay_frames,
            extra_on: vec![],
        })
    }

    /// Extra frames delay only the inputs marked (the plant's trial delays
    /// the controller's commands, not a stabilizer's: [`crate::sim::delayed`]).
    pub fn extra_delay_on(mut self, inputs: Vec<bool>) -> Self {
        self.extra_on = inputs;
        self
    }

    /// The closed-loop matrix with loop `input` scaled by `g` and
    /// `extra_frames` more delay.
    pub fn matrix(
        &self,
        input: usize,
        g: f64,
        extra_frames: usize,
    ) -> Result<DMatrix<f64>, MarginError> {
        let (n, m) = (self.ad.nrows(), self.now.ncols());
        if input >= m {
            return Err(MarginError::NoInput { input, inputs: m });
        }
        let mut gk = self.k.clone();
        gk.row_mut(input).scale_mut(g);
        let d = self.delay_frames;
        // Pending-command blocks: block j holds u_{k−1−j}.
        let blocks = d + extra_frames + usize::from(self.lagged.is_some());
        let size = n + blocks * m;
        let mut c = DMatrix::zeros(size, size);
        c.view_mut((0, 0), (n, n)).copy_from(&self.ad);
        // Each Γ's columns at their input's age: d (+1 for Γ1), plus the
        // extra frames on the inputs they delay.
        let delayed = |j: usize| {
            self.extra_on
                .get(j)
                .copied()
                .unwrap_or(self.extra_on.is_empty())
        };
        let split = |gamma: &DMatrix<f64>, late: bool| {
            let mut g = gamma.clone();
            for j in 0..m {
                if delayed(j) != late {
                    g.column_mut(j).fill(0.0);
                }
            }
            g
        };
        let mut terms = vec![];
        for (age, gamma) in
            std::iter::once((d, &self.now)).chain(self.lagged.iter().map(|g1| (d + 1, g1)))
        {
            terms.push((age, split(gamma, false)));
            terms.push((age + extra_frames, split(gamma, true)));
        }
        for (age, gamma) in &terms {
            let age = *age;
            // u_{k−age}: the fresh command is −GK x_k, an older one a block.
            if age == 0 {
                let closed = c.view((0, 0), (n, n)) - gamma * &gk;
                c.view_mut((0, 0), (n, n)).copy_from(&closed);
            } else {
                let col = n + (age - 1) * m;
                let sum = c.view((0, col), (n, m)) + gamma;
                c.view_mut((0, col), (n, m)).copy_from(&sum);
            }
        }
        if blocks > 0 {
            c.view_mut((n, 0), (m, n)).copy_from(&(-gk));
            for j in 1..blocks {
                c.view_mut((n + j * m, n + (j - 1) * m), (m, m))
                    .fill_with_identity();
            }
        }
        Ok(c)
    }

    /// The spectral radius of [`DiscreteLoop::matrix`].
    pub fn spectral_radius(
        &self,
        input: usize,
        g: f64,
        extra_frames: usize,
    ) -> Result<f64, MarginError> {
        let poles = eigenvalues(&self.matrix(input, g, extra_frames)?)?;
        Ok(poles.iter().map(|p| p.norm()).fold(0.0, f64::max))
    }

    pub fn stable(&self, input: usize, g: f64, extra_frames: usize) -> Result<bool, MarginError> {
        Ok(self.spectral_radius(input, g, extra_frames)? < 1.0 + NEUTRAL_TOL)
    }

    pub fn inputs(&self) -> usize {
        self.now.ncols()
    }

    /// The predicted gain margin of loop `input`.
    pub fn gain_margin(&self, search: &Search, input: usize) -> Result<GainMargin, MarginError> {
        gain_margin(search, |g| self.stable(input, g, 0))
    }

    /// The predicted delay margin (all loops delayed together).
    pub fn delay_margin(&self, search: &Search) -> Result<DelayMargin, MarginError> {
        delay_margin(search, |e| self.stable(0, 1.0, e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scalar(a: f64, b: f64, k: f64, dt: f64, d: usize) -> DiscreteLoop {
        DiscreteLoop::new(
            &DMatrix::from_element(1, 1, a),
            &DMatrix::from_element(1, 1, b),
            &DMatrix::from_element(1, 1, k),
            dt,
            d,
        )
        .unwrap()
    }

    #[test]
    fn integrator_gain_margin_is_known_in_closed_form() {
        // x' = u, u = −k x, no delay: x+ = (1 − g k dt) x, stable for
        // g k dt < 2, so the margin of k dt = 0.5 is 4 exactly.
        let l = scalar(0.0, 1.0, 5.0, 0.1, 0);
        let gm = l.gain_margin(&Search::default(), 0).unwrap();
        let (lo, hi) = (gm.value.unwrap(), gm.unstable_at.unwrap());
        assert!(lo <= 4.0 && 4.0 <= hi, "{lo} {hi}");
        assert!(hi / lo - 1.0 <= Search::default().rel_tol);
    }

    #[test]
    fn one_frame_of_delay_shrinks_the_integrator_margin_to_one() {
        // With one frame of delay: x+ = x − c u_prev, u = x, c = g k dt;
        // z² − z + c = 0 has |z| = √c on the stability boundary, so the
        // loop is stable for c < 1: margin 2 at k dt = 0.5.
        let l = scalar(0.0, 1.0, 5.0, 0.1, 1);
        let gm = l.gain_margin(&Search::default(), 0).unwrap();
        let (lo, hi) = (gm.value.unwrap(), gm.unstable_at.unwrap());
        assert!(lo <= 2.0 && 2.0 <= hi, "{lo} {hi}");
        // The matrix carries the pending command as a state.
        let m = l.matrix(0, 1.0, 0).unwrap();
        assert_eq!(m.shape(), (2, 2));
    }

    #[test]
    fn delay_margin_of_the_integrator() {
        // c = k dt = 0.2: stable with e extra frames while the root locus
        // of z^{e+1}(z − 1) + c stays inside; brute force over e and the
        // search must agree.
        let l = scalar(0.0, 1.0, 2.0, 0.1, 0);
        let brute = (0..40)
            .take_while(|&e| l.stable(0, 1.0, e).unwrap())
            .last()
            .unwrap();
        let dm = l.delay_margin(&Search::default()).unwrap();
        assert_eq!(dm.frames, Some(brute));
        assert!(!dm.capped);
        assert!(brute >= 1, "{brute}");
    }

    #[test]
    fn unstable_nominal_loops_search_downwards() {
        // k dt = 3 (g = 1 unstable); stable for g < 2/3.
        let l = scalar(0.0, 1.0, 30.0, 0.1, 0);
        let gm = l.gain_margin(&Search::default(), 0).unwrap();
        let (lo, hi) = (gm.value.unwrap(), gm.unstable_at.unwrap());
        assert!(lo <= 2.0 / 3.0 && 2.0 / 3.0 <= hi, "{lo} {hi}");
        assert_eq!(l.delay_margin(&Search::default()).unwrap().frames, None);
        // An open-loop-unstable plant with no feedback is stable nowhere.
        let l = scalar(1.0, 1.0, 0.0, 0.1, 0);
        assert_eq!(l.gain_margin(&Search::default(), 0).unwrap().value, None);
    }

    /// Bit-level rounding of the ZOH sums (a few ulps of entries ~1).
    const ROUNDING: f64 = 1e-12;

    #[test]
    fn a_whole_frame_lag_is_one_frame_of_delay() {
        // τ = dt on every state: Γ0 = 0, Γ1 = Γ(dt) B, the 1-frame loop.
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -4.0, -0.4]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        let k = DMatrix::from_row_slice(1, 2, &[2.0, 0.5]);
        let framed = DiscreteLoop::new(&a, &b, &k, 0.1, 1).unwrap();
        let lag = Timing {
            lag_s: 0.1,
            ..Timing::frames(0.1, 0)
        };
        let lagged = DiscreteLoop::timed(&a, &b, &k, &lag).unwrap();
        for (g, e) in [(1.0, 0), (3.0, 2)] {
            let (x, y) = (
                framed.matrix(0, g, e).unwrap(),
                lagged.matrix(0, g, e).unwrap(),
            );
            assert_eq!(x.shape(), y.shape());
            assert!((x - y).amax() < ROUNDING);
        }
        // Immediate states feel no lag: all immediate is the plain loop.
        let none = Timing {
            immediate: vec![true, true],
            ..lag
        };
        let plain = DiscreteLoop::new(&a, &b, &k, 0.1, 0).unwrap();
        let same = DiscreteLoop::timed(&a, &b, &k, &none).unwrap();
        assert!(
            (plain.matrix(0, 2.0, 1).unwrap() - same.matrix(0, 2.0, 1).unwrap()).amax() < ROUNDING
        );
    }

    #[test]
    fn a_fractional_lag_is_the_exact_delayed_zoh() {
        // The integrator x' = u with u held over the frame and felt τ late:
        // x_{k+1} = x_k + (dt − τ) u_k + τ u_{k−1} exactly.
        let (dt, tau) = (0.1, 0.03);
        let t = Timing {
            lag_s: tau,
            ..Timing::frames(dt, 0)
        };
        let l = DiscreteLoop::timed(
            &DMatrix::zeros(1, 1),
            &DMatrix::from_element(1, 1, 1.0),
            &DMatrix::from_element(1, 1, 2.0),
            &t,
        )
        .unwrap();
        let m = l.matrix(0, 1.0, 0).unwrap();
        // [x; u_{k−1}]: x+ = (1 − 2(dt − τ)) x + τ u_{k−1}, u_k = −2 x.
        let want = DMatrix::from_row_slice(2, 2, &[1.0 - 2.0 * (dt - tau), tau, -2.0, 0.0]);
        assert!((m - want).amax() < ROUNDING);
        // A lag longer than the frame, or a mask of the wrong size, is refused.
        let long = Timing {
            lag_s: 0.2,
            ..t.clone()
        };
        let one = DMatrix::from_element(1, 1, 1.0);
        assert!(matches!(
            DiscreteLoop::timed(&one, &one, &one, &long),
            Err(MarginError::Zoh(ZohError::Lag { .. }))
        ));
        let mask = Timing {
            immediate: vec![true, false],
            ..t
        };
        assert!(matches!(
            DiscreteLoop::timed(&one, &one, &one, &mask),
            Err(MarginError::Immediate { .. })
        ));
    }

    #[test]
    fn a_quarter_frame_lag_has_its_closed_form_margin() {
        // The integrator, k dt = 0.5, felt τ = dt/4 late: with c = g k,
        // x+ = (1 − c(dt − τ)) x − cτ x_prev, so the characteristic
        // polynomial is z² − (1 − 0.375 g) z + 0.125 g. Jury: |0.125 g| < 1
        // and 2 − 0.25 g > 0, both g < 8: twice the undelayed margin (4),
        // the lag damps the ZOH's overshoot.
        let one = DMatrix::from_element(1, 1, 1.0);
        let k = DMatrix::from_element(1, 1, 5.0);
        let t = Timing {
            lag_s: 0.025,
            ..Timing::frames(0.1, 0)
        };
        let l = DiscreteLoop::timed(&DMatrix::zeros(1, 1), &one, &k, &t).unwrap();
        let gm = l.gain_margin(&Search::default(), 0).unwrap();
        let (lo, hi) = (gm.value.unwrap(), gm.unstable_at.unwrap());
        assert!(lo <= 8.0 && 8.0 <= hi, "{lo} {hi}");
    }

    #[test]
    fn searches_stop_at_their_caps() {
        // A stable plant with a tiny gain stays stable at every gain tried.
        let l = scalar(-1.0, 1.0, 1e-6, 0.01, 0);
        let s = Search::default();
        let gm = l.gain_margin(&s, 0).unwrap();
        assert_eq!(gm.unstable_at, None);
        assert!(gm.value.unwrap() <= s.gain_cap);
        let dm = l.delay_margin(&s).unwrap();
        assert!(dm.capped);
        assert_eq!(dm.frames, Some(s.delay_cap_frames));
        assert!(dm.trials <= s.max_trials);
        assert!(matches!(
            l.matrix(1, 1.0, 0),
            Err(MarginError::NoInput { .. })
        ));
    }
}
