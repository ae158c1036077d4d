//! One design point: the loop a gain `K` closes on one linear model, as the
//! design judges it, in continuous time (the paper) or in discrete time at
//! the controller's frame rate with the input delay and the servos.
//!
//! Every point is the map `K ↦ A_cl(K) = A₀ − G K S`, where `S = [I 0]`
//! picks the fed-back states (the first `n_k` of the loop's state), plus the
//! perturbation channel `(E, H)` of the robustness measure:
//!
//! - **Continuous** (`x' = Ax + Bu`, `u = −Kx`): `A₀ = A`, `G = B`, the
//!   robustness is the complex stability radius `r_c(A_cl, E, H)` of the
//!   paper.
//! - **Discrete** at frame time `T` with a delay of `N` frames: the plant is
//!   the zero-order-hold discretization `(A_d, B_d)` of the model (the
//!   controller holds each command for a frame), and the command computed
//!   at frame `k` from the state sampled at frame `k` reaches the plant at
//!   frame `k + N` (JSBSim applies a command one frame after it is sent,
//!   hence `N = 1` by default). The loop's state is
//!   `ξ = [x; d₁; …; d_N]` with `d₁` the newest command in the delay line:
//!   `d₁⁺ = −K x`, `d_j⁺ = d_{j−1}`, `x⁺ = A_d x + B_d d_N` (for `N = 0`,
//!   `x⁺ = (A_d − B_d K) x`). The robustness is the discrete complex
//!   stability radius over the unit circle (`control::dhinf`) with the
//!   perturbation `A → A + EΔH` of the model entering the discrete plant as
//!   its one-step effect `E_d = ∫₀ᵀ e^{As} ds · E` on the plant rows
//!   (zero on the delay line), `H_d = [H 0]`: as `T → 0` with no delay,
//!   `r_d → r_c` (tested in `control::dhinf`), so the two measures are on
//!   one scale. The stability radius of the continuous equivalent was the
//!   alternative; it has no exact form for a loop with a delay line.
//!
//! **Servo models.** A model whose name ends in `-servo` lists the design
//! states first, then one servo state per input (its inputs are the servo
//! commands); the gain feeds back the design states only, the servo states
//! being part of the plant. Every other model feeds back all its states.

use crate::control::{
    self, ControlError, DiscreteHinfWorkspace, HinfWorkspace, RadiusSearch, RegionCheck, Wedge,
};
use crate::control::{zoh, ZohError};
use crate::model::{LinearModel, Signal};
use nalgebra::DMatrix;
use num_complex::Complex64;
use thiserror::Error;

/// The input delay of a discrete design unless one is given (frames): JSBSim
/// applies a command one frame after it is sent (module doc).
pub const DEFAULT_DELAY_FRAMES: usize = 1;

/// The suffix of a servo-augmented model's name (see the module doc).
pub const SERVO_SUFFIX: &str = "-servo";

#[derive(Debug, Error)]
pub enum PointError {
    #[error(transparent)]
    Control(#[from] ControlError),
    #[error("discretizing model {model:?} at {rate_hz} Hz: {source}")]
    Discretize {
        model: String,
        rate_hz: f64,
        source: ZohError,
    },
    #[error("rate {rate_hz} Hz must be finite and positive")]
    BadRate { rate_hz: f64 },
    #[error("servo model {model:?} has {n} states for {m} inputs: it needs at least one design state before the {m} servo states")]
    ServoShape { model: String, n: usize, m: usize },
    #[error("a design needs at least one model")]
    NoPoints,
    #[error("models {first:?} and {other:?} do not fit one gain: (inputs, fed-back states) {first_shape:?} vs {other_shape:?}")]
    Mismatch {
        first: String,
        other: String,
        first_shape: (usize, usize),
        other_shape: (usize, usize),
    },
    #[error("gain is {rows}×{cols} but the design on {model:?} needs {m}×{n} (inputs × fed-back states)")]
    GainShape {
        rows: usize,
        cols: usize,
        m: usize,
        n: usize,
        model: String,
    },
    #[error("a delay of {delay_frames} frames on model {model:?} ({n} states, {m} inputs) makes a loop of more than {MAX_LOOP_STATES} states (each frame of delay adds one per input)")]
    LoopTooLarge {
        model: String,
        n: usize,
        m: usize,
        delay_frames: usize,
    },
    #[error("servo model {model:?}: its servo block (the last rows and columns of A, one per input) is singular, so the servos have no steady state to design the feedback states on")]
    SingularServo { model: String },
}

impl PointError {
    /// Whether the model, gain or settings given are at fault (exit 2), not
    /// the numerics (a failed eigenvalue, Riccati or H∞ computation, or a
    /// matrix exponential that would not converge: exit 3).
    pub fn is_input(&self) -> bool {
        match self {
            PointError::Control(_) => false,
            PointError::Discretize { source, .. } => match source {
                ZohError::BadStep { .. } | ZohError::Shape { .. } | ZohError::Lag { .. } => true,
                ZohError::Expm(_) => false,
            },
            PointError::BadRate { .. }
            | PointError::ServoShape { .. }
            | PointError::NoPoints
            | PointError::Mismatch { .. }
            | PointError::GainShape { .. }
            | PointError::LoopTooLarge { .. }
            | PointError::SingularServo { .. } => true,
        }
    }
}

/// How the loop is closed: continuously, or at a frame rate with a delay.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Timing {
    Continuous,
    Discrete { rate_hz: f64, delay_frames: usize },
}

impl Timing {
    /// Frame time (s) of a discrete timing.
    pub fn dt_s(&self) -> Option<f64> {
        match self {
            Timing::Continuous => None,
            Timing::Discrete { rate_hz, .. } => Some(1.0 / rate_hz),
        }
    }
}

/// What one gain achieves at one point.
#[derive(Debug, Clone)]
pub struct PointAssessment {
    /// Closed-loop poles: in the s-plane (continuous) or the z-plane.
    pub poles: Vec<Complex64>,
    pub region: RegionCheck,
    /// r_c or r_d; 0 when the loop is unstable.
    pub robustness: f64,
}

/// One closed loop of a point loaded for its robustness measure
/// ([`DesignPoint::load_robustness`]), buffers kept across loads.
#[derive(Debug, Clone, Default)]
pub struct RobustnessWorkspace {
    continuous: HinfWorkspace,
    discrete: DiscreteHinfWorkspace,
}

/// One model's closed-loop map `K ↦ A₀ − G K S` with its `(E, H)`.
#[derive(Debug, Clone)]
pub struct DesignPoint {
    pub model_name: String,
    pub timing: Timing,
    a0: DMatrix<f64>,
    g: DMatrix<f64>,
    /// Fed-back states: the first `n_k` of the loop's state.
    n_k: usize,
    /// The fed-back states' names and units (the model's first `n_k`).
    fed_back: Vec<Signal>,
    e: DMatrix<f64>,
    h: DMatrix<f64>,
    /// Discrete only (zero in continuous time): how an error in the
    /// measurement of each fed-back state enters the loop's next state
    /// other than through the gain. The law's integrators sum the measured
    /// state (forward Euler, [`super::integral`]), so an integrator's row
    /// is `T` times its row of the model's `A` on the fed-back states.
    measured_into_state: DMatrix<f64>,
}

/// Most states of a discrete loop, the model's and its delay line's. The
/// loop's poles are a dense eigenvalue problem, cubic in its size, solved
/// for every gain a design tries: 256 states is a few tens of milliseconds
/// a solve (a 64-state model with three frames of four inputs' delay fits);
/// the 2,005 states of a 1,000-frame delay on the paper's model took
/// minutes in a run's preflight.
pub const MAX_LOOP_STATES: usize = 256;

/// Number of states a gain feeds back on `model` (module doc).
pub fn feedback_states(model: &LinearModel) -> Result<usize, PointError> {
    let (n, m) = (model.n(), model.m());
    if !model.name.ends_with(SERVO_SUFFIX) {
        return Ok(n);
    }
    if n <= m {
        return Err(PointError::ServoShape {
            model: model.name.clone(),
            n,
            m,
        });
    }
    Ok(n - m)
}

impl DesignPoint {
    /// The point of `model` closed with `timing`.
    pub fn new(model: &LinearModel, timing: Timing) -> Result<Self, PointError> {
        let n_k = feedback_states(model)?;
        let (n, m) = (model.n(), model.m());
        let (a0, g, e, h, measured_into_state) = match timing {
            Timing::Continuous => (
                model.a.clone(),
                model.b.clone(),
                model.e.clone(),
                model.h.clone(),
                DMatrix::zeros(n, n_k),
            ),
            Timing::Discrete {
                rate_hz,
                delay_frames,
            } => {
                if !(rate_hz.is_finite() && rate_hz > 0.0) {
                    return Err(PointError::BadRate { rate_hz });
                }
                let size = delay_frames
                    .checked_mul(m)
                    .and_then(|d| d.checked_add(n))
                    .filter(|&size| size <= MAX_LOOP_STATES)
                    .ok_or_else(|| PointError::LoopTooLarge {
                        model: model.name.clone(),
                        n,
                        m,
                        delay_frames,
                    })?;
                let dt_s = 1.0 / rate_hz;
                let err = |source| PointError::Discretize {
                    model: model.name.clone(),
                    rate_hz,
                    source,
                };
                let (ad, bd) = zoh(&model.a, &model.b, dt_s).map_err(err)?;
                let (_, ed) = zoh(&model.a, &model.e, dt_s).map_err(err)?;
                let mut a0 = DMatrix::zeros(size, size);
                a0.view_mut((0, 0), (n, n)).copy_from(&ad);
                let mut g = DMatrix::zeros(size, m);
                if delay_frames == 0 {
                    g.view_mut((0, 0), (n, m)).copy_from(&bd);
                } else {
                    // x⁺ = A_d x + B_d d_N; d_j⁺ = d_{j−1}; d₁⁺ = −K x.
                    a0.view_mut((0, n + (delay_frames - 1) * m), (n, m))
                        .copy_from(&bd);
                    for j in 1..delay_frames {
                        let (row, col) = (n + j * m, n + (j - 1) * m);
                        a0.view_mut((row, col), (m, m))
                            .copy_from(&DMatrix::identity(m, m));
                    }
                    g.view_mut((n, 0), (m, m))
                        .copy_from(&DMatrix::identity(m, m));
                }
                let mut e = DMatrix::zeros(size, model.e.ncols());
                e.view_mut((0, 0), (n, model.e.ncols())).copy_from(&ed);
                let mut h = DMatrix::zeros(model.h.nrows(), size);
                h.view_mut((0, 0), (model.h.nrows(), n)).copy_from(&model.h);
                let mut measured_into_state = DMatrix::zeros(size, n_k);
                for (i, state) in model.states.iter().enumerate().take(n_k) {
                    if super::integral::integrated_state(&state.name).is_some() {
                        for j in 0..n_k {
                            measured_into_state[(i, j)] = dt_s * model.a[(i, j)];
                        }
                    }
                }
                (a0, g, e, h, measured_into_state)
            }
        };
        Ok(DesignPoint {
            model_name: model.name.clone(),
            timing,
            a0,
            g,
            n_k,
            fed_back: model.states[..n_k].to_vec(),
            e,
            h,
            measured_into_state,
        })
    }

    /// The loop's open-loop matrix `A₀` (module doc).
    pub fn open_loop_matrix(&self) -> &DMatrix<f64> {
        &self.a0
    }

    /// The perturbation channel `(E, H)` of the robustness measure (module
    /// doc: `(E_d, H_d)` in discrete time).
    pub fn perturbation(&self) -> (&DMatrix<f64>, &DMatrix<f64>) {
        (&self.e, &self.h)
    }

    /// The loop's input matrix `G`: the command's entry into the loop state.
    pub fn input_matrix(&self) -> &DMatrix<f64> {
        &self.g
    }

    /// How a measurement error enters the loop's next state other than
    /// through the gain (see the field's doc; zero in continuous time).
    pub fn measured_into_state(&self) -> &DMatrix<f64> {
        &self.measured_into_state
    }

    /// Number of inputs (rows of `K`).
    pub fn m(&self) -> usize {
        self.g.ncols()
    }

    /// Number of fed-back states (columns of `K`).
    pub fn n_k(&self) -> usize {
        self.n_k
    }

    /// The fed-back states' names and units.
    pub fn fed_back_states(&self) -> &[Signal] {
        &self.fed_back
    }

    /// Size of the closed loop's state.
    pub fn size(&self) -> usize {
        self.a0.nrows()
    }

    /// Writes `A₀ − G K S` for the row-major gain `k` (m × `cols`, on the
    /// first `cols` states of the loop) into `out` (size × size, row-major).
    pub fn closed_loop_rows(&self, k: &[f64], cols: usize, out: &mut Vec<f64>) {
        let (size, m, nk) = (self.size(), self.m(), cols);
        out.clear();
        out.resize(size * size, 0.0);
        for i in 0..size {
            for j in 0..size {
                let mut v = self.a0[(i, j)];
                if j < nk {
                    for l in 0..m {
                        v -= self.g[(i, l)] * k[l * nk + j];
                    }
                }
                out[i * size + j] = v;
            }
        }
    }

    /// `A₀ − G K S` as a matrix. `K` has `n_k` columns: a gain on the
    /// design states, the only states a control law feeds back.
    pub fn closed_loop(&self, k: &DMatrix<f64>) -> Result<DMatrix<f64>, PointError> {
        if k.shape() != (self.m(), self.n_k) {
            return Err(PointError::GainShape {
                rows: k.nrows(),
                cols: k.ncols(),
                m: self.m(),
                n: self.n_k,
                model: self.model_name.clone(),
            });
        }
        let cols = k.ncols();
        let rows: Vec<f64> = (0..self.m())
            .flat_map(|i| (0..cols).map(move |j| (i, j)))
            .map(|(i, j)| k[(i, j)])
            .collect();
        let mut out = Vec::new();
        self.closed_loop_rows(&rows, cols, &mut out);
        let size = self.size();
        Ok(DMatrix::from_row_slice(size, size, &out))
    }

    /// The region check of this point's poles (s- or z-plane).
    pub fn check(&self, wedge: &Wedge, poles: &[Complex64]) -> RegionCheck {
        match self.timing.dt_s() {
            None => wedge.check(poles),
            Some(dt_s) => wedge.check_discrete(poles, dt_s),
        }
    }

    /// The robustness of a closed loop of this point: r_c or r_d.
    pub fn robustness(
        &self,
        acl: &DMatrix<f64>,
        workspace: &mut HinfWorkspace,
    ) -> Result<f64, ControlError> {
        match self.timing {
            Timing::Continuous => workspace.stability_radius(acl, &self.e, &self.h),
            Timing::Discrete { .. } => control::discrete_stability_radius(acl, &self.e, &self.h),
        }
    }

    /// Loads the closed loop `acl` of this point into `workspace` and
    /// returns a lower bound on the norm behind its robustness (`1/r_c` or
    /// `1/r_d`): the gain at `ω = 0` (continuous) or the larger of those at
    /// `z = ±1` (discrete). They are starts of the exact norm's iteration,
    /// computed the same way, so [`DesignPoint::loaded_robustness_above`] is never
    /// above `1 / bound`, not even by rounding. The design search uses it to
    /// reject a trial before its level set (and its noise measure).
    pub fn load_robustness(
        &self,
        acl: &DMatrix<f64>,
        workspace: &mut RobustnessWorkspace,
    ) -> Result<f64, ControlError> {
        match self.timing {
            Timing::Continuous => {
                workspace.continuous.load(acl, &self.e, &self.h)?;
                Ok(workspace.continuous.gain(0.0))
            }
            Timing::Discrete { .. } => {
                workspace.discrete.load(acl, &self.e, &self.h)?;
                Ok(workspace.discrete.start_gain())
            }
        }
    }

    /// The robustness of the loop loaded by [`DesignPoint::load_robustness`]
    /// — the same number [`DesignPoint::robustness`] gives for it — or, in
    /// discrete time, an upper bound on it as soon as one below `floor` is
    /// found (the design search's early rejection; `floor ≤ 0`: never).
    pub fn loaded_robustness_above(
        &self,
        workspace: &mut RobustnessWorkspace,
        floor: f64,
    ) -> Result<RadiusSearch, ControlError> {
        match self.timing {
            Timing::Continuous => workspace
                .continuous
                .loaded_stability_radius()
                .map(RadiusSearch::Radius),
            Timing::Discrete { .. } => workspace.discrete.loaded_stability_radius_above(floor),
        }
    }

    /// Whether the robustness of the loop loaded by
    /// [`DesignPoint::load_robustness`] is proven above `radius`, so that a
    /// search for the smallest robustness over several points may skip its
    /// level set ([`DiscreteHinfWorkspace::loaded_radius_proven_above`];
    /// `pole_radius` is the loop's spectral radius from the caller's
    /// poles). Discrete time only: `false` in continuous time.
    pub fn loaded_robustness_proven_above(
        &self,
        workspace: &mut RobustnessWorkspace,
        radius: f64,
        pole_radius: f64,
    ) -> bool {
        match self.timing {
            Timing::Continuous => false,
            Timing::Discrete { .. } => workspace
                .discrete
                .loaded_radius_proven_above(radius, pole_radius),
        }
    }

    /// Poles, region and robustness of gain `k` (exact, for reports).
    pub fn assess(&self, k: &DMatrix<f64>, wedge: &Wedge) -> Result<PointAssessment, PointError> {
        let acl = self.closed_loop(k)?;
        let poles = control::eigenvalues(&acl)?;
        let region = self.check(wedge, &poles);
        let robustness = self.robustness(&acl, &mut HinfWorkspace::new())?;
        Ok(PointAssessment {
            poles,
            region,
            robustness,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::paper_data::paper_model;

    /// A point that cannot be built from what was given is bad input (exit
    /// 2); a solver failing on it is a numerical failure (exit 3), through
    /// `DesignError` too.
    #[test]
    fn point_errors_split_bad_input_from_numerical_failure() {
        use crate::design::DesignError;
        let numerical = || {
            PointError::Control(ControlError::NoConvergence {
                what: "hqr",
                iterations: 30,
                size: 9,
            })
        };
        assert!(!numerical().is_input());
        assert!(!DesignError::from(numerical()).is_input());
        let bad_step = PointError::Discretize {
            model: "m".into(),
            rate_hz: 0.0,
            source: ZohError::BadStep {
                dt_s: f64::INFINITY,
            },
        };
        assert!(bad_step.is_input());
        for input in [PointError::BadRate { rate_hz: -1.0 }, PointError::NoPoints] {
            assert!(input.is_input());
            assert!(DesignError::from(input).is_input());
        }
        // A zero rate is refused as bad input, naming it.
        let model = paper_model();
        let timing = Timing::Discrete {
            rate_hz: 0.0,
            delay_frames: DEFAULT_DELAY_FRAMES,
        };
        let err = DesignPoint::new(&model, timing).unwrap_err();
        assert!(
            err.is_input() && err.to_string().contains("rate 0 Hz"),
            "{err}"
        );
        // A delay whose loop is too large (or whose size overflows) is
        // refused before anything is allocated.
        let (n, m) = (model.n(), model.m());
        let fits = (MAX_LOOP_STATES - n) / m;
        for (delay_frames, ok) in [(fits, true), (fits + 1, false), (usize::MAX, false)] {
            let timing = Timing::Discrete {
                rate_hz: 100.0,
                delay_frames,
            };
            match DesignPoint::new(&model, timing) {
                Ok(_) => assert!(ok, "{delay_frames} frames"),
                Err(e) => assert!(
                    !ok && e.is_input() && matches!(e, PointError::LoopTooLarge { .. }),
                    "{delay_frames} frames: {e}"
                ),
            }
        }
    }

    /// Rounding of two different products of the same matrices over 50 steps.
    const STEP_TOL: f64 = 1e-10;

    /// A discrete loop simulated step by step must follow `A_cl`: the
    /// delay line is where the design says it is.
    #[test]
    fn discrete_loop_matches_a_stepped_plant_with_delay() {
        let model = paper_model();
        let k = crate::design::paper::table_iii(&crate::design::paper::LQR1_K);
        let rate_hz = 200.0;
        for delay_frames in [0usize, 1, 2] {
            let point = DesignPoint::new(
                &model,
                Timing::Discrete {
                    rate_hz,
                    delay_frames,
                },
            )
            .unwrap();
            let acl = point.closed_loop(&k).unwrap();
            assert_eq!(point.size(), 5 + 2 * delay_frames);
            let mut plant = crate::sim::linear::LinearPlant::new(
                &model.a,
                &model.b,
                1.0 / rate_hz,
                delay_frames,
            )
            .unwrap();
            let x0 = nalgebra::DVector::from_row_slice(&[1.0, -0.5, 0.1, 0.02, 0.0]);
            plant.reset(x0.clone()).unwrap();
            let mut xi = nalgebra::DVector::zeros(point.size());
            xi.rows_mut(0, 5).copy_from(&x0);
            for step in 0..50 {
                let u = -&k * plant.x();
                plant.step(&u).unwrap();
                xi = &acl * xi;
                // Relative: the loop may grow (LQR1 is not designed for a delay).
                let gap = (plant.x() - xi.rows(0, 5)).amax() / (1.0 + plant.x().amax());
                assert!(
                    gap < STEP_TOL,
                    "delay {delay_frames}, step {step}: gap {gap:e}"
                );
            }
        }
    }
}
