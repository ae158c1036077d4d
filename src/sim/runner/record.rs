//! What the runner tells a [`Recorder`] (the MCAP writer implements it):
//! the run's layout once, every frame, and the events (disturbances
//! switching, saturation, the stop and its [`StopReason`]).

use crate::sim::law::Feedback;

/// Receives the run as it happens (the MCAP writer implements it).
pub trait Recorder {
    /// Once, before the first frame.
    fn start(&mut self, layout: &RunLayout) -> Result<(), RecorderError>;
    /// Every frame, and once more for the final state.
    fn frame(&mut self, frame: &FrameRecord<'_>) -> Result<(), RecorderError>;
    /// Disturbances switching, saturation starting and ending, the stop.
    fn event(&mut self, event: &RunEvent) -> Result<(), RecorderError>;
}

/// A recorder's own failure, carried through unchanged.
pub type RecorderError = Box<dyn std::error::Error + Send + Sync>;

/// A recorder that keeps nothing.
#[derive(Debug, Default, Clone, Copy)]
pub struct NullRecorder;

impl Recorder for NullRecorder {
    fn start(&mut self, _: &RunLayout) -> Result<(), RecorderError> {
        Ok(())
    }
    fn frame(&mut self, _: &FrameRecord<'_>) -> Result<(), RecorderError> {
        Ok(())
    }
    fn event(&mut self, _: &RunEvent) -> Result<(), RecorderError> {
        Ok(())
    }
}

/// Names of what each frame carries.
#[derive(Debug, Clone, PartialEq)]
pub struct RunLayout {
    pub dt_s: f64,
    pub frames: u64,
    pub state_fields: Vec<String>,
    pub command_fields: Vec<String>,
    /// The prediction model's state fields (names with unit suffixes), empty
    /// without a prediction; the open- and the closed-loop prediction's.
    pub prediction_fields: Vec<String>,
}

/// One frame as the recorder sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameRecord<'a> {
    pub k: u64,
    pub t_s: f64,
    /// True plant state, per state field.
    pub state: &'a [f64],
    /// What the law saw: the sensor model's measurement of `state`.
    pub measured: &'a [f64],
    /// Commands sent this frame (empty on the final record).
    pub commands: &'a [f64],
    pub saturated: &'a [bool],
    pub reference_speed_mps: f64,
    /// The law's feedback on `measured` (on the final record, what it would
    /// be: no commands are sent).
    pub feedback: &'a Feedback,
    pub wind_body_mps: [f64; 2],
    /// Predicted absolute state per prediction field.
    pub predicted: &'a [f64],
    /// The closed-loop prediction's absolute state per prediction field
    /// (empty without a prediction).
    pub closed_loop: &'a [f64],
}

/// Something that happened at a time.
#[derive(Debug, Clone, PartialEq)]
pub enum RunEvent {
    WindChanged { t_s: f64, u_mps: f64, w_mps: f64 },
    DoubletStarted { t_s: f64, input: String },
    DoubletEnded { t_s: f64, input: String },
    TransitionStarted { t_s: f64, to_mps: f64 },
    TransitionEnded { t_s: f64 },
    SaturationStarted { t_s: f64, field: String },
    SaturationEnded { t_s: f64, field: String },
    Stopped { t_s: f64, reason: StopReason },
}

/// Why a run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum StopReason {
    Completed,
    NonFinite {
        field: String,
    },
    Attitude {
        field: String,
        value_rad: f64,
        limit_rad: f64,
    },
    Speed {
        airspeed_mps: f64,
        limit_mps: f64,
    },
}

impl StopReason {
    pub fn diverged(&self) -> bool {
        !matches!(self, StopReason::Completed)
    }
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StopReason::Completed => write!(f, "completed"),
            StopReason::NonFinite { field } => write!(f, "diverged: {field} is not finite"),
            StopReason::Attitude {
                field,
                value_rad,
                limit_rad,
            } => write!(
                f,
                "diverged: |{field}| = {:.1} deg beyond {:.1} deg",
                value_rad.to_degrees(),
                limit_rad.to_degrees()
            ),
            StopReason::Speed {
                airspeed_mps,
                limit_mps,
            } => {
                write!(
                    f,
                    "diverged: airspeed {airspeed_mps:.2} m/s beyond {limit_mps:.2} m/s"
                )
            }
        }
    }
}
