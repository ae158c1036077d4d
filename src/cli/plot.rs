//! `heli plot`: time histories of u, w, q, θ, a1 and the two commands from
//! one or more run logs, overlaid — the paper's Figures 3–5 in one picture.
//!
//! Each run gets one colour; the plant (JSBSim or the linear plant) is the
//! solid line, the linear prediction logged beside it the dashed one. The
//! states are the error states `x − x_trim` in the design model's units (the
//! paper plots deviations from the operating point); the commands are the
//! feedback part `−K x_err`.
//!
//! `--layout paper` draws the paper's layout instead, one panel per run in
//! the order (a) DEFC, (b) LQR1, (c) LQR2, the states overlaid
//! ([`crate::plot::runs`]). `--time START:END` (either end may be left out)
//! sets the time axis, which otherwise ends where the data has settled;
//! `--states u,q,delta_lon` picks the panels; `--degrees` shows angles in
//! degrees. Lines are clipped to their panels; logged gusts, doublets and
//! speed transitions are marked.
//!
//! The logs are streamed, not loaded ([`crate::plot::stream`]: memory
//! bounded by the picture, a long line drawn as its min/max envelope per
//! pixel column).

use super::exit::Exit;
use super::{CliResult, Failure};
use crate::plot::runs::{panel_keys, run_label, Layout, PlotOptions};
use crate::plot::{render, stream, ImageFormat};
use anyhow::Context;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Run logs (MCAP) to overlay.
    #[arg(required = true)]
    pub logs: Vec<PathBuf>,
    /// Output picture; the extension picks the format (.png or .svg).
    #[arg(long)]
    pub out: PathBuf,
    /// Figure title (default: the runs' names).
    #[arg(long)]
    pub title: Option<String>,
    /// Time axis START:END in seconds, either end optional (`:2`, `5:`)
    /// [default: from 0 to where the data has settled].
    #[arg(long, value_parser = parse_time)]
    pub time: Option<TimeRange>,
    /// Panels to draw, comma-separated: u, w, q, theta, a1, delta_coll,
    /// delta_lon [default: all; the five states with --layout paper].
    #[arg(long, value_delimiter = ',')]
    pub states: Option<Vec<String>>,
    /// Angles and angular rates in degrees.
    #[arg(long)]
    pub degrees: bool,
    /// grid: one panel per signal, runs overlaid; paper: one panel per
    /// controller ((a) DEFC, (b) LQR1, (c) LQR2), states overlaid.
    #[arg(long, value_enum, default_value = "grid")]
    pub layout: LayoutArg,
}

/// `--layout`.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum LayoutArg {
    Grid,
    Paper,
}

/// `--time START:END`.
#[derive(Debug, Clone, Copy)]
pub struct TimeRange(Option<f64>, Option<f64>);

fn parse_time(text: &str) -> Result<TimeRange, String> {
    let (a, b) = text
        .split_once(':')
        .ok_or_else(|| format!("{text:?} is not START:END (seconds, e.g. 0:2, :2 or 5:)"))?;
    let end = |s: &str| -> Result<Option<f64>, String> {
        let s = s.trim();
        if s.is_empty() {
            return Ok(None);
        }
        match s.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(Some(v)),
            _ => Err(format!(
                "{s:?} in --time {text:?} is not a finite number of seconds"
            )),
        }
    };
    let (lo, hi) = (end(a)?, end(b)?);
    if let (Some(lo), Some(hi)) = (lo, hi) {
        if lo >= hi {
            return Err(format!("--time {text:?}: the start must be before the end"));
        }
    }
    Ok(TimeRange(lo, hi))
}

pub fn run(args: Args) -> CliResult {
    ImageFormat::from_path(&args.out).map_err(Failure::input)?;
    let keys = panel_keys();
    if let Some(bad) = args
        .states
        .iter()
        .flatten()
        .find(|k| !keys.contains(&k.as_str()))
    {
        return Err(Failure::input(anyhow::anyhow!(
            "--states: no panel {bad:?}; the panels are {}",
            keys.join(", ")
        )));
    }
    let options = PlotOptions {
        keys: args.states.clone(),
        degrees: args.degrees,
        time_s: args.time.map(|TimeRange(lo, hi)| (lo, hi)),
        layout: match args.layout {
            LayoutArg::Grid => Layout::Grid,
            LayoutArg::Paper => Layout::Paper,
        },
    };
    let mut logs = Vec::with_capacity(args.logs.len());
    for path in &args.logs {
        let log = stream::survey(path, &options)
            .with_context(|| format!("reading {}", path.display()))
            .map_err(Failure::Input)?;
        if log.info.truncated {
            eprintln!(
                "heli: warning: {} is cut short ({}); plotting what it holds",
                path.display(),
                log.info.truncation.as_deref().unwrap_or("no footer")
            );
        }
        logs.push(log);
    }
    let title = args.title.clone().unwrap_or_else(|| {
        let names: Vec<String> = logs.iter().map(|l| run_label(&l.info)).collect();
        format!(
            "{} — plant solid, linear prediction dashed",
            names.join(", ")
        )
    });
    let figure = stream::figure(&title, &logs, &options)
        .context("reading the logs again to draw them")
        .map_err(Failure::Input)?;
    if figure.time_s.is_none() && args.time.is_some() {
        return Err(Failure::input(anyhow::anyhow!(
            "--time leaves no time axis: the logs' data lies outside it"
        )));
    }
    render(&figure, &args.out)
        .with_context(|| format!("writing {}", args.out.display()))
        .map_err(Failure::Runtime)?;
    println!("wrote {}", args.out.display());
    Ok(Exit::Success)
}
