//! The closed-loop linear prediction: the prediction model flown by the same
//! control law as the plant, so that its difference from the plant is model
//! error, not the drift of an open-loop replay through the model's slow
//! modes.
//!
//! It is the flown loop's own code on the model: a [`LinearPlantSim`] (the
//! runner's linear plant: ZOH at the run's frame, the input delay, the body
//! wind) about the run's operating point (the plant's trim and the law's
//! commands at zero error, in the model's coordinates), driven by a
//! [`ControlLaw`] (the runner's law: the gains, the schedule read at the
//! model's own airspeed, the actuator limits) bound to the model's fields.
//! The runner ([`crate::sim::runner::run`]) steps it every frame beside the
//! plant with the frame's reference speed, doublet offsets and wind, and
//! logs it (`/linear/closed_loop`).
//!
//! What the model's law keeps of the run's ([`model_law`]):
//! - the controller and its inputs, unchanged;
//! - the actuator limits of the commands the model has;
//! - the held commands the model has, and any other model command the
//!   controller does not drive, held at the model's trim (a `-full` model
//!   has the lateral inputs);
//! - the lateral stabilizer's feedback from the states the model has (a
//!   state it lacks, the heading, stays at its trim in the model).
//!
//! Servo dynamics are the model's own states when it has them (a
//! realistic `-full` or `-servo` linearization: its inputs are the servo
//! commands, its `servo_*` states the positions), so the prediction has
//! them exactly when the model does. The law sees the predicted state
//! itself: the run's sensor model (noise, bias, latency) is not predicted.
//! Gusts enter through the model's wind inputs ([`LinearPlantSim`]).
//!
//! Its error is accumulated per model state as the normalized RMS error of
//! [`crate::replay::compare`]: `RMS(predicted − plant) / (max − min of the
//! plant)`, over the frames compared.

use crate::model::Trim;
use crate::sim::fields::FieldMap;
use crate::sim::law::{ControlLaw, HeldCommand, LateralStabilizer, LawError, LawSpec};
use crate::sim::linear::LinearError;
use crate::sim::runner::{LinearPlantSim, Plant, PlantError, Prediction};
use nalgebra::DMatrix;
use thiserror::Error;

/// Errors building or stepping the closed-loop prediction.
#[derive(Debug, Error)]
pub enum ClosedLoopError {
    #[error("closed-loop prediction: {0}")]
    Plant(#[from] PlantError),
    #[error("closed-loop prediction law: {0}")]
    Law(#[from] LawError),
    #[error("closed-loop prediction: model field map: {0}")]
    Fields(#[from] crate::sim::fields::FieldError),
}

/// The run's law as the model flies it (module doc): `spec` on a model
/// with `state_fields` and `command_fields` whose trim commands are
/// `trim_commands` (per model command field).
pub fn model_law(
    spec: &LawSpec,
    state_fields: &[String],
    command_fields: &[String],
    trim_commands: &[f64],
) -> LawSpec {
    let has = |f: &String| command_fields.contains(f);
    let driven: Vec<&str> = spec.inputs.iter().map(|s| s.name.as_str()).collect();
    // The run's held commands the model has (their stabilizer rows), then
    // the model's other undriven commands at its trim.
    let kept: Vec<usize> = (0..spec.held.len())
        .filter(|&j| has(&spec.held[j].field))
        .collect();
    let mut held: Vec<HeldCommand> = kept.iter().map(|&j| spec.held[j].clone()).collect();
    for (f, trim) in command_fields.iter().zip(trim_commands) {
        let is_driven =
            crate::sim::fields::parse_field(f).is_some_and(|(base, _)| driven.contains(&base));
        if !is_driven && !held.iter().any(|h| &h.field == f) {
            held.push(HeldCommand {
                field: f.clone(),
                trim: *trim,
            });
        }
    }
    let stabilizer = spec.stabilizer.as_ref().and_then(|s| {
        let columns: Vec<usize> = (0..s.states.len())
            .filter(|&c| state_fields.contains(&s.states[c]))
            .collect();
        if kept.is_empty() || columns.is_empty() {
            return None;
        }
        let k = DMatrix::from_fn(held.len(), columns.len(), |r, c| {
            kept.get(r).map_or(0.0, |&j| s.k[(j, columns[c])])
        });
        Some(LateralStabilizer {
            states: columns.iter().map(|&c| s.states[c].clone()).collect(),
            x_trim: columns.iter().map(|&c| s.x_trim[c]).collect(),
            k,
            wrap: columns.iter().map(|&c| s.wrap[c]).collect(),
        })
    });
    LawSpec {
        held,
        stabilizer,
        limits: spec
            .limits
            .iter()
            .filter(|l| has(&l.field))
            .cloned()
            .collect(),
        ..spec.clone()
    }
}

/// Running normalized RMS error of one state.
#[derive(Debug, Clone, Copy)]
struct Nrmse {
    frames: u64,
    sum_sq: f64,
    lo: f64,
    hi: f64,
}

impl Nrmse {
    fn new() -> Self {
        Nrmse {
            frames: 0,
            sum_sq: 0.0,
            lo: f64::INFINITY,
            hi: f64::NEG_INFINITY,
        }
    }

    fn push(&mut self, truth: f64, predicted: f64) {
        let e = predicted - truth;
        if e.is_finite() {
            self.frames += 1;
            self.sum_sq += e * e;
            self.lo = self.lo.min(truth);
            self.hi = self.hi.max(truth);
        }
    }

    /// `None` without a frame, or for a constant truth with an error (as
    /// [`crate::replay::compare::state_error`]).
    fn value(&self) -> Option<f64> {
        if self.frames == 0 {
            return None;
        }
        let rms = (self.sum_sq / self.frames as f64).sqrt();
        let range = self.hi - self.lo;
        if range > 0.0 {
            Some(rms / range)
        } else if rms == 0.0 {
            Some(0.0)
        } else {
            None
        }
    }
}

/// One model state's closed-loop prediction error.
#[derive(Debug, Clone, PartialEq)]
pub struct StateNrmse {
    pub state: String,
    pub nrmse: Option<f64>,
}

/// The closed-loop prediction bound to the plant's state fields.
pub struct ClosedLoop {
    plant: LinearPlantSim,
    law: ControlLaw,
    /// The model's states among the plant's state fields.
    truth: FieldMap,
    state: Vec<f64>,
    names: Vec<String>,
    nrmse: Vec<Nrmse>,
    wind: [f64; 2],
    /// The frame (s): the law's integrators advance by it.
    dt_s: f64,
    /// The prediction left the finite numbers (its loop is unstable).
    diverged: bool,
}

impl ClosedLoop {
    /// `spec` is the run's law; `plant_state_fields` the plant's; the trim
    /// and the offsets are per plant state field, the trim commands per
    /// plant command field (`plant_command_fields`).
    pub fn new(
        prediction: &Prediction,
        spec: &LawSpec,
        dt_s: f64,
        plant_fields: (&[String], &[String]),
        trim_state: &[f64],
        trim_commands: &[f64],
        offsets: &[f64],
    ) -> Result<Self, ClosedLoopError> {
        let (model, (state_fields, command_fields)) = (&prediction.model, plant_fields);
        let truth = FieldMap::new("state", &model.states, state_fields)?;
        let inputs = FieldMap::new("input", &model.inputs, command_fields)?;
        let mut about = model.clone();
        about.trim = Some(Trim {
            x: truth.to_model(trim_state),
            u: inputs.to_model(trim_commands),
        });
        let mut plant =
            LinearPlantSim::with_lag(&about, dt_s, prediction.delay_frames, &prediction.lag)?;
        let law = ControlLaw::new(
            model_law(
                spec,
                plant.state_fields(),
                plant.command_fields(),
                plant.trim_commands(),
            ),
            plant.state_fields(),
            plant.command_fields(),
        )?;
        let state = plant.reset(&truth.to_model(offsets))?;
        Ok(ClosedLoop {
            plant,
            law,
            truth,
            state,
            names: model.states.iter().map(|s| s.name.clone()).collect(),
            nrmse: vec![Nrmse::new(); model.n()],
            wind: [0.0, 0.0],
            dt_s,
            diverged: false,
        })
    }

    /// The predicted absolute state, per model state (model units).
    pub fn predicted(&self) -> &[f64] {
        &self.state
    }

    /// Accumulates the error against the plant's state this frame.
    pub fn compare(&mut self, plant_state: &[f64]) {
        let truth = self.truth.to_model(plant_state);
        for ((n, t), p) in self.nrmse.iter_mut().zip(truth).zip(&self.state) {
            n.push(t, *p);
        }
    }

    /// One frame: the law on the predicted state at `reference_speed_mps`
    /// with the doublet offsets (per model input), in the body wind.
    pub fn step(
        &mut self,
        reference_speed_mps: f64,
        input_offsets: &[f64],
        wind_body_mps: [f64; 2],
    ) -> Result<(), ClosedLoopError> {
        if self.diverged {
            return Ok(());
        }
        if wind_body_mps != self.wind {
            self.wind = wind_body_mps;
            self.plant
                .set_wind_body(wind_body_mps[0], wind_body_mps[1])?;
        }
        let out = self
            .law
            .compute(&self.state, reference_speed_mps, input_offsets, self.dt_s);
        match self.plant.send_step(0, &out.commands) {
            Ok(()) => self.state = self.plant.receive_step()?,
            // The linear plant refuses a non-finite state: the predicted
            // loop diverged, which is a prediction, not a failure.
            Err(PlantError::Linear(LinearError::NonFiniteState { .. })) => {
                self.diverged = true;
                self.state.fill(f64::NAN);
            }
            Err(e) => return Err(e.into()),
        }
        Ok(())
    }

    /// Whether the predicted loop diverged.
    pub fn diverged(&self) -> bool {
        self.diverged
    }

    /// The normalized RMS error per model state so far (`None` for every
    /// state once the prediction diverged: its error is unbounded).
    pub fn errors(&self) -> Vec<StateNrmse> {
        self.names
            .iter()
            .zip(&self.nrmse)
            .map(|(n, e)| StateNrmse {
                state: n.clone(),
                nrmse: if self.diverged { None } else { e.value() },
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::law::{ActuatorLimit, Controller};
    use crate::sim::scenario::PaperGains;
    use crate::sim::schedule::GainPoint;
    use nalgebra::DVector;

    /// The paper's model as the flown plant, a fixed-gain law `k` on it
    /// with `limits`, and its closed-loop prediction from `offsets`.
    struct Fixture {
        plant: LinearPlantSim,
        law: ControlLaw,
        cl: ClosedLoop,
    }

    fn fixture(
        k: DMatrix<f64>,
        limits: Vec<ActuatorLimit>,
        delay: usize,
        offsets: &[f64],
    ) -> Fixture {
        let model = crate::model::LinearModel::load(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/aircraft/xcell60/linear/paper-10mph.json"
        ))
        .unwrap();
        let dt = 0.01;
        let plant = LinearPlantSim::new(&model, dt, delay).unwrap();
        let fields = (
            plant.state_fields().to_vec(),
            plant.command_fields().to_vec(),
        );
        let spec = LawSpec {
            states: model.states.clone(),
            inputs: model.inputs.clone(),
            controller: Controller::Fixed(GainPoint {
                k,
                x_trim: DVector::zeros(model.n()),
                u_trim: DVector::zeros(model.m()),
            }),
            held: vec![],
            stabilizer: None,
            limits,
        };
        let law = ControlLaw::new(spec.clone(), &fields.0, &fields.1).unwrap();
        let prediction = Prediction {
            model: model.clone(),
            delay_frames: delay,
            lag: Default::default(),
        };
        let cl = ClosedLoop::new(
            &prediction,
            &spec,
            dt,
            (&fields.0, &fields.1),
            &vec![0.0; model.n()],
            &[0.0, 0.0],
            offsets,
        )
        .unwrap();
        Fixture { plant, law, cl }
    }

    /// Identity: a linear plant flown by a law is predicted by the same
    /// model closed with the same law frame for frame, saturation, delay,
    /// doublet offsets and wind included, bit for bit.
    #[test]
    fn the_model_itself_is_predicted_exactly() {
        // Tight enough that the 5 mph offsets saturate the collective.
        let limits = vec![ActuatorLimit {
            field: "delta_coll_rad".into(),
            lo: -0.02,
            hi: 0.02,
        }];
        let offsets = [2.2352, 2.2352, 0.0, 0.0, 0.0];
        let Fixture {
            mut plant,
            mut law,
            mut cl,
        } = fixture(PaperGains::Lqr1.k(), limits, 1, &offsets);
        let mut state = plant.reset(&offsets).unwrap();
        let mut saturated = 0;
        for k in 0..300 {
            cl.compare(&state);
            for (p, t) in cl.predicted().iter().zip(&state) {
                // Same arithmetic in the same order: bit for bit.
                assert_eq!(p, t, "frame {k}");
            }
            let wind = if k >= 100 { [-1.0, 0.5] } else { [0.0, 0.0] };
            let doublet = if (150..160).contains(&k) {
                [0.0, 0.01]
            } else {
                [0.0, 0.0]
            };
            plant.set_wind_body(wind[0], wind[1]).unwrap();
            let out = law.compute(&state, 4.4704, &doublet, 0.01);
            saturated += usize::from(out.saturated[0]);
            plant.send_step(k, &out.commands).unwrap();
            state = plant.receive_step().unwrap();
            cl.step(4.4704, &doublet, wind).unwrap();
        }
        assert!(saturated > 0, "the test must exercise the limits");
        for e in cl.errors() {
            assert_eq!(e.nrmse, Some(0.0), "{e:?}");
        }
        assert!(!cl.diverged());
    }

    #[test]
    fn a_diverging_prediction_reports_no_error_value() {
        let offsets = [1.0, 0.0, 0.0, 0.0, 0.0];
        let mut f = fixture(DMatrix::from_element(2, 5, -1e150), vec![], 0, &offsets);
        for _ in 0..20 {
            f.cl.compare(&[0.0; 5]);
            f.cl.step(4.4704, &[0.0, 0.0], [0.0, 0.0]).unwrap();
        }
        assert!(f.cl.diverged());
        assert!(f.cl.errors().iter().all(|e| e.nrmse.is_none()));
    }

    /// On a model with lateral inputs the run's held commands stay held
    /// with the stabilizer's feedback from the states the model has, and
    /// a model command nobody drives is held at the model's trim.
    #[test]
    fn the_model_law_keeps_what_the_model_has() {
        let sig = |n: &str, u: &str| crate::model::Signal {
            name: n.into(),
            unit: u.parse().unwrap(),
        };
        let spec = LawSpec {
            states: vec![sig("u", "m/s")],
            inputs: vec![sig("delta_coll", "rad")],
            controller: Controller::Fixed(GainPoint {
                k: DMatrix::from_element(1, 1, 0.5),
                x_trim: DVector::zeros(1),
                u_trim: DVector::zeros(1),
            }),
            held: vec![
                HeldCommand {
                    field: "delta_lat_rad".into(),
                    trim: 0.1,
                },
                HeldCommand {
                    field: "delta_ped_rad".into(),
                    trim: 0.2,
                },
            ],
            stabilizer: Some(LateralStabilizer {
                states: vec!["v_mps".into(), "psi_rad".into()],
                x_trim: vec![0.0, 1.0],
                k: DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 3.0, 4.0]),
                wrap: vec![None, Some(std::f64::consts::TAU)],
            }),
            limits: vec![ActuatorLimit {
                field: "delta_ped_rad".into(),
                lo: -1.0,
                hi: 1.0,
            }],
        };
        let names = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        // The model has v but not psi, delta_lat and delta_lon but not
        // delta_ped.
        let states = names(&["u_mps", "v_mps"]);
        let commands = names(&["delta_coll_rad", "delta_lat_rad", "delta_lon_rad"]);
        let m = model_law(&spec, &states, &commands, &[0.0, 0.5, 0.7]);
        assert_eq!(
            m.held,
            vec![
                HeldCommand {
                    field: "delta_lat_rad".into(),
                    trim: 0.1
                },
                HeldCommand {
                    field: "delta_lon_rad".into(),
                    trim: 0.7
                },
            ]
        );
        let s = m.stabilizer.as_ref().unwrap();
        assert_eq!(s.states, ["v_mps"]);
        assert_eq!(s.k, DMatrix::from_row_slice(2, 1, &[1.0, 0.0]));
        assert!(m.limits.is_empty());
        // And it binds: every model command driven once.
        ControlLaw::new(m, &states, &commands).unwrap();
    }
}
