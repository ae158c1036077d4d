//! The discrete linear plant `x_{k+1} = Ad x_k + Bd u_k`, discretized by
//! the exact zero-order hold of [`crate::control::zoh`], with an optional
//! input delay of whole frames.
//!
//! The input delay exists because JSBSim applies a new control one frame
//! after the frame it was sent on: a ZOH prediction of a JSBSim run must see
//! the same lag to be comparable. When the host steps JSBSim several times
//! per frame, the delay is instead a lag of one integration step on the
//! rigid body's states ([`SubstepLag`], the exact lagged ZOH of
//! [`crate::control::zoh::zoh_lagged`]).

use crate::control::zoh::{zoh, zoh_lagged, ZohError};
use nalgebra::{DMatrix, DVector};
use std::collections::VecDeque;
use thiserror::Error;

/// Errors from discretizing or stepping a linear system.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum LinearError {
    #[error(transparent)]
    Zoh(#[from] ZohError),
    #[error("shape mismatch: {what} is {found_rows}×{found_cols}, expected {rows}×{cols}")]
    Shape {
        what: &'static str,
        found_rows: usize,
        found_cols: usize,
        rows: usize,
        cols: usize,
    },
    #[error("state became non-finite at step {step}")]
    NonFiniteState { step: usize },
}

fn shape(what: &'static str, m: &DMatrix<f64>, rows: usize, cols: usize) -> LinearError {
    LinearError::Shape {
        what,
        found_rows: m.nrows(),
        found_cols: m.ncols(),
        rows,
        cols,
    }
}

/// A lag shorter than the frame on some of the states: `lagged` per state
/// (a missing entry is not lagged) feel a new input `lag_s` after the
/// others.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SubstepLag {
    pub lag_s: f64,
    pub lagged: Vec<bool>,
}

/// A discrete linear plant with state `x` and an input delay of
/// `delay_frames` frames: the input given at step `k` acts on the step
/// from `k + delay_frames` to `k + delay_frames + 1`; before that, the
/// delay line holds zeros (the trim input, in deviation coordinates).
/// Optional disturbance inputs `d` (`x' = A x + B u + E d`, e.g. wind) act
/// without delay: the atmosphere does not wait for the flight computer.
/// With a [`SubstepLag`] the input applied in a frame also acts on the
/// lagged states for the first `lag_s` of the next one.
#[derive(Debug, Clone)]
pub struct LinearPlant {
    ad: DMatrix<f64>,
    bd: DMatrix<f64>,
    /// `Γ1` of [`zoh_lagged`]: the previous frame's input, on the lagged states.
    bd_lag: Option<DMatrix<f64>>,
    ed: DMatrix<f64>,
    x: DVector<f64>,
    /// The input applied in the previous frame (for `bd_lag`).
    previous: DVector<f64>,
    pending: VecDeque<DVector<f64>>,
    delay_frames: usize,
    steps: usize,
}

impl LinearPlant {
    /// Discretizes `(a, b)` at `dt_s` and starts at `x = 0`.
    pub fn new(
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        dt_s: f64,
        delay_frames: usize,
    ) -> Result<Self, LinearError> {
        Self::with_disturbance(a, b, &DMatrix::zeros(a.nrows(), 0), dt_s, delay_frames)
    }

    /// As [`LinearPlant::new`], with undelayed disturbance inputs entering
    /// through `e` (n×p), discretized with the same zero-order hold.
    pub fn with_disturbance(
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        e: &DMatrix<f64>,
        dt_s: f64,
        delay_frames: usize,
    ) -> Result<Self, LinearError> {
        Self::with_lag(a, b, e, dt_s, delay_frames, &SubstepLag::default())
    }

    /// As [`LinearPlant::with_disturbance`], with the input's `lag` on some
    /// states besides the whole frames of delay.
    pub fn with_lag(
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        e: &DMatrix<f64>,
        dt_s: f64,
        delay_frames: usize,
        lag: &SubstepLag,
    ) -> Result<Self, LinearError> {
        if e.nrows() != a.nrows() {
            return Err(shape("E", e, a.nrows(), e.ncols()));
        }
        if b.nrows() != a.nrows() {
            return Err(shape("B", b, a.nrows(), b.ncols()));
        }
        let m = b.ncols();
        let mut be = DMatrix::zeros(a.nrows(), m + e.ncols());
        be.columns_mut(0, m).copy_from(b);
        be.columns_mut(m, e.ncols()).copy_from(e);
        let (ad, bed) = zoh(a, &be, dt_s)?;
        let plain = || (bed.columns(0, m).into_owned(), None);
        // No lag (every plant but a sub-stepped JSBSim's prediction): the
        // joint ZOH above is the whole discretization.
        let (bd, bd_lag) = if lag.lag_s == 0.0 {
            plain()
        } else {
            match zoh_lagged(a, b, dt_s, lag.lag_s, &lag.lagged)? {
                (_, now, Some(lagged)) => (now, Some(lagged)),
                (_, _, None) => plain(),
            }
        };
        let mut plant = LinearPlant {
            x: DVector::zeros(ad.nrows()),
            bd,
            bd_lag,
            previous: DVector::zeros(m),
            ed: bed.columns(m, e.ncols()).into_owned(),
            ad,
            pending: VecDeque::with_capacity(delay_frames),
            delay_frames,
            steps: 0,
        };
        plant.reset(DVector::zeros(plant.n()))?;
        Ok(plant)
    }

    pub fn n(&self) -> usize {
        self.ad.nrows()
    }

    pub fn m(&self) -> usize {
        self.bd.ncols()
    }

    pub fn ad(&self) -> &DMatrix<f64> {
        &self.ad
    }

    pub fn bd(&self) -> &DMatrix<f64> {
        &self.bd
    }

    pub fn x(&self) -> &DVector<f64> {
        &self.x
    }

    /// Sets the state and empties the delay line.
    pub fn reset(&mut self, x0: DVector<f64>) -> Result<(), LinearError> {
        if x0.len() != self.n() {
            return Err(LinearError::Shape {
                what: "initial state",
                found_rows: x0.len(),
                found_cols: 1,
                rows: self.n(),
                cols: 1,
            });
        }
        self.x = x0;
        self.previous = DVector::zeros(self.m());
        self.pending.clear();
        self.pending.extend(std::iter::repeat_n(
            DVector::zeros(self.m()),
            self.delay_frames,
        ));
        self.steps = 0;
        Ok(())
    }

    /// Advances one frame with input `u` (subject to the delay) and returns
    /// the new state; a non-finite state is an error.
    pub fn step(&mut self, u: &DVector<f64>) -> Result<&DVector<f64>, LinearError> {
        self.step_disturbed(u, &DVector::zeros(self.ed.ncols()))
    }

    /// As [`LinearPlant::step`], with disturbance inputs `d` held over the
    /// frame.
    pub fn step_disturbed(
        &mut self,
        u: &DVector<f64>,
        d: &DVector<f64>,
    ) -> Result<&DVector<f64>, LinearError> {
        if d.len() != self.ed.ncols() {
            return Err(LinearError::Shape {
                what: "disturbance",
                found_rows: d.len(),
                found_cols: 1,
                rows: self.ed.ncols(),
                cols: 1,
            });
        }
        if u.len() != self.m() {
            return Err(LinearError::Shape {
                what: "input",
                found_rows: u.len(),
                found_cols: 1,
                rows: self.m(),
                cols: 1,
            });
        }
        self.pending.push_back(u.clone());
        let applied = self
            .pending
            .pop_front()
            .expect("the delay line holds delay_frames + 1 entries after the push");
        self.x = &self.ad * &self.x + &self.bd * &applied + &self.ed * d;
        if let Some(bd_lag) = &self.bd_lag {
            self.x += bd_lag * &self.previous;
            self.previous = applied;
        }
        self.steps += 1;
        if self.x.iter().any(|v| !v.is_finite()) {
            return Err(LinearError::NonFiniteState { step: self.steps });
        }
        Ok(&self.x)
    }
}

/// Simulates `x' = A x + B u` from `x0` under the piecewise-constant inputs
/// `inputs[k]` held over `[k dt, (k+1) dt)`; returns the states at
/// `t = 0, dt, …, len·dt` (`inputs.len() + 1` rows), like `scipy.signal.dlsim`
/// on the ZOH system.
pub fn lsim(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    dt_s: f64,
    x0: DVector<f64>,
    inputs: &[DVector<f64>],
) -> Result<Vec<DVector<f64>>, LinearError> {
    let mut plant = LinearPlant::new(a, b, dt_s, 0)?;
    plant.reset(x0)?;
    let mut out = Vec::with_capacity(inputs.len() + 1);
    out.push(plant.x().clone());
    for u in inputs {
        out.push(plant.step(u)?.clone());
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two discretizations of the same system, or one against a closed
    /// form, agree to a few ulps of the entries' size (see `control::zoh`).
    const TOL: f64 = 1e-12;

    #[test]
    fn input_delay_shifts_the_response_by_whole_frames() {
        let a = DMatrix::from_element(1, 1, -1.0);
        let b = DMatrix::from_element(1, 1, 1.0);
        let u = DVector::from_element(1, 1.0);
        let mut now = LinearPlant::new(&a, &b, 0.01, 0).unwrap();
        let mut late = LinearPlant::new(&a, &b, 0.01, 2).unwrap();
        let mut xs_now = vec![];
        let mut xs_late = vec![];
        for _ in 0..10 {
            xs_now.push(now.step(&u).unwrap()[0]);
            xs_late.push(late.step(&u).unwrap()[0]);
        }
        assert_eq!(&xs_late[..2], &[0.0, 0.0]);
        for k in 0..8 {
            assert!((xs_late[k + 2] - xs_now[k]).abs() < TOL);
        }
    }

    #[test]
    fn a_substep_lag_is_the_host_stepping_the_lagged_states_one_step_late() {
        // The host's frame of 10 integration steps: the lagged states see
        // the new input from the second step on, the first state from the
        // first. Stepped at the integration step with plain ZOHs, that is
        // the frame's lagged ZOH (the sums differ in rounding only).
        let a = DMatrix::from_row_slice(3, 3, &[-2.0, 1.0, 0.0, 0.5, -1.0, 3.0, 0.0, -4.0, -0.3]);
        let b = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.4, -1.0, 2.0, 0.3]);
        let (dt_s, substeps) = (0.01, 10);
        let h = dt_s / f64::from(substeps);
        let lag = SubstepLag {
            lag_s: h,
            lagged: vec![false, true, true],
        };
        let e = DMatrix::zeros(3, 0);
        let mut frame = LinearPlant::with_lag(&a, &b, &e, dt_s, 0, &lag).unwrap();
        let mut b_now = b.clone();
        b_now.rows_mut(1, 2).fill(0.0);
        let b_lag = &b - &b_now;
        let (phi, g_now) = zoh(&a, &b_now, h).unwrap();
        let (_, g_lag) = zoh(&a, &b_lag, h).unwrap();
        let mut x = DVector::zeros(3);
        let mut previous = DVector::zeros(2);
        for k in 0..40 {
            let u = DVector::from_vec(vec![
                (0.3 * f64::from(k)).sin(),
                if k < 20 { 1.0 } else { -0.5 },
            ]);
            for j in 0..substeps {
                let lagged_input = if j == 0 { &previous } else { &u };
                x = &phi * &x + &g_now * &u + &g_lag * lagged_input;
            }
            previous = u.clone();
            let got = frame.step(&u).unwrap();
            assert!((got - &x).amax() < TOL, "frame {k}: {got} against {x}");
        }
        // Not vacuous: without the lag the frame differs by far more.
        let mut plain = LinearPlant::new(&a, &b, dt_s, 0).unwrap();
        let u = DVector::from_vec(vec![1.0, 1.0]);
        let (x_plain, x_lag) = (plain.step(&u).unwrap().clone(), {
            frame.reset(DVector::zeros(3)).unwrap();
            frame.step(&u).unwrap().clone()
        });
        assert!((x_plain - x_lag).amax() > 1e-5);
        // A lag longer than the frame is refused.
        let long = SubstepLag {
            lag_s: 2.0 * dt_s,
            ..lag
        };
        assert!(matches!(
            LinearPlant::with_lag(&a, &b, &e, dt_s, 0, &long),
            Err(LinearError::Zoh(ZohError::Lag { .. }))
        ));
    }

    #[test]
    fn disturbance_inputs_are_not_delayed() {
        // x' = −x + u + d: with a 3-frame input delay, d acts at once and
        // exactly like an undelayed u would.
        let a = DMatrix::from_element(1, 1, -1.0);
        let b = DMatrix::from_element(1, 1, 1.0);
        let one = DVector::from_element(1, 1.0);
        let zero = DVector::from_element(1, 0.0);
        let mut via_d = LinearPlant::with_disturbance(&a, &b, &b, 0.1, 3).unwrap();
        let mut via_u = LinearPlant::new(&a, &b, 0.1, 0).unwrap();
        for _ in 0..5 {
            let xd = via_d.step_disturbed(&zero, &one).unwrap()[0];
            let xu = via_u.step(&one).unwrap()[0];
            assert!((xd - xu).abs() < TOL);
        }
        assert!(via_d.step_disturbed(&zero, &DVector::zeros(2)).is_err());
    }

    #[test]
    fn bad_input_is_an_error_not_a_nan() {
        let b = DMatrix::from_element(1, 1, 1.0);
        assert!(matches!(
            LinearPlant::new(&b, &b, 0.0, 0),
            Err(LinearError::Zoh(ZohError::BadStep { .. }))
        ));
        let mut p = LinearPlant::new(&DMatrix::from_element(1, 1, 500.0), &b, 1.0, 0).unwrap();
        let grow = DVector::from_element(1, 0.0);
        p.reset(DVector::from_element(1, 1.0)).unwrap();
        let mut failed = false;
        for _ in 0..10 {
            if p.step(&grow).is_err() {
                failed = true;
                break;
            }
        }
        assert!(failed, "e^500 per step must overflow within 10 steps");
    }

    #[test]
    fn lsim_of_a_double_integrator_under_unit_input_is_t_squared_over_two() {
        // x'' = 1 from rest: x(t) = t²/2, x'(t) = t, exactly, under a ZOH.
        let dt = 0.125;
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        let u = vec![DVector::from_element(1, 1.0); 8];
        let xs = lsim(&a, &b, dt, DVector::zeros(2), &u).unwrap();
        assert_eq!(xs.len(), 9);
        for (k, x) in xs.iter().enumerate() {
            let t = k as f64 * dt;
            assert!(
                (x[0] - t * t / 2.0).abs() < TOL && (x[1] - t).abs() < TOL,
                "{k}: {x}"
            );
        }
    }
}
