//! Reading a run log back: metadata, per-channel time series as columns,
//! and events, for replay and plotting.
//!
//! The file is streamed front to back with the `mcap` crate's linear
//! record reader (module `records`), which needs no summary or footer, so a
//! log whose writer was killed reads as far as it goes. Each chunk is
//! decoded completely and its CRC checked (module `chunk`) before any of its
//! messages is used: a run is recovered up to its last intact chunk, and
//! [`RunData::truncated`] says it ended early, with
//! [`RunData::truncation`] saying where and why.
//!
//! Every frame channel's messages are frames `k = 0, 1, 2, ...` in order
//! (the schema's `k`): a frame missing or repeated is damage, a
//! [`LogError::Discontinuity`] naming the first bad frame, not a shorter
//! or longer run.
//!
//! Nothing from the file is trusted: every failure is a [`LogError`] or a
//! truncation, never a panic (`tests/log_damaged.rs`: cuts, random byte
//! changes, a writer killed with SIGKILL).

use super::chunk::chunk_records;
use super::error::LogError;
use super::frame_decode::{Decoded, FrameShape, Key};
use super::records::Records;
use super::schema::{
    gain_names, Event, RunMetadata, ScenarioText, Versions, LOG_SCHEMA_VERSION, META_CONTROLLER,
    META_MODELS, META_RUN, META_SCENARIO, META_VERSIONS, STOP_KIND, TOPIC_ACTUATORS,
    TOPIC_CLOSED_LOOP, TOPIC_CONTROLLER, TOPIC_EVENTS, TOPIC_MEASURED, TOPIC_PLANT,
    TOPIC_PREDICTION,
};
use mcap::records::Record;
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufReader, Cursor, ErrorKind, Read};
use std::path::{Path, PathBuf};

/// One channel's frames as columns. `columns[i]` is the time series of
/// `names[i]`; every column has one value per frame (NaN where the log has
/// `null`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Series {
    pub k: Vec<u64>,
    pub t_s: Vec<f64>,
    pub names: Vec<String>,
    pub columns: Vec<Vec<f64>>,
}

impl Series {
    fn with_names(names: Vec<String>) -> Self {
        Series {
            columns: vec![Vec::new(); names.len()],
            names,
            ..Series::default()
        }
    }

    /// The column of `name`, if the channel has it.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        let i = self.names.iter().position(|n| n == name)?;
        Some(&self.columns[i])
    }

    /// Number of frames.
    pub fn len(&self) -> usize {
        self.k.len()
    }

    pub fn is_empty(&self) -> bool {
        self.k.is_empty()
    }
}

/// Everything a run log holds.
#[derive(Debug, Clone)]
pub struct RunData {
    pub path: PathBuf,
    pub versions: Versions,
    pub setup: RunMetadata,
    pub scenario: Option<ScenarioText>,
    pub controller_json: Option<String>,
    /// Model name → model JSON text.
    pub models: BTreeMap<String, String>,
    /// `/plant/state`, columns named by `setup.state_fields`.
    pub plant: Series,
    /// `/actuators`, columns named by `setup.command_fields`.
    pub actuators: Series,
    /// Per command (in `setup.command_fields` order), per frame of
    /// `actuators`: whether it was saturated.
    pub saturated: Vec<Vec<bool>>,
    /// `/controller`, columns named by their message path: `airspeed_mps`,
    /// `x_err.<state>`, `u_cmd.<input>`, `u_trim.<input>`,
    /// `gains.k_<input>_<state>`.
    pub controller: Series,
    /// `/linear/prediction`, columns named by `setup.model_states`.
    pub prediction: Series,
    /// `/plant/measured` (log schema 1.2), columns named by
    /// `setup.state_fields`; no frames in an older log.
    pub measured: Series,
    /// `/linear/closed_loop` (log schema 1.3), columns named by
    /// `setup.model_states`; no frames in an older log.
    pub closed_loop: Series,
    pub events: Vec<Event>,
    /// The log ended before its footer: the writer was killed or the file
    /// was cut. The data above is the intact prefix.
    pub truncated: bool,
    /// Where and why reading stopped early, when `truncated`.
    pub truncation: Option<String>,
}

impl RunData {
    /// The final `stop` event, present when the run was finished properly.
    pub fn stop_event(&self) -> Option<&Event> {
        self.events.iter().rev().find(|e| e.kind == STOP_KIND)
    }
}

/// Reads a run log. See the module doc for what a damaged file gives.
pub fn read_run(path: impl AsRef<Path>) -> Result<RunData, LogError> {
    let path = path.as_ref();
    let io = |source| LogError::Io {
        path: path.to_path_buf(),
        source,
    };
    // A FIFO or device would block or never end: refused before opening.
    crate::input::check_regular_file(path).map_err(|e| match e {
        crate::input::InputError::Io { source, .. } => io(source),
        other => LogError::Input(other),
    })?;
    let file = File::open(path).map_err(io)?;
    let len = file.metadata().map_err(io)?.len();
    read_from(path, BufReader::new(file), len)
}

/// [`read_run`] on bytes already in memory; `path` names them in errors.
pub fn read_run_bytes(path: &Path, bytes: &[u8]) -> Result<RunData, LogError> {
    read_from(path, bytes, bytes.len() as u64)
}

/// Reads a log of `len` bytes from `source`.
fn read_from(path: &Path, mut source: impl Read, len: u64) -> Result<RunData, LogError> {
    let mut magic = [0u8; 8];
    let not_mcap = |detail: &str| LogError::NotMcap {
        path: path.to_path_buf(),
        detail: detail.into(),
    };
    match source.read_exact(&mut magic) {
        Ok(()) if magic[..] == mcap::MAGIC[..] => {}
        Ok(()) => return Err(not_mcap("it does not start with the MCAP magic bytes")),
        Err(e) if e.kind() == ErrorKind::UnexpectedEof => {
            return Err(not_mcap("it is shorter than the MCAP magic bytes"))
        }
        Err(source) => {
            return Err(LogError::Io {
                path: path.to_path_buf(),
                source,
            })
        }
    }
    let reader = Records::new(Cursor::new(magic).chain(source), len);
    let mut acc = Accumulator::new(path);
    let mut chunks = 0usize;
    let mut stopped: Option<String> = None;
    let mut saw_data_end = false;
    let mut saw_footer = false;
    for record in reader {
        let record = match record {
            Ok(r) => r,
            Err(e) => {
                stopped = Some(e.to_string());
                break;
            }
        };
        match record {
            Record::Chunk { header, data } => match chunk_records(&header, &data) {
                Ok(records) => {
                    for r in records {
                        acc.record(r)?;
                    }
                    chunks += 1;
                }
                Err(e) => {
                    stopped = Some(format!("chunk {} is damaged: {e}", chunks + 1));
                    break;
                }
            },
            Record::DataEnd(_) => saw_data_end = true,
            Record::Footer(_) => saw_footer = true,
            other => acc.record(other)?,
        }
    }
    // The record stream checks the end magic after the footer.
    let truncation = if saw_footer && stopped.is_none() {
        None
    } else {
        let part = if saw_data_end {
            "the whole data section (the summary, footer or end magic is missing)"
        } else {
            "its data section"
        };
        let last_frame = match (acc.plant.k.last(), acc.plant.t_s.last()) {
            (Some(k), Some(t_s)) => format!("frame k = {k}, t_s = {t_s}"),
            _ => "no frame".to_string(),
        };
        let why = stopped.map_or(String::new(), |e| format!(": {e}"));
        Some(format!(
            "the log ends early: read {chunks} complete chunks of {part}, up to {last_frame}{why}"
        ))
    };
    acc.finish(truncation)
}

/// Builds [`RunData`] record by record.
struct Accumulator {
    path: PathBuf,
    topics: HashMap<u16, String>,
    versions: Option<Versions>,
    setup: Option<RunMetadata>,
    scenario: Option<ScenarioText>,
    controller_json: Option<String>,
    models: BTreeMap<String, String>,
    columns: Option<FrameColumns>,
    plant: Series,
    events: Vec<Event>,
    counts: HashMap<u16, usize>,
}

/// The frame channels' columns and how to decode each channel's messages.
struct FrameColumns {
    plant: FrameShape,
    actuators: (Series, FrameShape),
    saturated: Vec<Vec<bool>>,
    controller: (Series, FrameShape),
    prediction: (Series, FrameShape),
    measured: (Series, FrameShape),
    closed_loop: (Series, FrameShape),
    /// The message being decoded, reused.
    scratch: Decoded,
}

fn keys(group: Option<&'static str>, names: &[String]) -> Vec<Key> {
    names
        .iter()
        .map(|n| Key {
            group,
            key: n.clone(),
        })
        .collect()
}

impl FrameColumns {
    fn new(s: &RunMetadata) -> Self {
        let mut ctl = keys(None, &["airspeed_mps".to_string()]);
        ctl.extend(keys(Some("x_err"), &s.model_states));
        ctl.extend(keys(Some("u_cmd"), &s.model_inputs));
        ctl.extend(keys(Some("u_trim"), &s.model_inputs));
        ctl.extend(keys(
            Some("gains"),
            &gain_names(&s.model_inputs, &s.model_states),
        ));
        let ctl = FrameShape::new(ctl, None);
        let act = FrameShape::new(
            keys(None, &s.command_fields),
            Some(("saturated", s.command_fields.clone())),
        );
        let pred = || FrameShape::new(keys(Some("x"), &s.model_states), None);
        FrameColumns {
            plant: FrameShape::new(keys(None, &s.state_fields), None),
            actuators: (Series::with_names(s.command_fields.clone()), act),
            saturated: vec![Vec::new(); s.command_fields.len()],
            controller: (Series::with_names(ctl.column_names()), ctl),
            prediction: (Series::with_names(s.model_states.clone()), pred()),
            closed_loop: (Series::with_names(s.model_states.clone()), pred()),
            measured: (
                Series::with_names(s.state_fields.clone()),
                FrameShape::new(keys(None, &s.state_fields), None),
            ),
            scratch: Decoded::default(),
        }
    }
}

/// Why a frame message was not appended.
enum FrameProblem {
    Invalid(String),
    /// The frame number is not the next one: (expected, found).
    Discontinuous(u64, u64),
}

/// Decodes one frame message and appends its values to `series`; a bad
/// message, or one whose `k` is not the next frame, leaves the columns as
/// they were. The flags are in `scratch`.
fn push_frame(
    series: &mut Series,
    shape: &FrameShape,
    data: &[u8],
    scratch: &mut Decoded,
) -> Result<(), FrameProblem> {
    let (k, t_s) = shape.decode(data, scratch).map_err(FrameProblem::Invalid)?;
    let expected = series.k.last().map_or(0, |last| last + 1);
    if k != expected {
        return Err(FrameProblem::Discontinuous(expected, k));
    }
    series.k.push(k);
    series.t_s.push(t_s);
    for (col, v) in series.columns.iter_mut().zip(&scratch.values) {
        col.push(*v);
    }
    Ok(())
}

impl Accumulator {
    fn new(path: &Path) -> Self {
        Accumulator {
            path: path.to_path_buf(),
            topics: HashMap::new(),
            versions: None,
            setup: None,
            scenario: None,
            controller_json: None,
            models: BTreeMap::new(),
            columns: None,
            plant: Series::default(),
            events: Vec::new(),
            counts: HashMap::new(),
        }
    }

    fn bad_meta(&self, name: &'static str, detail: impl Into<String>) -> LogError {
        LogError::BadMetadata {
            path: self.path.clone(),
            name,
            detail: detail.into(),
        }
    }

    fn record(&mut self, record: Record) -> Result<(), LogError> {
        match record {
            Record::Channel(c) => {
                self.topics.insert(c.id, c.topic);
            }
            Record::Metadata(m) => self.metadata(&m.name, m.metadata)?,
            Record::Message { header, data } => self.message(header.channel_id, &data)?,
            // Schemas are regenerated from the setup; indexes and summary
            // records are not needed by a front-to-back read.
            _ => {}
        }
        Ok(())
    }

    fn metadata(&mut self, name: &str, mut m: BTreeMap<String, String>) -> Result<(), LogError> {
        match name {
            META_VERSIONS => {
                let v = Versions::from_metadata(&m).map_err(|e| self.bad_meta(META_VERSIONS, e))?;
                if v.log_schema > LOG_SCHEMA_VERSION {
                    return Err(LogError::NewerSchema {
                        path: self.path.clone(),
                        found: v.log_schema,
                        supported: LOG_SCHEMA_VERSION,
                    });
                }
                self.versions = Some(v);
            }
            META_RUN => {
                let json = m
                    .remove("json")
                    .ok_or_else(|| self.bad_meta(META_RUN, "no `json` key"))?;
                let setup: RunMetadata = serde_json::from_str(&json)
                    .map_err(|e| self.bad_meta(META_RUN, e.to_string()))?;
                let columns = FrameColumns::new(&setup);
                self.plant = Series::with_names(setup.state_fields.clone());
                self.columns = Some(columns);
                self.setup = Some(setup);
            }
            META_SCENARIO => {
                self.scenario = Some(ScenarioText {
                    name: m.remove("name").unwrap_or_default(),
                    text: m.remove("text").unwrap_or_default(),
                })
            }
            META_CONTROLLER => self.controller_json = m.remove("json"),
            META_MODELS => self.models = m,
            // Metadata added by other tools is not ours to interpret.
            _ => {}
        }
        Ok(())
    }

    fn message(&mut self, channel_id: u16, data: &[u8]) -> Result<(), LogError> {
        let Some(topic) = self.topics.get(&channel_id).cloned() else {
            return Err(LogError::BadMessage {
                path: self.path.clone(),
                topic: format!("channel {channel_id}"),
                index: 0,
                detail: "the channel was never announced".into(),
            });
        };
        let index = {
            let n = self.counts.entry(channel_id).or_insert(0);
            *n += 1;
            *n - 1
        };
        let bad = |detail: String| LogError::BadMessage {
            path: self.path.clone(),
            topic: topic.clone(),
            index,
            detail,
        };
        if topic == TOPIC_EVENTS {
            let event: Event = serde_json::from_slice(data).map_err(|e| bad(e.to_string()))?;
            self.events.push(event);
            return Ok(());
        }
        let Some(cols) = self.columns.as_mut() else {
            return Err(bad(format!(
                "it precedes the `{META_RUN}` metadata that names its fields"
            )));
        };
        let FrameColumns {
            plant,
            actuators,
            saturated,
            controller,
            prediction,
            measured,
            closed_loop,
            scratch,
        } = cols;
        match topic.as_str() {
            TOPIC_PLANT => push_frame(&mut self.plant, plant, data, scratch),
            TOPIC_ACTUATORS => {
                push_frame(&mut actuators.0, &actuators.1, data, scratch).map(|()| {
                    for (col, f) in saturated.iter_mut().zip(&scratch.flags) {
                        col.push(*f);
                    }
                })
            }
            TOPIC_CONTROLLER => push_frame(&mut controller.0, &controller.1, data, scratch),
            TOPIC_PREDICTION => push_frame(&mut prediction.0, &prediction.1, data, scratch),
            TOPIC_MEASURED => push_frame(&mut measured.0, &measured.1, data, scratch),
            TOPIC_CLOSED_LOOP => push_frame(&mut closed_loop.0, &closed_loop.1, data, scratch),
            // Channels added by other tools are skipped.
            _ => Ok(()),
        }
        .map_err(|problem| match problem {
            FrameProblem::Invalid(detail) => bad(detail),
            FrameProblem::Discontinuous(expected, found) => LogError::Discontinuity {
                path: self.path.clone(),
                topic: topic.clone(),
                index,
                expected,
                found,
                what: if found > expected {
                    format!("{} frames missing", found - expected)
                } else {
                    "a repeat or a frame out of order".into()
                },
            },
        })
    }

    fn finish(self, truncation: Option<String>) -> Result<RunData, LogError> {
        let versions = self.versions.ok_or(LogError::MissingMetadata {
            path: self.path.clone(),
            name: META_VERSIONS,
        })?;
        let (Some(setup), Some(cols)) = (self.setup, self.columns) else {
            return Err(LogError::MissingMetadata {
                path: self.path,
                name: META_RUN,
            });
        };
        Ok(RunData {
            path: self.path,
            versions,
            setup,
            scenario: self.scenario,
            controller_json: self.controller_json,
            models: self.models,
            plant: self.plant,
            actuators: cols.actuators.0,
            saturated: cols.saturated,
            controller: cols.controller.0,
            prediction: cols.prediction.0,
            measured: cols.measured.0,
            closed_loop: cols.closed_loop.0,
            events: self.events,
            truncated: truncation.is_some(),
            truncation,
        })
    }
}
