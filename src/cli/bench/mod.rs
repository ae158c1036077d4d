//! `heli bench`: timing benchmarks, one subcommand each (timing goals are
//! met here, never in timed tests).
//!
//! - `bench design`: the paper's DE run, one r_c evaluation, scipy's DE.
//! - `bench link`: lockstep frames/s through the JSBSim host vs. the bare
//!   JSBSim step rate the host measures itself.

mod design;
mod link;

use super::CliResult;

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    what: What,
}

#[derive(Debug, clap::Subcommand)]
enum What {
    /// The paper's DE run (1 thread, all threads), one r_c evaluation, and scipy's DE.
    Design(design::Args),
    /// Lockstep frames/s through the JSBSim host vs. the bare JSBSim step rate.
    Link(link::Args),
}

pub fn run(args: Args) -> CliResult {
    match args.what {
        What::Design(a) => design::run(a),
        What::Link(a) => link::run(a),
    }
}
