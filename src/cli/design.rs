//! `heli design`: the paper's study on one linear model — LQR1 and LQR2 from
//! the paper's Q/R, the printed DEFC gain (on the paper's model), and a fresh
//! DE search — reported side by side.

use super::exit::Exit;
use super::args::{default_model_path, load_model, with_threads, WedgeArgs};
use super::progress::DeProgress;
use super::report::{model_json, print_reports};
use super::{CliResult, Failure};
use crate::design::gains::{rows_of, DeRecord, GainsFile, ModelRef, GAINS_FORMAT};
use crate::design::{baseline_controllers, de_design, paper, DeDesign};
use crate::optim::Strategy;
use serde_json::json;
use std::path::PathBuf;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Linear model file (default: the paper's nominal model).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// DE random seed; the result depends on it and on nothing else.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Population size.
    #[arg(long, default_value_t = paper::DE_NP)]
    pub np: usize,
    /// Generations.
    #[arg(long, default_value_t = paper::DE_GENERATIONS)]
    pub gens: usize,
    /// Mutation scaling constant F.
    #[arg(long, default_value_t = paper::DE_F)]
    pub f: f64,
    /// Crossover rate CR.
    #[arg(long, default_value_t = paper::DE_CR)]
    pub cr: f64,
    /// DE strategy.
    #[arg(long, value_enum, default_value_t = StrategyArg::Rand1bin)]
    pub strategy: StrategyArg,
    #[command(flatten)]
    pub wedge: WedgeArgs,
    /// Every gain is searched in [-bound, bound].
    #[arg(long, default_value_t = paper::DE_BOUND)]
    pub bound: f64,
    /// Worker threads for the DE population (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Write the DE gain to this gains file.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum StrategyArg {
    Rand1bin,
    Best1bin,
}

impl StrategyArg {
    pub fn strategy(self) -> Strategy {
        match self {
            StrategyArg::Rand1bin => Strategy::Rand1Bin,
            StrategyArg::Best1bin => Strategy::Best1Bin,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            StrategyArg::Rand1bin => "rand1bin",
            StrategyArg::Best1bin => "best1bin",
        }
    }
}

pub fn run(args: Args) -> CliResult {
    let path = args.model.clone().unwrap_or_else(default_model_path);
    let model = load_model(&path)?;
    let wedge = args.wedge.wedge()?;
    if !(args.bound.is_finite() && args.bound > 0.0) {
        return Err(Failure::input(anyhow::anyhow!(
            "--bound {} must be positive",
            args.bound
        )));
    }
    let settings = DeDesign {
        np: args.np,
        f: args.f,
        cr: args.cr,
        generations: args.gens,
        strategy: args.strategy.strategy(),
        bound: args.bound,
        wedge,
        seed: args.seed,
    };
    let mut reports = baseline_controllers(&model, wedge).map_err(Failure::design)?;
    let mut progress = DeProgress::new("DE", settings.generations);
    let outcome = with_threads(args.threads, || de_design(&model, &settings, &mut progress))?;
    progress.finish();
    let outcome = outcome.map_err(Failure::design)?;
    if let Some(out) = &args.out {
        let file = GainsFile {
            format: Some(GAINS_FORMAT.to_string()),
            name: "DE".to_string(),
            k: rows_of(&outcome.k),
            states: model.states.iter().map(|s| s.name.clone()).collect(),
            inputs: model.inputs.iter().map(|s| s.name.clone()).collect(),
            model: Some(ModelRef::of(&model, Some(&path))),
            rc: Some(outcome.report.rc),
            de: Some(DeRecord::of(args.strategy.name(), &settings)),
            seed: Some(settings.seed),
            evaluations: outcome.report.evaluations,
            seconds: outcome.report.seconds,
        };
        file.save(out).map_err(Failure::runtime)?;
        if !args.json {
            eprintln!("heli: wrote the DE gain to {}", out.display());
        }
    }
    reports.push(outcome.report);
    if args.json {
        let doc = json!({ "model": model_json(&model, &path), "controllers": reports });
        println!("{doc}");
    } else {
        print_reports(&model, &path, &reports);
    }
    Ok(Exit::Success)
}
