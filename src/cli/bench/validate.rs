//! `heli bench validate [--scenario FILE] [--jobs N] [--json]`: the wall
//! time of `heli validate` on the default grid (7 speeds + 13 mph × 4
//! scales × 3 rates, plus margins) for the shipped `jsbsim-lqr1-10mph`
//! scenario (or `--scenario`), against the goal of 60 s on 2 cores.

use crate::cli::exit::Exit;
use crate::cli::validate::run_validation;
use crate::cli::{CliResult, Failure};
use crate::pyenv::project_root;
use crate::sim::scenario::Scenario;
use crate::validate::Grid;
use serde_json::json;
use std::path::PathBuf;
use std::time::Instant;

/// The goal for the default grid (the validation issue's), s.
pub const GOAL_S: f64 = 60.0;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The template scenario [default: scripts/scenarios/jsbsim-lqr1-10mph.toml].
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Speed-rate pairs flown at once [default: cores].
    #[arg(long)]
    jobs: Option<usize>,
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> CliResult {
    let path = match args.scenario {
        Some(p) => p,
        None => project_root().join("scripts/scenarios/jsbsim-lqr1-10mph.toml"),
    };
    let template = Scenario::load(&path).map_err(Failure::input)?;
    let grid = Grid::default();
    let started = Instant::now();
    let v = run_validation(
        &template,
        &crate::validate::PlantChoice {
            profile: None,
            sensor_noise: false,
        },
        &grid,
        0.05,
        args.jobs,
    )?;
    let wall_s = started.elapsed().as_secs_f64();
    let cases = v.cases.len();
    let margins = v.margins.len();
    if args.json {
        println!(
            "{}",
            json!({"scenario": path, "cases": cases, "margins": margins, "wall_s": wall_s,
                   "goal_s": GOAL_S, "met": wall_s <= GOAL_S, "verdict": v.verdict()})
        );
    } else {
        println!(
            "bench validate: {cases} cases and {margins} margins of {} in {wall_s:.1} s (goal {GOAL_S} s: {})",
            template.name,
            if wall_s <= GOAL_S { "met" } else { "not met" }
        );
        println!("  {}", v.verdict());
    }
    Ok(Exit::Success)
}
