//! `heli plot`: time histories of u, w, q, θ, a1 and the two commands from
//! one or more run logs, overlaid — the paper's Figures 3–5 in one picture.
//!
//! Each run gets one colour; the plant (JSBSim or the linear plant) is the
//! solid line, the linear prediction logged beside it the dashed one. The
//! states are the error states `x − x_trim` in the design model's units (the
//! paper plots deviations from the operating point); the commands are the
//! feedback part `−K x_err`.

use super::exit::Exit;
use super::{CliResult, Failure};
use crate::log::read_run;
use crate::plot::runs::{paper_figure, run_label};
use crate::plot::{render, ImageFormat};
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
}

pub fn run(args: Args) -> CliResult {
    ImageFormat::from_path(&args.out).map_err(Failure::input)?;
    let mut runs = Vec::with_capacity(args.logs.len());
    for path in &args.logs {
        let run = read_run(path)
            .with_context(|| format!("reading {}", path.display()))
            .map_err(Failure::Input)?;
        if run.truncated {
            eprintln!(
                "heli: warning: {} is cut short ({}); plotting what it holds",
                path.display(),
                run.truncation.as_deref().unwrap_or("no footer")
            );
        }
        runs.push(run);
    }
    let title = args.title.clone().unwrap_or_else(|| {
        let names: Vec<String> = runs.iter().map(run_label).collect();
        format!(
            "{} — plant solid, linear prediction dashed",
            names.join(", ")
        )
    });
    let figure = paper_figure(&title, &runs);
    render(&figure, &args.out)
        .with_context(|| format!("writing {}", args.out.display()))
        .map_err(Failure::Runtime)?;
    println!("wrote {}", args.out.display());
    Ok(Exit::Success)
}
