//! Run logs for the replay tests: a small hand-made log with known errors,
//! and a real closed-loop run of the paper's linear model recorded through
//! a minimal [`Recorder`] over [`RunLogWriter`] (the real one belongs to
//! `heli run`), plus the `heli` binary.

#![allow(dead_code)] // each test binary uses its own part of the support

use heli::log::{
    LogFrame, LogOptions, LogSummary, PlantKind, RunHeader, RunLogWriter, RunMetadata,
    ScenarioText, StopKind, TrimPoint, Versions,
};
use heli::model::LinearModel;
use heli::sim::law::{ControlLaw, Controller, LawSpec};
use heli::sim::runner::{
    self, DivergenceLimits, LinearPlantSim, Plant, Prediction, Recorder, RecorderError, RunEvent,
    RunLayout,
};
use heli::sim::scenario::PaperGains;
use heli::sim::schedule::GainPoint;
use heli::units::Quantity;
use nalgebra::DVector;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub fn heli(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_heli"))
        .args(args)
        .output()
        .expect("heli runs")
}

/// stdout as the one JSON object `--json` promises.
pub fn json_of(out: &Output) -> serde_json::Value {
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "not one JSON object ({e}): {}\nstderr: {}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        )
    })
}

pub fn paper_model_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("aircraft/xcell60/linear/paper-10mph.json")
}

fn strings(names: &[&str]) -> Vec<String> {
    names.iter().map(|s| s.to_string()).collect()
}

/// A linear-plant header whose model states and plant fields are `states`
/// and whose only input and command is `delta_lon_rad`.
pub fn small_header(states: &[&str], dt_s: f64, duration_s: f64) -> RunHeader {
    RunHeader {
        setup: RunMetadata {
            plant_kind: PlantKind::Linear,
            dt_s,
            duration_s,
            trim: TrimPoint {
                airspeed_mps: 4.4704,
                x: states.iter().map(|s| (s.to_string(), 0.0)).collect(),
                u: BTreeMap::from([("delta_lon_rad".to_string(), 0.0)]),
            },
            initial_offsets: BTreeMap::new(),
            state_fields: strings(states),
            command_fields: strings(&["delta_lon_rad"]),
            model_states: strings(states),
            model_inputs: strings(&["delta_lon_rad"]),
            model_state_units: vec![],
            model_input_units: vec![],
        },
        versions: Versions::current(None, None),
        scenario: ScenarioText {
            name: "hand-made.toml".into(),
            text: "[plant]\nkind = \"linear\"\n".into(),
        },
        controller_json: "{}".into(),
        models: BTreeMap::new(),
    }
}

/// Writes a log whose frame `k` has `x_err[k]` and `prediction[k]` (one
/// value per state of `header`); the plant state is `x_err`, commands 0.
pub fn write_frames(
    path: &Path,
    header: &RunHeader,
    x_err: &[Vec<f64>],
    prediction: &[Vec<f64>],
) -> LogSummary {
    write_frames_with(path, header, x_err, prediction, LogOptions::default())
}

/// [`write_frames`] with the writer's `options` (e.g. another encoding).
pub fn write_frames_with(
    path: &Path,
    header: &RunHeader,
    x_err: &[Vec<f64>],
    prediction: &[Vec<f64>],
    options: LogOptions,
) -> LogSummary {
    let mut w = RunLogWriter::create_with(path, header, options).unwrap();
    let n = header.setup.model_states.len();
    let gains = vec![0.0; n];
    for (k, (x, p)) in x_err.iter().zip(prediction).enumerate() {
        w.frame(&LogFrame {
            k: k as u64,
            t_s: k as f64 * header.setup.dt_s,
            plant_state: x,
            commands: &[0.0],
            saturated: &[false],
            airspeed_mps: 4.4704,
            x_err: x,
            u_cmd: &[0.0],
            u_trim: &[0.0],
            gains: &gains,
            prediction: p,
            closed_loop: p,
            measured: x,
            pose: None,
        })
        .unwrap();
    }
    w.finish(StopKind::Completed, "hand-made frames written")
        .unwrap()
}

/// Records a run of a [`LinearPlantSim`] without trim (plant fields are the
/// model states with unit suffixes, absolute = deviation) into a run log.
/// The header is written at the first frame, whose state is the offset.
struct LogRecorder<'a> {
    path: &'a Path,
    dt_s: f64,
    duration_s: f64,
    k_fixed: Vec<f64>,
    options: LogOptions,
    writer: Option<RunLogWriter>,
    layout: Option<RunLayout>,
}

impl Recorder for LogRecorder<'_> {
    fn start(&mut self, layout: &RunLayout) -> Result<(), RecorderError> {
        self.layout = Some(layout.clone());
        Ok(())
    }

    fn frame(&mut self, f: &runner::FrameRecord<'_>) -> Result<(), RecorderError> {
        let layout = self.layout.as_ref().ok_or("frame before start")?;
        if self.writer.is_none() {
            let setup = RunMetadata {
                plant_kind: PlantKind::Linear,
                dt_s: self.dt_s,
                duration_s: self.duration_s,
                trim: TrimPoint {
                    airspeed_mps: 4.4704,
                    x: layout
                        .state_fields
                        .iter()
                        .map(|s| (s.clone(), 0.0))
                        .collect(),
                    u: layout
                        .command_fields
                        .iter()
                        .map(|s| (s.clone(), 0.0))
                        .collect(),
                },
                initial_offsets: layout
                    .state_fields
                    .iter()
                    .cloned()
                    .zip(f.state.iter().copied())
                    .collect(),
                state_fields: layout.state_fields.clone(),
                command_fields: layout.command_fields.clone(),
                model_states: layout.state_fields.clone(),
                model_inputs: layout.command_fields.clone(),
                model_state_units: vec![],
                model_input_units: vec![],
            };
            let header = RunHeader {
                setup,
                versions: Versions::current(None, None),
                scenario: ScenarioText {
                    name: "replay-linear.toml".into(),
                    // No delay given: the linear plant's default of 0.
                    text: "[plant]\nkind = \"linear\"\n".into(),
                },
                controller_json: "{}".into(),
                models: BTreeMap::new(),
            };
            self.writer = Some(RunLogWriter::create_with(self.path, &header, self.options)?);
        }
        let nan = vec![f64::NAN; layout.command_fields.len()];
        let commands = if f.commands.is_empty() {
            &nan[..]
        } else {
            f.commands
        };
        let saturated = vec![false; commands.len()];
        self.writer.as_mut().ok_or("no writer")?.frame(&LogFrame {
            k: f.k,
            t_s: f.t_s,
            plant_state: f.state,
            commands,
            saturated: &saturated,
            airspeed_mps: f.feedback.gain_speed_mps,
            x_err: f.state,
            u_cmd: commands,
            u_trim: &vec![0.0; commands.len()],
            gains: &self.k_fixed,
            prediction: f.predicted,
            closed_loop: f.closed_loop,
            measured: f.measured,
            pose: None,
        })?;
        Ok(())
    }

    fn event(&mut self, e: &RunEvent) -> Result<(), RecorderError> {
        if let RunEvent::Stopped { reason, .. } = e {
            let stop = if reason.diverged() {
                StopKind::Diverged
            } else {
                StopKind::Completed
            };
            if let Some(w) = self.writer.take() {
                w.finish(stop, &reason.to_string())?;
            }
        }
        Ok(())
    }
}

/// Flies the paper's model with DEFC from Table IV's offsets (u = w =
/// 5 mph) for `frames` frames at 1 kHz, no delays, and logs it to `path`.
pub fn write_linear_run(path: &Path, frames: u64) {
    write_linear_run_with(path, frames, LogOptions::default())
}

/// [`write_linear_run`] with the writer's `options`.
pub fn write_linear_run_with(path: &Path, frames: u64, options: LogOptions) {
    let model = LinearModel::load(paper_model_path()).unwrap();
    let dt_s = 0.001;
    let mut plant = LinearPlantSim::new(&model, dt_s, 0).unwrap();
    let k = PaperGains::Defc.k();
    let spec = LawSpec {
        states: model.states.clone(),
        inputs: model.inputs.clone(),
        controller: Controller::Fixed(GainPoint {
            k: k.clone(),
            x_trim: DVector::zeros(model.n()),
            u_trim: DVector::zeros(model.m()),
        }),
        held: vec![],
        stabilizer: None,
        limits: vec![],
    };
    let law = ControlLaw::new(spec, plant.state_fields(), plant.command_fields()).unwrap();
    let setup = runner::RunSetup {
        dt_s,
        frames,
        trim_speed_mps: 4.4704,
        offsets: [("u", "5 mph"), ("w", "5 mph")]
            .iter()
            .map(|(n, q)| (n.to_string(), Quantity::parse(q).unwrap()))
            .collect(),
        disturbances: vec![],
        sensors: runner::SensorSpec::none(),
        transition: None,
        limits: DivergenceLimits {
            max_attitude_rad: 1.0,
            max_speed_mps: 40.0,
        },
        prediction: Some(Prediction {
            model: model.clone(),
            delay_frames: 0,
            lag: Default::default(),
        }),
    };
    // Row-major K, as the log's `gains` are.
    let k_fixed = (0..k.nrows())
        .flat_map(|i| (0..k.ncols()).map(move |j| (i, j)))
        .map(|(i, j)| k[(i, j)])
        .collect();
    let mut rec = LogRecorder {
        path,
        dt_s,
        duration_s: frames as f64 * dt_s,
        k_fixed,
        options,
        writer: None,
        layout: None,
    };
    runner::run(&mut plant, &law, &setup, &mut rec).unwrap();
}
