//! `heli analyze`: any gain on any model (with the model's `E` and `H`),
//! continuously or, with `--rate-hz`, in discrete time (`design::point`).

use super::args::{load_model, WedgeArgs};
use super::exit::Exit;
use super::report::{model_json, print_reports};
use super::{CliResult, Failure};
use crate::design::gains::{parse_gain_text, GainsFile};
use crate::design::integral::{augment, integrated_state};
use crate::design::point::{DesignPoint, Timing};
use crate::design::{analyze, analyze_points, DesignError};
use anyhow::Context;
use serde_json::json;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
#[command(group(clap::ArgGroup::new("gain").required(true).args(["gains", "k"])))]
pub struct Args {
    /// Linear model file.
    #[arg(long)]
    pub model: PathBuf,
    /// A gains file (as written by `heli design --out`).
    #[arg(long)]
    pub gains: Option<PathBuf>,
    /// A gain written inline: rows separated by ';', e.g. "k11 ... k15; k21 ... k25".
    #[arg(long, allow_hyphen_values = true)]
    pub k: Option<String>,
    #[command(flatten)]
    pub wedge: WedgeArgs,
    /// Assess in discrete time at this controller rate (Hz): ZOH plant,
    /// input delay and servo states, z-plane region, r_d.
    #[arg(long)]
    pub rate_hz: Option<f64>,
    /// Input delay in frames of the discrete assessment (with --rate-hz).
    #[arg(long, default_value_t = crate::design::point::DEFAULT_DELAY_FRAMES, requires = "rate_hz")]
    pub delay_frames: usize,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: Args) -> CliResult {
    let mut model = load_model(&args.model)?;
    let wedge = args.wedge.wedge()?;
    let (name, k) = if let Some(path) = &args.gains {
        let file = GainsFile::load(path).map_err(Failure::input)?;
        // A gain with integral action is assessed on the model with its
        // integrators (gains module doc), unless the model has them.
        let has_integrators = model
            .states
            .iter()
            .any(|s| integrated_state(&s.name).is_some());
        if !has_integrators {
            model = augment(&model, &file.integral()).map_err(Failure::input)?;
        }
        // Bound by name, as `heli run` binds it (gains module doc).
        let k = file.gain_for(&model).map_err(Failure::input)?;
        (crate::shown::escaped(&file.name), k)
    } else {
        let text = args.k.as_deref().unwrap_or_default();
        let k = parse_gain_text(text)
            .context("--k")
            .map_err(Failure::Input)?;
        ("K".to_string(), k)
    };
    let report = match args.rate_hz {
        None => analyze(&model, &name, &k, wedge),
        Some(rate_hz) => DesignPoint::new(
            &model,
            Timing::Discrete {
                rate_hz,
                delay_frames: args.delay_frames,
            },
        )
        .map_err(DesignError::from)
        .and_then(|point| {
            // A gain bound by name to a servo model has a column for each
            // servo state, zero unless the file feeds them back; the
            // discrete loop feeds back only the states before them.
            let n_k = point.n_k();
            let servo_columns_zero =
                k.ncols() > n_k && k.columns(n_k, k.ncols() - n_k).iter().all(|&x| x == 0.0);
            let k = if servo_columns_zero {
                k.columns(0, n_k).into_owned()
            } else {
                k.clone()
            };
            analyze_points(&[point], &name, &k, wedge)
        }),
    }
    .map_err(Failure::design)?;
    if args.json {
        println!(
            "{}",
            json!({ "model": model_json(&model, &args.model), "controllers": [report] })
        );
    } else {
        print_reports(&model, &args.model, &[report]);
    }
    Ok(Exit::Success)
}
