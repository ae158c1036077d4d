//! The discrete linear plant `x_{k+1} = Ad x_k + Bd u_k`, discretized by
//! the exact zero-order hold of [`crate::control::zoh`], with an optional
//! input delay of whole frames.
//!
//! The input delay exists because JSBSim applies a new control one frame
//! after the frame it was sent on: a ZOH prediction of a JSBSim run must see
//! the same lag to be comparable.

use crate::control::zoh::{zoh, ZohError};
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

/// A discrete linear plant with state `x` and an input delay of
/// `delay_frames` frames: the input given at step `k` acts on the step
/// from `k + delay_frames` to `k + delay_frames + 1`; before that, the
/// delay line holds zeros (the trim input, in deviation coordinates).
/// Optional disturbance inputs `d` (`x' = A x + B u + E d`, e.g. wind) act
/// without delay: the atmosphere does not wait for the flight computer.
#[derive(Debug, Clone)]
pub struct LinearPlant {
    ad: DMatrix<f64>,
    bd: DMatrix<f64>,
    ed: DMatrix<f64>,
    x: DVector<f64>,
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
        let mut plant = LinearPlant {
            x: DVector::zeros(ad.nrows()),
            bd: bed.columns(0, m).into_owned(),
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
        self.x = &self.ad * &self.x + &self.bd * applied + &self.ed * d;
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
