//! The figure of [`super::runs::figure`] drawn from logs streamed from
//! disk ([`crate::log::stream_run`]), in memory bounded by the picture, not
//! by the logs' length: what `heli plot` draws.
//!
//! # Passes
//!
//! The pixel columns a long line is thinned to are columns of the time
//! axis, and the automatic time axis ends at 1.5 times the latest settling
//! time, which needs each series' final value and largest excursion before
//! any sample can be judged ([`super::settle`]). An envelope fine enough to
//! be re-binned exactly onto columns not yet known would have to keep every
//! sample, so each log is read in up to three streaming passes instead:
//!
//! 1. [`survey`]: the log's metadata, events and frame counts (every check
//!    of the reader, so a damaged log fails here with the reader's error),
//!    and per series its sample count, time extent, final value and value
//!    extent ([`super::settle::SeriesStats`]);
//! 2. only for the automatic axis (no `--time`), and only when pass 1 did
//!    not decide it: each series' settling time. Pass 1 brackets each
//!    settling time (`SettleBlocks`: blocks of samples growing by 1 %, so
//!    to 1 % from time 0 at a fixed rate) and the axis end is a monotone
//!    step function of it (a 1, 2, 2.5 or 5 × 10ⁿ, or the data's end), so
//!    when both ends of the brackets give the same axis that is the axis;
//! 3. the samples drawn: a series of at most [`SAMPLES_PER_COLUMN_KEPT`] ×
//!    columns samples (which the renderer draws unthinned) whole, a longer
//!    one as its envelope per pixel column ([`super::envelope`]: first,
//!    last, lowest, highest, earliest and latest sample of each column, so
//!    a one-frame spike stays visible).
//!
//! So a figure whose series are all that short is the whole-log figure
//! exactly, and renders to the same bytes; a longer one has the same axes
//! (they come from the extremes, which the envelope keeps) and draws each
//! column's extremes, as the renderer's own thinning does.
//!
//! # Memory
//!
//! Per log: the reader's (about 1 MiB for heli's logs, see
//! [`crate::log::reader`]), its metadata and events, and per series O(1)
//! numbers in passes 1 and 2, plus in pass 1 its settling blocks (at most
//! 40 bytes × about 1,150 blocks for 3.6 M samples, ~4,100 for 2⁶⁴). In
//! pass 3, per series, either at most 4 samples per pixel column or an
//! envelope of at most `RUNS_PER_COLUMN` (2) runs of 6 samples per column:
//! with the 676 pixel columns of a panel's plotting area (`plot_columns`
//! in the renderer; tested below), 676 × (24 + 2 × 152) bytes of runs
//! plus at most 676 × 2 × 7 kept samples of 16 bytes when it is drawn,
//! under 400 kB per series; a `grid` figure of 7 panels has 14 series per
//! run. A command's per-frame trim pairs
//! `/actuators` frame k with `/controller` frame k: at most
//! [`MAX_LEAD_FRAMES`] frames of one wait for the other (heli writes them
//! side by side). None of it grows with the log's length; `heli bench
//! replay` measures `heli plot` on a 3.6 M-frame log (the README has the
//! figure).

use super::axis::axis_range;
use super::decimate::SAMPLES_PER_COLUMN_KEPT;
use super::envelope::Envelope;
use super::render::plot_columns;
use super::runs::{
    disturbance_marks, fill, hull, panel_specs, plan, signals, time_axis, PlannedPanel, PlotOptions,
};
use super::settle::{SeriesStats, SettleBlocks, Settling};
use super::source::{LogFields, Signal, Source, Trim};
use super::{Figure, PlotError};
use crate::log::{stream_run, Frame, FrameChannel, FrameSink, LogStart, RunInfo};
use std::collections::VecDeque;
use std::path::Path;

/// Frames one of `/actuators` and `/controller` may run ahead of the other
/// while a command's per-frame trim pairs them.
pub const MAX_LEAD_FRAMES: usize = 1 << 16;

/// What the first pass learned of one log.
#[derive(Debug, Clone)]
pub struct SurveyedLog {
    /// Everything the log holds but its frames.
    pub info: RunInfo,
    fields: LogFields,
    /// Per panel of the options: the sources this log has.
    signals: Vec<Signal>,
    /// Every source the survey read.
    stats: Vec<Surveyed>,
}

/// A source, its stats, and the bracket of its settling time (None
/// without a finite sample).
type Surveyed = (Source, SeriesStats, Option<(f64, f64)>);

impl SurveyedLog {
    fn surveyed(&self, source: &Source) -> Option<&Surveyed> {
        self.stats.iter().find(|(s, _, _)| s == source)
    }

    fn stats(&self, source: &Source) -> SeriesStats {
        self.surveyed(source).map(|s| s.1).unwrap_or_default()
    }

    fn settling_bracket(&self, source: &Source) -> Option<(f64, f64)> {
        self.surveyed(source).and_then(|s| s.2)
    }
}

/// Pass 1 over the log at `path`: see the module doc.
pub fn survey(path: &Path, options: &PlotOptions) -> Result<SurveyedLog, PlotError> {
    let specs = panel_specs(options);
    let mut fields = None;
    let mut sink = Feeding::new(
        |start: &LogStart<'_>, f: &LogFields| {
            fields = Some((f.clone(), start.setup.clone()));
            // Before the frame counts are known, a command's trim is read
            // both ways: per frame and constant.
            let signals = signals(f, start.setup, &specs, options.degrees, true);
            let mut sources: Vec<Source> = Vec::new();
            for (signal, spec) in signals.iter().zip(&specs) {
                let constant = signal
                    .plant
                    .and_then(|s| s.with_constant_trim(start.setup, spec.key));
                for s in [signal.plant, constant, signal.prediction]
                    .into_iter()
                    .flatten()
                {
                    if !sources.contains(&s) {
                        sources.push(s);
                    }
                }
            }
            Some(sources)
        },
        Vec::<(SeriesStats, SettleBlocks)>::new(),
        |stats: &mut Vec<(SeriesStats, SettleBlocks)>, i, t, y| {
            if stats.len() <= i {
                stats.resize(i + 1, Default::default());
            }
            stats[i].0.observe(t, y);
            stats[i].1.observe(t, y);
        },
    );
    let info = stream_run(path, &mut sink)?;
    let (lost, sources, mut stats) = sink.finish();
    let Some((fields, setup)) = fields else {
        // A log the reader accepts has started its sink.
        return Err(PlotError::Changed {
            path: path.to_path_buf(),
            what: "it names no fields".into(),
        });
    };
    stats.resize(sources.len(), Default::default());
    let stats = stats.into_iter().map(|(stats, blocks)| {
        let bracket = stats.settling().map(|s| blocks.bracket(&s));
        (stats, bracket)
    });
    let paired = info.frames(FrameChannel::Controller) == info.frames(FrameChannel::Actuators);
    let signals = signals(&fields, &setup, &specs, options.degrees, paired);
    let per_frame = signals.iter().any(|s| {
        matches!(
            s.plant,
            Some(Source::Command {
                trim: Trim::PerFrame(_),
                ..
            })
        )
    });
    if lost && per_frame {
        return Err(too_far_apart(path));
    }
    Ok(SurveyedLog {
        info,
        fields,
        signals,
        stats: sources
            .into_iter()
            .zip(stats)
            .map(|(source, (stats, bracket))| (source, stats, bracket))
            .collect(),
    })
}

fn too_far_apart(path: &Path) -> PlotError {
    PlotError::TooFarApart {
        path: path.to_path_buf(),
        lead_frames: MAX_LEAD_FRAMES,
    }
}

/// Passes 2 and 3 over the surveyed `logs`: the figure titled `title`.
pub fn figure(
    title: &str,
    logs: &[SurveyedLog],
    options: &PlotOptions,
) -> Result<Figure, PlotError> {
    let specs = panel_specs(options);
    let infos: Vec<&RunInfo> = logs.iter().map(|l| &l.info).collect();
    let signals: Vec<Vec<Signal>> = logs.iter().map(|l| l.signals.clone()).collect();
    let planned = plan(&infos, &signals, &specs, options);
    let stats = |run: usize, source: &Source| logs[run].stats(source);
    let all = || planned.iter().flat_map(|p| &p.series);
    let marks = disturbance_marks(&infos);
    let t_finite = all()
        .filter_map(|s| stats(s.run, &s.source).t_finite)
        .reduce(hull);
    // The automatic axis from the survey's brackets of the settling
    // times when both ends give the same axis (the axis is monotone in the
    // settling time); else from the exact times of a second pass.
    let axis = |settled: Option<f64>| {
        time_axis(t_finite, &marks, options.time_s, || {
            Ok::<_, PlotError>(settled)
        })
    };
    let brackets: Vec<(f64, f64)> = all()
        .filter_map(|s| logs[s.run].settling_bracket(&s.source))
        .collect();
    let early = axis(brackets.iter().map(|b| b.0).reduce(f64::max))?;
    let late = axis(brackets.iter().map(|b| b.1).reduce(f64::max))?;
    let time_s = if early == late {
        early
    } else {
        time_axis(t_finite, &marks, options.time_s, || {
            settled_end(logs, &planned)
        })?
    };
    let columns = plot_columns(planned.len())?;
    // Each series' collector, in the plan's order.
    let mut collectors: Vec<Collector> = Vec::new();
    for panel in &planned {
        let x = time_s.unwrap_or_else(|| {
            let t = panel
                .series
                .iter()
                .filter_map(|s| stats(s.run, &s.source).t_plottable)
                .reduce(hull);
            let range = axis_range(t, 0.0);
            (range.start, range.end)
        });
        for s in &panel.series {
            collectors.push(
                if stats(s.run, &s.source).samples <= SAMPLES_PER_COLUMN_KEPT * columns {
                    Collector::Whole(Vec::new(), Vec::new())
                } else {
                    Collector::Envelope(Envelope::new(x, columns))
                },
            );
        }
    }
    read_again(logs, &planned, &mut collectors, |c, t, y| c.observe(t, y))?;
    let mut samples = collectors.into_iter().map(Collector::into_series);
    let panels = fill(planned, |_| samples.next().unwrap_or_default());
    let mut figure = Figure::new(title, panels);
    figure.marks = marks;
    figure.time_s = time_s;
    Ok(figure)
}

/// Pass 2: the latest settling time over every planned series.
fn settled_end(logs: &[SurveyedLog], planned: &[PlannedPanel]) -> Result<Option<f64>, PlotError> {
    let mut settlings: Vec<Option<Settling>> = planned
        .iter()
        .flat_map(|p| &p.series)
        .map(|s| logs[s.run].stats(&s.source).settling())
        .collect();
    read_again(logs, planned, &mut settlings, |s, t, y| {
        if let Some(s) = s {
            s.observe(t, y)
        }
    })?;
    Ok(settlings
        .iter()
        .flatten()
        .map(Settling::settled_t)
        .reduce(f64::max))
}

/// Reads every log again, handing each planned series' samples to its
/// accumulator in `acc` (in the plan's order).
fn read_again<A>(
    logs: &[SurveyedLog],
    planned: &[PlannedPanel],
    acc: &mut [A],
    observe: impl Fn(&mut A, f64, f64) + Copy,
) -> Result<(), PlotError> {
    let series: Vec<_> = planned.iter().flat_map(|p| &p.series).collect();
    for (run, log) in logs.iter().enumerate() {
        let mine: Vec<usize> = (0..series.len())
            .filter(|&i| series[i].run == run)
            .collect();
        let sources: Vec<Source> = mine.iter().map(|&i| series[i].source).collect();
        let mut changed = false;
        let mut sink = Feeding::new(
            |_: &LogStart<'_>, fields: &LogFields| {
                changed = *fields != log.fields;
                (!changed).then(|| sources.clone())
            },
            (&mut *acc, &mine),
            |(acc, mine): &mut (&mut [A], &Vec<usize>), i, t, y| observe(&mut acc[mine[i]], t, y),
        );
        let path = &log.info.path;
        let info = stream_run(path, &mut sink)?;
        let (lost, _, _) = sink.finish();
        if changed || info.frames != log.info.frames {
            return Err(PlotError::Changed {
                path: path.clone(),
                what: "its fields or frame counts differ from the first reading".into(),
            });
        }
        if lost {
            return Err(too_far_apart(path));
        }
    }
    Ok(())
}

/// Pass 3's keeping of one series.
enum Collector {
    /// Every sample: the series is short enough to draw whole.
    Whole(Vec<f64>, Vec<f64>),
    Envelope(Envelope),
}

impl Collector {
    fn observe(&mut self, t: f64, y: f64) {
        match self {
            Collector::Whole(ts, ys) => {
                ts.push(t);
                ys.push(y);
            }
            Collector::Envelope(e) => e.observe(t, y),
        }
    }

    fn into_series(self) -> (Vec<f64>, Vec<f64>) {
        match self {
            Collector::Whole(t, y) => (t, y),
            Collector::Envelope(e) => e.into_series(),
        }
    }
}

/// A [`FrameSink`] that evaluates sources on each frame and hands the
/// samples `(source index, t, y)` to `emit` with its state `acc`. `choose`
/// picks the sources once the log's fields are known (None: none).
struct Feeding<C, A, E> {
    choose: C,
    acc: A,
    emit: E,
    sources: Vec<Source>,
    fields: LogFields,
    /// Per-frame trims waiting for their frame's command, and the reverse.
    pairing: Pairing,
}

impl<C, A, E> Feeding<C, A, E>
where
    C: FnMut(&LogStart<'_>, &LogFields) -> Option<Vec<Source>>,
    E: FnMut(&mut A, usize, f64, f64),
{
    fn new(choose: C, acc: A, emit: E) -> Self {
        Feeding {
            choose,
            acc,
            emit,
            sources: Vec::new(),
            fields: LogFields::default(),
            pairing: Pairing::default(),
        }
    }

    /// Whether pairing ran out of room, the sources, and the state.
    fn finish(self) -> (bool, Vec<Source>, A) {
        (self.pairing.lost, self.sources, self.acc)
    }
}

/// `/actuators` and `/controller` frames waiting for each other.
#[derive(Default)]
struct Pairing {
    /// Per source with a per-frame trim: its index, command field and
    /// trim field.
    commands: Vec<(usize, usize, usize)>,
    /// `/actuators` frames: t, then each command's value.
    sent: VecDeque<f64>,
    /// `/controller` frames: each command's trim.
    trims: VecDeque<f64>,
    lost: bool,
}

impl<C, A, E> FrameSink for Feeding<C, A, E>
where
    C: FnMut(&LogStart<'_>, &LogFields) -> Option<Vec<Source>>,
    E: FnMut(&mut A, usize, f64, f64),
{
    fn start(&mut self, start: &LogStart<'_>) {
        self.fields = LogFields {
            actuators: start.fields(FrameChannel::Actuators).to_vec(),
            controller: start.fields(FrameChannel::Controller).to_vec(),
            prediction: start.fields(FrameChannel::Prediction).to_vec(),
        };
        self.sources = (self.choose)(start, &self.fields).unwrap_or_default();
        self.pairing.commands = self
            .sources
            .iter()
            .enumerate()
            .filter_map(|(i, s)| match *s {
                Source::Command {
                    field,
                    trim: Trim::PerFrame(t),
                    ..
                } => Some((i, field, t)),
                _ => None,
            })
            .collect();
    }

    fn frame(&mut self, channel: FrameChannel, frame: &Frame<'_>) {
        let value = |field: usize| frame.values.get(field).copied().unwrap_or(f64::NAN);
        for (i, source) in self.sources.iter().enumerate() {
            if source.channel() != channel {
                continue;
            }
            let trim = match source {
                Source::Field { .. } => 0.0,
                Source::Command {
                    trim: Trim::Constant(c),
                    ..
                } => *c,
                Source::Command { .. } => continue,
            };
            let field = match *source {
                Source::Field { field, .. } | Source::Command { field, .. } => field,
            };
            (self.emit)(
                &mut self.acc,
                i,
                frame.t_s,
                source.value(value(field), trim),
            );
        }
        let p = &mut self.pairing;
        if p.commands.is_empty() || p.lost {
            return;
        }
        match channel {
            FrameChannel::Actuators => {
                p.sent.push_back(frame.t_s);
                p.sent
                    .extend(p.commands.iter().map(|&(_, field, _)| value(field)));
            }
            FrameChannel::Controller => {
                p.trims
                    .extend(p.commands.iter().map(|&(_, _, trim)| value(trim)));
            }
            _ => return,
        }
        let n = p.commands.len();
        while p.sent.len() > n && p.trims.len() >= n {
            let t = p.sent.pop_front().unwrap_or(f64::NAN);
            for &(i, _, _) in &p.commands {
                let v = p.sent.pop_front().unwrap_or(f64::NAN);
                let trim = p.trims.pop_front().unwrap_or(f64::NAN);
                (self.emit)(&mut self.acc, i, t, self.sources[i].value(v, trim));
            }
        }
        if p.sent.len() > MAX_LEAD_FRAMES * (n + 1) || p.trims.len() > MAX_LEAD_FRAMES * n {
            p.lost = true;
            p.sent = VecDeque::new();
            p.trims = VecDeque::new();
        }
    }

    fn wants(&self, channel: FrameChannel, field: &str) -> bool {
        let names = match channel {
            FrameChannel::Actuators => &self.fields.actuators,
            FrameChannel::Controller => &self.fields.controller,
            FrameChannel::Prediction => &self.fields.prediction,
            _ => return false,
        };
        let Some(index) = names.iter().position(|n| n == field) else {
            return false;
        };
        self.sources.iter().any(|s| match *s {
            Source::Field {
                channel: c, field, ..
            } => c == channel && field == index,
            Source::Command { field, trim, .. } => match channel {
                FrameChannel::Actuators => field == index,
                FrameChannel::Controller => trim == Trim::PerFrame(index),
                _ => false,
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The module doc's memory bound counts 676 pixel columns per panel:
    /// 800 px per panel less 2 × 14 px margin and the 96 px y label area.
    #[test]
    fn a_panel_plots_into_676_pixel_columns() {
        for panels in [1, 2, 7, 16] {
            assert_eq!(plot_columns(panels).unwrap(), 676, "{panels} panels");
        }
    }
}
