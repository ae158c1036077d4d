//! `heli bench`: timing benchmarks, one subcommand each (timing goals are
//! met here, never in timed tests).
//!
//! - `bench design`: the paper's DE run, one r_c evaluation, scipy's DE.
//! - `bench link`: lockstep frames/s through the JSBSim host vs. the bare
//!   JSBSim step rate the host measures itself.
//! - `bench run`: closed-loop frames/s of a scenario with the MCAP log on
//!   and off, and the logging overhead.

mod design;
mod link;
mod run;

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
    /// Closed-loop frames/s through the JSBSim host with logging on vs. off.
    Run(run::Args),
}

pub fn run(args: Args) -> CliResult {
    match args.what {
        What::Design(a) => design::run(a),
        What::Link(a) => link::run(a),
        What::Run(a) => run::run(a),
    }
}

/// The median of `values` (the mean of the middle two for an even count);
/// NaN when there are none.
fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}
