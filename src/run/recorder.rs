//! The run's [`Recorder`] over the MCAP [`RunLogWriter`]: each runner frame
//! becomes one frame of the log (plant state, actuators, the controller's
//! view, the prediction), each runner event an `/events` message.
//!
//! The log's `/controller` channel is the law's [`Feedback`] as the runner
//! hands it over (`x_err` is its `x_dev`, `u_cmd` its `u_feedback`, and its
//! gain and trims; a doublet's offset is in `/actuators` only). The
//! `/linear/prediction` channel is in the controller's states, as a
//! deviation from the same trim, so it reads against `x_err`; each
//! controller state is taken from the prediction model's state of the same
//! name and unit (a full model predicts the five longitudinal states among
//! its ten), and a state the prediction model does not have is logged as
//! `null`. `/linear/closed_loop` (log schema 1.3), the closed-loop
//! prediction, is taken the same way.
//!
//! The `/tf` pose (log schema 1.2, see [`crate::log::schema`]) is the
//! plant's position (`x_north_m`, `y_east_m`, `alt_m`) when the plant has
//! it, as the JSBSim host does; a linear plant gives body velocities only,
//! so the recorder integrates `u_mps`, `v_mps`, `w_mps` turned to
//! north-east-down by the attitude, with the trapezoidal rule from the
//! origin at the first frame. An absent velocity or angle counts as 0 (a
//! longitudinal model flies in the vertical plane); a frame whose pose is
//! not finite (a diverged run) has no `/tf` message. A linear plant whose
//! states are deviations from a zero trim (the paper's models) gives the
//! aircraft's drift relative to the trimmed cruise, not the cruise itself:
//! `u_mps` there is the deviation from the trim speed.
//!
//! Without a writer (logging off) the recorder only counts frames.
//! Buffers are allocated once; a frame is a copy of fields here plus the
//! writer's copy into its batch.
//!
//! [`Feedback`]: crate::sim::law::Feedback

use crate::log::pose::{body_to_ned, Pose};
use crate::log::schema::{Event, Level, StopKind};
use crate::log::writer::LogFrame;
use crate::log::{LogError, LogSummary, RunLogWriter};
use crate::sim::fields::field_name;
use crate::sim::law::ControlLaw;
use crate::sim::runner::{FrameRecord, Recorder, RecorderError, RunEvent, RunLayout};
use serde_json::{json, Map, Value};

/// Records a run into an MCAP log (or just counts its frames).
pub struct LogRecorder {
    writer: Option<RunLogWriter>,
    /// The controller's states as plant field names (empty: no known unit).
    state_fields: Vec<String>,
    dt_s: f64,
    /// Per controller state, its index among the prediction's fields.
    prediction_index: Vec<Option<usize>>,
    /// The gain, row-major as the log has it.
    gains: Vec<f64>,
    prediction: Vec<f64>,
    closed_loop: Vec<f64>,
    no_commands: Vec<f64>,
    no_saturation: Vec<bool>,
    pose: PoseTracker,
    frames: u64,
    last_k: u64,
}

/// Where the pose comes from in the plant's state (module doc).
#[derive(Debug, Clone, Default)]
struct PoseTracker {
    /// Indices of `phi_rad`, `theta_rad`, `psi_rad`.
    attitude: [Option<usize>; 3],
    source: PositionSource,
}

#[derive(Debug, Clone, Default)]
enum PositionSource {
    /// Neither a position nor a body velocity: no pose.
    #[default]
    None,
    /// Indices of `x_north_m`, `y_east_m`, `alt_m`.
    Plant([usize; 3]),
    /// Indices of `u_mps`, `v_mps`, `w_mps`; the position so far and the
    /// last frame's north-east-down velocity.
    Integrated {
        velocity: [Option<usize>; 3],
        dt_s: f64,
        position_ned_m: [f64; 3],
        last_ned_mps: Option<[f64; 3]>,
    },
}

impl PoseTracker {
    fn new(state_fields: &[String], dt_s: f64) -> Self {
        let find = |name: &str| state_fields.iter().position(|f| f == name);
        let attitude = ["phi_rad", "theta_rad", "psi_rad"].map(find);
        let position = ["x_north_m", "y_east_m", "alt_m"].map(find);
        let velocity = ["u_mps", "v_mps", "w_mps"].map(find);
        let source = match position {
            [Some(n), Some(e), Some(h)] => PositionSource::Plant([n, e, h]),
            _ if velocity.iter().any(Option::is_some) => PositionSource::Integrated {
                velocity,
                dt_s,
                position_ned_m: [0.0; 3],
                last_ned_mps: None,
            },
            _ => PositionSource::None,
        };
        PoseTracker { attitude, source }
    }

    /// The pose at a frame with plant state `state`; frames come in order.
    fn pose(&mut self, state: &[f64]) -> Option<Pose> {
        let value = |i: Option<usize>| i.map_or(0.0, |i| state[i]);
        let [phi, theta, psi] = self.attitude.map(value);
        let position_ned_m = match &mut self.source {
            PositionSource::None => return None,
            PositionSource::Plant([n, e, h]) => [state[*n], state[*e], -state[*h]],
            PositionSource::Integrated {
                velocity,
                dt_s,
                position_ned_m,
                last_ned_mps,
            } => {
                let ned = body_to_ned(velocity.map(value), phi, theta, psi);
                if let Some(last) = last_ned_mps {
                    for ((p, v), v0) in position_ned_m.iter_mut().zip(ned).zip(*last) {
                        *p += 0.5 * *dt_s * (v + v0);
                    }
                }
                *last_ned_mps = Some(ned);
                *position_ned_m
            }
        };
        let pose = Pose::from_ned(position_ned_m, phi, theta, psi);
        let finite = pose
            .translation_m
            .iter()
            .chain(&pose.rotation_xyzw)
            .all(|x| x.is_finite());
        finite.then_some(pose)
    }
}

impl LogRecorder {
    /// Records into `writer` (None: count only) for a run of `law` at `dt_s`.
    pub fn new(writer: Option<RunLogWriter>, law: &ControlLaw, dt_s: f64) -> Self {
        let spec = law.spec();
        let (n, m) = (spec.states.len(), spec.inputs.len());
        let state_fields = spec
            .states
            .iter()
            .map(|s| field_name(&s.name, s.unit))
            .collect();
        LogRecorder {
            writer,
            state_fields,
            dt_s,
            prediction_index: vec![None; n],
            gains: vec![0.0; n * m],
            prediction: vec![f64::NAN; n],
            closed_loop: vec![f64::NAN; n],
            no_commands: vec![],
            no_saturation: vec![],
            pose: PoseTracker::default(),
            frames: 0,
            last_k: 0,
        }
    }

    /// Frames recorded (counted even without a writer).
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// Logs an event of the run's set-up or end, at the last frame so far.
    pub fn note(
        &mut self,
        level: Level,
        kind: &str,
        message: &str,
        data: Value,
    ) -> Result<(), LogError> {
        let Some(w) = self.writer.as_mut() else {
            return Ok(());
        };
        w.event(Event {
            k: self.last_k,
            t_s: self.last_k as f64 * self.dt_s,
            level,
            kind: kind.into(),
            message: message.into(),
            data: into_map(data),
        })
    }

    /// Writes the `stop` event and closes the log (None without a writer).
    pub fn finish(self, reason: StopKind, message: &str) -> Option<Result<LogSummary, LogError>> {
        self.writer.map(|w| w.finish(reason, message))
    }

    fn event_of(&self, e: &RunEvent) -> Option<(f64, Level, &'static str, String, Value)> {
        Some(match e {
            RunEvent::WindChanged { t_s, u_mps, w_mps } => (
                *t_s,
                Level::Info,
                "gust",
                format!("body-axis wind now u {u_mps} m/s, w {w_mps} m/s"),
                json!({"u_mps": u_mps, "w_mps": w_mps}),
            ),
            RunEvent::DoubletStarted { t_s, input } => (
                *t_s,
                Level::Info,
                "doublet_begin",
                format!("doublet on {input} begins"),
                json!({"input": input}),
            ),
            RunEvent::DoubletEnded { t_s, input } => (
                *t_s,
                Level::Info,
                "doublet_end",
                format!("doublet on {input} ends"),
                json!({"input": input}),
            ),
            RunEvent::TransitionStarted { t_s, to_mps } => (
                *t_s,
                Level::Info,
                "transition_begin",
                format!("cruise transition to {to_mps:.4} m/s begins"),
                json!({"to_mps": to_mps}),
            ),
            RunEvent::TransitionEnded { t_s } => (
                *t_s,
                Level::Info,
                "transition_end",
                "cruise transition ends".to_string(),
                json!({}),
            ),
            RunEvent::SaturationStarted { t_s, field } => (
                *t_s,
                Level::Warning,
                "saturation_begin",
                format!("{field} saturated"),
                json!({"field": field}),
            ),
            RunEvent::SaturationEnded { t_s, field } => (
                *t_s,
                Level::Info,
                "saturation_end",
                format!("{field} back inside its limits"),
                json!({"field": field}),
            ),
            // The writer's `finish` writes the stop event.
            RunEvent::Stopped { .. } => return None,
        })
    }
}

/// Event data as a JSON object (a bare value goes under `value`).
fn into_map(data: Value) -> Map<String, Value> {
    match data {
        Value::Object(m) => m,
        other => {
            let mut m = Map::new();
            m.insert("value".into(), other);
            m
        }
    }
}

fn boxed(e: LogError) -> RecorderError {
    Box::new(e)
}

impl Recorder for LogRecorder {
    fn start(&mut self, layout: &RunLayout) -> Result<(), RecorderError> {
        self.prediction_index = self
            .state_fields
            .iter()
            .map(|e| layout.prediction_fields.iter().position(|f| f == e))
            .collect();
        self.no_commands = vec![f64::NAN; layout.command_fields.len()];
        self.no_saturation = vec![false; layout.command_fields.len()];
        self.pose = PoseTracker::new(&layout.state_fields, self.dt_s);
        Ok(())
    }

    fn frame(&mut self, f: &FrameRecord<'_>) -> Result<(), RecorderError> {
        self.frames += 1;
        self.last_k = f.k;
        let Some(writer) = self.writer.as_mut() else {
            return Ok(());
        };
        let feedback = f.feedback;
        let g = &feedback.point;
        let n = g.k.ncols();
        for i in 0..g.k.nrows() {
            for j in 0..n {
                self.gains[i * n + j] = g.k[(i, j)];
            }
        }
        for (out, predicted) in [
            (&mut self.prediction, f.predicted),
            (&mut self.closed_loop, f.closed_loop),
        ] {
            for ((p, index), trim) in out.iter_mut().zip(&self.prediction_index).zip(&g.x_trim) {
                *p = match index.and_then(|i| predicted.get(i)) {
                    Some(x) => x - trim,
                    None => f64::NAN,
                };
            }
        }
        let last = f.commands.is_empty();
        writer
            .frame(&LogFrame {
                k: f.k,
                t_s: f.t_s,
                plant_state: f.state,
                commands: if last { &self.no_commands } else { f.commands },
                saturated: if last {
                    &self.no_saturation
                } else {
                    f.saturated
                },
                airspeed_mps: feedback.gain_speed_mps,
                x_err: feedback.x_dev.as_slice(),
                u_cmd: feedback.u_feedback.as_slice(),
                u_trim: g.u_trim.as_slice(),
                gains: &self.gains,
                prediction: &self.prediction,
                closed_loop: &self.closed_loop,
                measured: f.measured,
                pose: self.pose.pose(f.state),
            })
            .map_err(boxed)
    }

    fn event(&mut self, event: &RunEvent) -> Result<(), RecorderError> {
        let Some((t_s, level, kind, message, data)) = self.event_of(event) else {
            return Ok(());
        };
        let Some(w) = self.writer.as_mut() else {
            return Ok(());
        };
        w.event(Event {
            k: (t_s / self.dt_s).round() as u64,
            t_s,
            level,
            kind: kind.into(),
            message,
            data: into_map(data),
        })
        .map_err(boxed)
    }
}
