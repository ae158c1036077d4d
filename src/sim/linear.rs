//! Exact zero-order-hold discretization and the discrete linear plant
//! `x_{k+1} = Ad x_k + Bd u_k`, with an optional input delay of whole frames.
//!
//! `Ad = e^{A dt}` and `Bd = ∫_0^dt e^{A s} ds B` are read off the
//! exponential of the augmented matrix `[[A, B], [0, 0]] dt` (Van Loan), so
//! a stiff closed loop (the paper's DEFC has a pole at -627 1/s) is exact at
//! any frame rate, unlike Euler. The exponential is our own scaled Padé with
//! squaring: the input is checked finite, the number of squarings is capped,
//! and the result is checked finite, so a bad model is an `Err`, not a NaN
//! or a panic inside a library solver.
//!
//! The input delay exists because JSBSim applies a new control one frame
//! after the frame it was sent on: a ZOH prediction of a JSBSim run must see
//! the same lag to be comparable.

use nalgebra::{DMatrix, DVector};
use std::collections::VecDeque;
use thiserror::Error;

/// Errors from discretizing or stepping a linear system.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum LinearError {
    #[error("time step {dt_s} s must be finite and positive")]
    BadStep { dt_s: f64 },
    #[error("matrix exponential: input has a non-finite entry at ({row}, {col})")]
    NonFiniteInput { row: usize, col: usize },
    #[error("matrix exponential: 1-norm {norm:e} of A·dt is too large (more than {MAX_SQUARINGS} squarings)")]
    TooLarge { norm: f64 },
    #[error("matrix exponential: the Padé denominator is singular")]
    Singular,
    #[error("matrix exponential: result is not finite (A·dt 1-norm {norm:e})")]
    NonFiniteResult { norm: f64 },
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

/// Cap on squarings in the exponential: 2^64 times the Padé radius is far
/// beyond any `A dt` that can have a finite exponential in f64.
pub const MAX_SQUARINGS: u32 = 64;

/// Norm below which the [6/6] Padé approximant is used unscaled: for
/// `‖X‖₁ ≤ 1/2` its relative error is below 3.4e-16 (Golub & Van Loan,
/// Matrix Computations, 3rd ed., §11.3.1, bound with p = q = 6).
const PADE_RADIUS: f64 = 0.5;

/// [6/6] Padé coefficients `c_k = (12-k)! 6! / (12! k! (6-k)!)`.
const PADE6: [f64; 7] = [
    1.0,
    0.5,
    5.0 / 44.0,
    1.0 / 66.0,
    1.0 / 792.0,
    1.0 / 15840.0,
    1.0 / 665280.0,
];

/// `e^X` for a square matrix by scaled [6/6] Padé and squaring.
pub fn expm(x: &DMatrix<f64>) -> Result<DMatrix<f64>, LinearError> {
    let n = x.nrows();
    if x.ncols() != n {
        return Err(LinearError::Shape {
            what: "expm argument",
            found_rows: n,
            found_cols: x.ncols(),
            rows: n,
            cols: n,
        });
    }
    if let Some(idx) = x.iter().position(|v| !v.is_finite()) {
        // Column-major storage.
        return Err(LinearError::NonFiniteInput {
            row: idx % n,
            col: idx / n,
        });
    }
    let norm = norm1(x);
    let squarings = if norm > PADE_RADIUS {
        (norm / PADE_RADIUS).log2().ceil() as u32
    } else {
        0
    };
    if squarings > MAX_SQUARINGS {
        return Err(LinearError::TooLarge { norm });
    }
    let xs = x / 2f64.powi(squarings as i32);
    // Even and odd parts of the numerator; the denominator is N(-X).
    let eye = DMatrix::<f64>::identity(n, n);
    let mut power = eye.clone();
    let mut even = eye.clone() * PADE6[0];
    let mut odd = DMatrix::<f64>::zeros(n, n);
    for (k, c) in PADE6.iter().enumerate().skip(1) {
        power = &power * &xs;
        if k % 2 == 0 {
            even += &power * *c;
        } else {
            odd += &power * *c;
        }
    }
    let num = &even + &odd;
    let den = &even - &odd;
    let mut result = den.lu().solve(&num).ok_or(LinearError::Singular)?;
    for _ in 0..squarings {
        result = &result * &result;
    }
    if result.iter().any(|v| !v.is_finite()) {
        return Err(LinearError::NonFiniteResult { norm });
    }
    Ok(result)
}

fn norm1(x: &DMatrix<f64>) -> f64 {
    x.column_iter()
        .map(|c| c.iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// The zero-order-hold discretization `(Ad, Bd)` of `x' = A x + B u` with
/// step `dt_s` (what `scipy.signal.cont2discrete(..., method='zoh')` returns).
pub fn zoh(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    dt_s: f64,
) -> Result<(DMatrix<f64>, DMatrix<f64>), LinearError> {
    if !(dt_s.is_finite() && dt_s > 0.0) {
        return Err(LinearError::BadStep { dt_s });
    }
    let n = a.nrows();
    if a.ncols() != n {
        return Err(shape("A", a, n, n));
    }
    if b.nrows() != n {
        return Err(shape("B", b, n, b.ncols()));
    }
    let m = b.ncols();
    let mut aug = DMatrix::<f64>::zeros(n + m, n + m);
    aug.view_mut((0, 0), (n, n)).copy_from(&(a * dt_s));
    aug.view_mut((0, n), (n, m)).copy_from(&(b * dt_s));
    let e = expm(&aug)?;
    Ok((
        e.view((0, 0), (n, n)).into_owned(),
        e.view((0, n), (n, m)).into_owned(),
    ))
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
    use proptest::prelude::*;

    /// Closed forms evaluated in f64 and the scaled Padé agree to a few ulps
    /// of the entries' size; 1e-12 leaves room for the squarings.
    const TOL: f64 = 1e-12;

    fn max_abs_diff(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
        (a - b).abs().max()
    }

    #[test]
    fn first_order_lag_matches_the_closed_form() {
        // x' = -a x + b u: Ad = e^{-a dt}, Bd = b (1 - e^{-a dt}) / a.
        let (a, b, dt) = (3.0, 2.0, 0.1);
        let (ad, bd) = zoh(
            &DMatrix::from_element(1, 1, -a),
            &DMatrix::from_element(1, 1, b),
            dt,
        )
        .unwrap();
        let e = f64::exp(-a * dt);
        assert!((ad[(0, 0)] - e).abs() < TOL);
        assert!((bd[(0, 0)] - b * (1.0 - e) / a).abs() < TOL);
    }

    #[test]
    fn double_integrator_matches_the_closed_form() {
        // x'' = u: Ad = [[1, dt], [0, 1]], Bd = [dt²/2, dt].
        let dt = 0.37;
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        let (ad, bd) = zoh(&a, &b, dt).unwrap();
        assert!(max_abs_diff(&ad, &DMatrix::from_row_slice(2, 2, &[1.0, dt, 0.0, 1.0])) < TOL);
        assert!(max_abs_diff(&bd, &DMatrix::from_row_slice(2, 1, &[dt * dt / 2.0, dt])) < TOL);
    }

    #[test]
    fn rotation_generator_gives_cos_and_sin_with_squarings() {
        // ‖X‖₁ = 20 forces 6 squarings; e^{[[0, w], [-w, 0]]} is a rotation.
        let w = 20.0;
        let e = expm(&DMatrix::from_row_slice(2, 2, &[0.0, w, -w, 0.0])).unwrap();
        let r = DMatrix::from_row_slice(2, 2, &[w.cos(), w.sin(), -w.sin(), w.cos()]);
        assert!(max_abs_diff(&e, &r) < 1e-11, "{e}");
    }

    #[test]
    #[rustfmt::skip]
    fn paper_model_matches_scipy_cont2discrete() {
        // scipy 1.17.1: cont2discrete((A, B, eye(5), zeros((5, 2))), 0.01,
        // method='zoh') on aircraft/xcell60/linear/paper-10mph.json.
        let ad_ref = DMatrix::from_row_slice(5, 5, &[
            0.9967336237644223, -8.111163743852062e-05, -0.09947469400379294, 0.09756693700938578, 0.11019120922334115,
            -0.0025500518713044863, 0.9795979990599003, 0.0007597088823387475, -0.000126006380317997, 4.0100687717011345,
            0.019189750844749425, -5.779687153947873e-07, 0.994385107890375, 0.0009387666710554688, 0.0010755524716121948,
            -1.8862133290063726e-05, 0.009931426933930197, -0.0006157543482620538, 0.9999993832925661, 0.020401367202941875,
            3.649120629926643e-05, -0.009526724044414639, -4.715608447417908e-06, 1.6005385593652431e-06, 0.9000516201154849,
        ]);
        let bd_ref = DMatrix::from_row_slice(5, 2, &[
            -0.1028683549253989, 0.01961209295381524,
            -0.15906250752790266, 0.715483816664396,
            1.1734970835963054, 0.00012671267672368803,
            -0.0011636502138651942, 0.0024048054513561468,
            0.0007760561403242741, 0.33410238276861515,
        ]);
        let model = crate::model::LinearModel::load(
            concat!(env!("CARGO_MANIFEST_DIR"), "/aircraft/xcell60/linear/paper-10mph.json"),
        )
        .unwrap();
        let (ad, bd) = zoh(&model.a, &model.b, 0.01).unwrap();
        // scipy uses its own expm (Al-Mohy & Higham); both are ~1e-15 accurate.
        assert!(max_abs_diff(&ad, &ad_ref) < TOL);
        assert!(max_abs_diff(&bd, &bd_ref) < TOL);
    }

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
        let a = DMatrix::from_row_slice(1, 1, &[f64::NAN]);
        let b = DMatrix::from_element(1, 1, 1.0);
        assert!(matches!(
            zoh(&a, &b, 0.1),
            Err(LinearError::NonFiniteInput { .. })
        ));
        assert!(matches!(zoh(&b, &b, 0.0), Err(LinearError::BadStep { .. })));
        assert!(matches!(
            expm(&DMatrix::from_element(1, 1, 1e300)),
            Err(LinearError::TooLarge { .. }) | Err(LinearError::NonFiniteResult { .. })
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

    proptest! {
        /// Semigroup identity: two ZOH steps of dt equal one of 2 dt, for
        /// random 3×3 systems.
        #[test]
        fn two_half_steps_equal_one_full_step(
            entries in proptest::collection::vec(-3.0f64..3.0, 9),
            bentries in proptest::collection::vec(-3.0f64..3.0, 3),
            dt in 0.001f64..0.5,
        ) {
            let a = DMatrix::from_row_slice(3, 3, &entries);
            let b = DMatrix::from_row_slice(3, 1, &bentries);
            let (ad1, bd1) = zoh(&a, &b, dt).unwrap();
            let (ad2, bd2) = zoh(&a, &b, 2.0 * dt).unwrap();
            let scale = 1.0 + ad2.abs().max() + bd2.abs().max();
            prop_assert!(max_abs_diff(&(&ad1 * &ad1), &ad2) < 1e-11 * scale);
            prop_assert!(max_abs_diff(&(&ad1 * &bd1 + &bd1), &bd2) < 1e-11 * scale);
        }
    }
}
