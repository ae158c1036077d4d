//! The control law's own states: the integrators of integral action
//! ([`crate::design::integral`]), `int_x` integrating the error of the
//! law's state `x` (its deviation from the trim at the reference speed).
//!
//! A law state named `int_<x>` whose `x` is another of the law's states is
//! an integrator: the law keeps its value, it is not read from a plant
//! field. Every other state is the plant's. An `int_<x>` without its `x`
//! is refused: the law could not provide it.
//!
//! **Update.** Forward Euler at the frame: after the command of frame `k`
//! is made from `int_k`, `int_{k+1} = int_k + T · e_k` with `e_k` the
//! state's error of that frame (as the gain saw it), converted to m/s.
//! Values start at 0 with every run ([`Integrators::reset`]).
//!
//! **Anti-windup: clamping** (conditional integration). An integrator
//! holds its value in a frame where integrating would drive a saturated
//! command further into its limit: the command of input `i` moves by
//! `−K[i, int] · ΔI` for an increment `ΔI`, and when input `i` is at its
//! upper (lower) limit an increment that raises (lowers) it is dropped.
//! Integrating that unwinds a saturation, or moves only unsaturated
//! inputs, goes on. Clamping needs no tuning constant (back-calculation
//! would need its tracking time) and never lets the integrator grow while
//! the command cannot follow it, so a long saturation (a large initial
//! offset) leaves no stored error to overshoot with.

use crate::design::integral::{integrated_state, integration_factor};
use crate::model::Signal;
use crate::units::PhysUnit;
use nalgebra::{DMatrix, DVector};
use thiserror::Error;

#[derive(Debug, Error, Clone, PartialEq)]
pub enum IntegratorError {
    #[error("integrator state `{name}` integrates `{integrates}`, which is not a state of the controller (its states: {states})")]
    NoSource {
        name: String,
        integrates: String,
        states: String,
    },
    #[error("integrator state `{name}` is in {unit} and integrates `{integrates}` in {source_unit}: an integrator is a length integrating a speed")]
    Units {
        name: String,
        unit: PhysUnit,
        integrates: String,
        source_unit: PhysUnit,
    },
}

/// Where a law state's value comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Column {
    /// The `i`-th plant state of [`Integrators::plant_states`].
    Plant(usize),
    /// The `i`-th integrator.
    Integrator(usize),
}

/// One integrator: its column in the law's state, the column it
/// integrates, and the factor from that state's unit per second to the
/// integrator's unit.
#[derive(Debug, Clone, PartialEq)]
struct Channel {
    column: usize,
    source: usize,
    factor: f64,
}

/// Which side of its limits a model input is at in a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Saturation {
    Free,
    Upper,
    Lower,
}

/// The integrators of a law's states, with their values.
#[derive(Debug, Clone, PartialEq)]
pub struct Integrators {
    columns: Vec<Column>,
    channels: Vec<Channel>,
    plant: Vec<Signal>,
    values: Vec<f64>,
}

impl Integrators {
    /// The integrators among `states` (module doc).
    pub fn new(states: &[Signal]) -> Result<Self, IntegratorError> {
        let mut columns = Vec::with_capacity(states.len());
        let mut channels = Vec::new();
        let mut plant = Vec::new();
        for (column, s) in states.iter().enumerate() {
            let Some(x) = integrated_state(&s.name) else {
                columns.push(Column::Plant(plant.len()));
                plant.push(s.clone());
                continue;
            };
            let source = states.iter().position(|t| t.name == x).ok_or_else(|| {
                IntegratorError::NoSource {
                    name: s.name.clone(),
                    integrates: x.to_string(),
                    states: states
                        .iter()
                        .map(|t| t.name.as_str())
                        .collect::<Vec<_>>()
                        .join(" "),
                }
            })?;
            let source_unit = states[source].unit;
            let factor =
                integration_factor(source_unit, s.unit).ok_or_else(|| IntegratorError::Units {
                    name: s.name.clone(),
                    unit: s.unit,
                    integrates: x.to_string(),
                    source_unit,
                })?;
            columns.push(Column::Integrator(channels.len()));
            channels.push(Channel {
                column,
                source,
                factor,
            });
        }
        let values = vec![0.0; channels.len()];
        Ok(Integrators {
            columns,
            channels,
            plant,
            values,
        })
    }

    /// The law's states read from the plant, in the law's order.
    pub fn plant_states(&self) -> &[Signal] {
        &self.plant
    }

    pub fn is_empty(&self) -> bool {
        self.channels.is_empty()
    }

    /// The law's state: the plant states' values `plant` (model units, in
    /// [`Self::plant_states`]' order) with the integrators' values.
    pub fn state(&self, plant: &[f64]) -> DVector<f64> {
        DVector::from_iterator(
            self.columns.len(),
            self.columns.iter().map(|c| match *c {
                Column::Plant(i) => plant[i],
                Column::Integrator(i) => self.values[i],
            }),
        )
    }

    /// The law's trim: the plant states' trim with 0 for every integrator
    /// (the integrated error is a deviation itself).
    pub fn trim(&self, plant_trim: &[f64]) -> DVector<f64> {
        DVector::from_iterator(
            self.columns.len(),
            self.columns.iter().map(|c| match *c {
                Column::Plant(i) => plant_trim[i],
                Column::Integrator(_) => 0.0,
            }),
        )
    }

    /// Every integrator back to 0 (a new run).
    pub fn reset(&mut self) {
        self.values.fill(0.0);
    }

    /// One frame's update after the command (module doc): `x_dev` the
    /// law's state deviation the gain `k` saw, `inputs` each model input's
    /// saturation this frame, `dt_s` the frame.
    pub fn step(
        &mut self,
        x_dev: &DVector<f64>,
        k: &DMatrix<f64>,
        inputs: &[Saturation],
        dt_s: f64,
    ) {
        for (value, ch) in self.values.iter_mut().zip(&self.channels) {
            let increment = dt_s * ch.factor * x_dev[ch.source];
            if !increment.is_finite() {
                continue;
            }
            let deepens = inputs.iter().enumerate().any(|(i, sat)| {
                let du = -k[(i, ch.column)] * increment;
                match sat {
                    Saturation::Free => false,
                    Saturation::Upper => du > 0.0,
                    Saturation::Lower => du < 0.0,
                }
            });
            if !deepens {
                *value += increment;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::sig;

    #[test]
    fn finds_integrators_and_refuses_one_without_its_state() {
        let states = [sig("u", "mph"), sig("int_u", "m"), sig("theta", "rad")];
        let ints = Integrators::new(&states).unwrap();
        let plant: Vec<&str> = ints
            .plant_states()
            .iter()
            .map(|s| s.name.as_str())
            .collect();
        assert_eq!(plant, ["u", "theta"]);
        assert_eq!(ints.state(&[1.0, 2.0]).as_slice(), [1.0, 0.0, 2.0]);
        assert_eq!(ints.trim(&[5.0, 0.1]).as_slice(), [5.0, 0.0, 0.1]);
        let e = Integrators::new(&[sig("int_w", "m"), sig("u", "m/s")]).unwrap_err();
        assert!(matches!(e, IntegratorError::NoSource { .. }), "{e}");
        assert!(e.to_string().contains("int_w"), "{e}");
        let e = Integrators::new(&[sig("u", "m/s"), sig("int_u", "rad")]).unwrap_err();
        assert!(matches!(e, IntegratorError::Units { .. }), "{e}");
    }

    /// The Euler sum, in the integrator's unit (1 mph for 2 s at 0.1 s
    /// frames = 0.44704 m · 2), and the clamping: held while integrating
    /// would push the saturated input deeper, released when it unwinds.
    #[test]
    fn integrates_and_clamps() {
        const SUM_TOL: f64 = 1e-12; // 20 additions of one number
        let states = [sig("u", "mph"), sig("int_u", "m")];
        let mut ints = Integrators::new(&states).unwrap();
        // u = −K x: a positive K on int_u lowers the command as int_u grows.
        let k = DMatrix::from_row_slice(1, 2, &[0.5, 0.2]);
        let x = DVector::from_column_slice(&[1.0, 0.0]);
        for _ in 0..20 {
            ints.step(&x, &k, &[Saturation::Free], 0.1);
        }
        assert!((ints.values[0] - 2.0 * 0.44704).abs() < SUM_TOL);
        let held = ints.values[0];
        // At the lower limit, a growing int_u would lower the command: held.
        ints.step(&x, &k, &[Saturation::Lower], 0.1);
        assert_eq!(ints.values[0], held);
        // At the upper limit the same increment unwinds it: integrated.
        ints.step(&x, &k, &[Saturation::Upper], 0.1);
        assert!(ints.values[0] > held);
        // A non-finite error leaves it alone.
        ints.step(
            &DVector::from_column_slice(&[f64::NAN, 0.0]),
            &k,
            &[Saturation::Free],
            0.1,
        );
        assert!(ints.values[0].is_finite());
        ints.reset();
        assert_eq!(ints.values[0], 0.0);
    }
}
