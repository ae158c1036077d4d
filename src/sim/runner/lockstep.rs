//! The run loop: a [`Plant`] flown by a [`ControlLaw`] in lockstep, frame
//! by frame, as the [`RunSetup`] says, with a [`Recorder`] told about every
//! frame and event.
//!
//! One frame `k` (time `t = k dt`): check the true state for divergence,
//! feed the metrics, apply wind changes due at `t`, measure (the sensor
//! model on the true state), compute the law at the reference speed of `t` (the transition's
//! commanded speed, else the trim speed), record, then step the plant and
//! the open-loop prediction with the same commands, and the closed-loop
//! prediction ([`crate::sim::closed_loop`]: the prediction model flown by
//! the same law, with the same reference speed, doublet offsets and wind).
//! After the last frame the final state is checked and recorded as well.

use super::divergence::Divergence;
use super::events::Events;
use super::plant::{Plant, PlantError};
use super::predictor::{PredictionError, Predictor};
use super::record::{FrameRecord, Recorder, RecorderError, RunEvent, RunLayout, StopReason};
use super::sensor::Sensors;
use super::setup::{bind, Prediction, RunSetup};
use crate::sim::closed_loop::{ClosedLoop, ClosedLoopError, StateNrmse};
use crate::sim::law::ControlLaw;
use crate::sim::linear::LinearError;
use crate::sim::metrics::{state_floors, Metrics, MetricsTracker};
use crate::units::Dimension;
use std::time::Instant;
use thiserror::Error;

/// Errors that end a run early (divergence is not one: it is a
/// [`StopReason`]).
#[derive(Debug, Error)]
pub enum RunError {
    #[error(transparent)]
    Plant(#[from] PlantError),
    #[error("prediction: {0}")]
    Prediction(LinearError),
    #[error("recorder: {0}")]
    Recorder(RecorderError),
    #[error("{what} `{name}`: no plant field `{name}_<unit>` measures a {dimension} (plant has: {available})")]
    UnknownField {
        what: &'static str,
        name: String,
        dimension: Dimension,
        available: String,
    },
    #[error(
        "doublet input `{name}`: not a controller input, or its unit does not fit the amplitude"
    )]
    DoubletInput { name: String },
    #[error("sensor state `{name}`: no plant field `{name}_<unit>` (plant has: {available})")]
    UnknownSensorState { name: String, available: String },
    #[error("prediction model: {0}")]
    PredictionMap(#[from] crate::sim::fields::FieldError),
    #[error(transparent)]
    ClosedLoop(#[from] ClosedLoopError),
    #[error("time step {dt_s} s and {frames} frames do not make a run")]
    BadRun { dt_s: f64, frames: u64 },
}

/// What a run returns.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSummary {
    pub stop: StopReason,
    /// Frames stepped.
    pub frames: u64,
    /// Simulated time reached, s.
    pub sim_s: f64,
    /// Wall-clock time of the loop, s.
    pub wall_s: f64,
    pub metrics: Metrics,
    pub prediction_error: Vec<PredictionError>,
    /// The closed-loop prediction's error per prediction-model state (empty
    /// without a prediction).
    pub closed_loop: Vec<StateNrmse>,
}

pub(super) fn rec(r: Result<(), RecorderError>) -> Result<(), RunError> {
    r.map_err(RunError::Recorder)
}

/// Flies `plant` with `law` as `setup` says.
pub fn run(
    plant: &mut dyn Plant,
    law: &ControlLaw,
    setup: &RunSetup,
    recorder: &mut dyn Recorder,
) -> Result<RunSummary, RunError> {
    if !(setup.dt_s.is_finite() && setup.dt_s > 0.0) || setup.frames == 0 {
        return Err(RunError::BadRun {
            dt_s: setup.dt_s,
            frames: setup.frames,
        });
    }
    // The run's own copy of the law: its integrators start at 0.
    let mut law = law.clone();
    law.reset();
    let state_fields = plant.state_fields().to_vec();
    let command_fields = plant.command_fields().to_vec();
    let mut offsets = vec![0.0; state_fields.len()];
    for (name, q) in &setup.offsets {
        let (i, v) = bind("offset state", name, q, &state_fields)?;
        offsets[i] = v;
    }
    let mut sensors = Sensors::new(&setup.sensors, &state_fields, setup.dt_s)?;
    let state_names = state_floors(&law.spec().states);
    let mut metrics = MetricsTracker::new(&state_names, &command_fields, setup.dt_s);
    let divergence = Divergence::new(setup.limits, &state_fields);
    let reference_speed = |t: f64| {
        setup
            .transition
            .as_ref()
            .map_or(setup.trim_speed_mps, |tr| tr.speed_mps(t))
    };

    rec(recorder.start(&RunLayout {
        dt_s: setup.dt_s,
        frames: setup.frames,
        state_fields: state_fields.clone(),
        command_fields: command_fields.clone(),
        prediction_fields: setup
            .prediction
            .as_ref()
            .map(Prediction::fields)
            .unwrap_or_default(),
    }))?;

    let started = Instant::now();
    let n_fields = state_fields.len();
    // The plant is outside input (a host process): check what it returns.
    let checked = |state: Vec<f64>| {
        if state.len() == n_fields {
            Ok(state)
        } else {
            Err(PlantError::Shape {
                what: "state values",
                found: state.len(),
                expected: n_fields,
            })
        }
    };
    let mut state = checked(plant.reset(&offsets)?)?;
    let plant_trim: Vec<f64> = state.iter().zip(&offsets).map(|(x, o)| x - o).collect();
    let mut predictor = setup
        .prediction
        .as_ref()
        .map(|p| {
            let fields = (&state_fields[..], &command_fields[..]);
            let trim_commands = law.trim_commands(setup.trim_speed_mps);
            Predictor::new(p, setup.dt_s, fields, &offsets, &plant_trim, &trim_commands)
        })
        .transpose()?;
    let mut closed_loop = setup
        .prediction
        .as_ref()
        .map(|p| {
            ClosedLoop::new(
                p,
                law.spec(),
                setup.dt_s,
                (&state_fields, &command_fields),
                &plant_trim,
                &law.trim_commands(setup.trim_speed_mps),
                &offsets,
            )
        })
        .transpose()?;
    let mut events = Events::new(
        &setup.disturbances,
        setup.transition.as_ref(),
        &law.spec().inputs,
        command_fields.len(),
    )?;
    let mut stop = StopReason::Completed;
    let mut k = 0u64;
    loop {
        let t_s = k as f64 * setup.dt_s;
        let airspeed = law.airspeed_mps(&state);
        if let Some(reason) = divergence.check(&state, &state_fields, airspeed) {
            stop = reason;
        }
        let reference_speed_mps = reference_speed(t_s);
        if !stop.diverged() {
            metrics.push_errors(t_s, law.deviation(&state, reference_speed_mps).as_slice());
        }
        let predicted = predictor.as_mut().map(|p| {
            p.compare(&state);
            p.predicted()
        });
        if let Some(c) = closed_loop.as_mut() {
            c.compare(&state);
        }
        // The last record (completed or diverged) carries the final state
        // and no commands.
        let last = stop.diverged() || k == setup.frames;
        let measured = sensors.measure(&state);
        let out = if last {
            None
        } else {
            let input_offsets = events.before_law(t_s, plant, recorder)?;
            let out = law.compute(&measured, reference_speed_mps, input_offsets, setup.dt_s);
            metrics.push_saturation(&out.saturated);
            metrics.push_commands(&out.commands);
            events.after_law(t_s, &out.saturated, &command_fields, recorder)?;
            Some(out)
        };
        // The final record shows the feedback the final state would get.
        let final_feedback;
        let feedback = match &out {
            Some(o) => &o.feedback,
            None => {
                final_feedback = law.feedback(&measured, reference_speed_mps);
                &final_feedback
            }
        };
        let record = FrameRecord {
            k,
            t_s,
            state: &state,
            measured: &measured,
            commands: out.as_ref().map_or(&[][..], |o| &o.commands),
            saturated: out.as_ref().map_or(&[][..], |o| &o.saturated),
            reference_speed_mps,
            feedback,
            wind_body_mps: events.wind,
            predicted: predicted.as_deref().unwrap_or(&[]),
            closed_loop: closed_loop.as_ref().map_or(&[][..], ClosedLoop::predicted),
        };
        let Some(out) = &out else {
            rec(recorder.frame(&record))?;
            rec(recorder.event(&RunEvent::Stopped {
                t_s,
                reason: stop.clone(),
            }))?;
            break;
        };
        // A hosted plant steps while this frame is logged and the
        // prediction advances: in lockstep that time would otherwise be
        // spent waiting for its reply.
        let sent = plant.send_step(k, &out.commands);
        rec(recorder.frame(&record))?;
        if let Some(p) = predictor.as_mut() {
            p.step(&out.commands, events.wind)?;
        }
        if let Some(c) = closed_loop.as_mut() {
            c.step(reference_speed_mps, events.input_offsets(), events.wind)?;
        }
        state = match sent.and_then(|()| plant.receive_step()) {
            Ok(s) => checked(s)?,
            // A linear plant refuses to return a non-finite state; that is
            // divergence, not a failure of the run.
            Err(PlantError::Linear(LinearError::NonFiniteState { .. })) => {
                vec![f64::NAN; state_fields.len()]
            }
            Err(e) => return Err(e.into()),
        };
        k += 1;
    }
    Ok(RunSummary {
        stop,
        frames: k,
        sim_s: k as f64 * setup.dt_s,
        wall_s: started.elapsed().as_secs_f64(),
        metrics: metrics.finish(),
        prediction_error: predictor.map(|p| p.errors()).unwrap_or_default(),
        closed_loop: closed_loop.map(|c| c.errors()).unwrap_or_default(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::LinearModel;
    use crate::sim::law::LawSpec;
    use crate::sim::runner::{DivergenceLimits, LinearPlantSim, NullRecorder};
    use crate::sim::scenario::PaperGains;
    use crate::sim::schedule::GainPoint;
    use crate::units::Quantity;
    use nalgebra::{DMatrix, DVector};

    fn paper_model() -> LinearModel {
        LinearModel::load(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/aircraft/xcell60/linear/paper-10mph.json"
        ))
        .unwrap()
    }

    /// Records the true state of every frame.
    #[derive(Default)]
    struct States(Vec<Vec<f64>>);

    impl Recorder for States {
        fn start(&mut self, _: &RunLayout) -> Result<(), RecorderError> {
            Ok(())
        }
        fn frame(&mut self, f: &FrameRecord<'_>) -> Result<(), RecorderError> {
            self.0.push(f.state.to_vec());
            Ok(())
        }
        fn event(&mut self, _: &RunEvent) -> Result<(), RecorderError> {
            Ok(())
        }
    }

    fn setup(frames: u64, offsets: &[(&str, &str)]) -> RunSetup {
        RunSetup {
            dt_s: 0.001,
            frames,
            trim_speed_mps: 4.4704,
            offsets: offsets
                .iter()
                .map(|(n, q)| (n.to_string(), Quantity::parse(q).unwrap()))
                .collect(),
            disturbances: vec![],
            sensors: crate::sim::runner::SensorSpec::none(),
            transition: None,
            limits: DivergenceLimits {
                max_attitude_rad: 1.0,
                max_speed_mps: 40.0,
            },
            prediction: None,
        }
    }

    fn law_for(model: &LinearModel, plant: &LinearPlantSim, k: DMatrix<f64>) -> ControlLaw {
        let spec = LawSpec {
            states: model.states.clone(),
            inputs: model.inputs.clone(),
            controller: crate::sim::law::Controller::Fixed(GainPoint {
                k,
                x_trim: DVector::zeros(model.n()),
                u_trim: DVector::zeros(model.m()),
            }),
            held: vec![],
            stabilizer: None,
            limits: vec![],
        };
        ControlLaw::new(spec, plant.state_fields(), plant.command_fields()).unwrap()
    }

    #[test]
    fn closed_loop_matches_scipy_discrete_closed_loop() {
        // scipy 1.17.1: Ad, Bd = cont2discrete((A, B, eye(5), zeros((5, 2))),
        // 0.001, method='zoh')[:2]; matrix_power(Ad - Bd @ K_DEFC, 100) @ x0
        // with x0 = [5, 5] mph in m/s and zeros (Table IV).
        let x100 = [
            0.5222313421285387,
            -0.47772448453191374,
            0.7631297726612302,
            0.02125480264974617,
            0.016236061833756626,
        ];
        let model = paper_model();
        let mut plant = LinearPlantSim::new(&model, 0.001, 0).unwrap();
        let law = law_for(&model, &plant, PaperGains::Defc.k());
        let mut rec = States::default();
        let r = run(
            &mut plant,
            &law,
            &setup(100, &[("u", "5 mph"), ("w", "5 mph")]),
            &mut rec,
        )
        .unwrap();
        assert_eq!(r.stop, StopReason::Completed);
        assert_eq!(rec.0.len(), 101);
        // 100 products of a matrix with entries ≤ ~1: rounding only.
        for (got, want) in rec.0[100].iter().zip(x100) {
            assert!((got - want).abs() < 1e-10, "{got} vs {want}");
        }
    }

    #[test]
    fn non_finite_states_stop_the_run_instead_of_failing_it() {
        // A huge positive-feedback gain overflows the linear plant within a
        // few frames; with generous limits the stop is by non-finite state.
        let model = paper_model();
        let mut plant = LinearPlantSim::new(&model, 0.001, 0).unwrap();
        let law = law_for(&model, &plant, DMatrix::from_element(2, 5, -1e150));
        let mut s = setup(1000, &[("u", "1 m/s")]);
        s.limits = DivergenceLimits {
            max_attitude_rad: f64::INFINITY,
            max_speed_mps: f64::INFINITY,
        };
        let r = run(&mut plant, &law, &s, &mut NullRecorder).unwrap();
        assert!(
            matches!(r.stop, StopReason::NonFinite { .. }),
            "{:?}",
            r.stop
        );
        assert!(r.frames < 10, "{}", r.frames);
        // Offsets on unknown states are an input error, not a silent zero.
        let e = run(
            &mut plant,
            &law,
            &setup(10, &[("v", "1 m/s")]),
            &mut NullRecorder,
        )
        .unwrap_err();
        assert!(e.to_string().contains("`v`"), "{e}");
    }
}
