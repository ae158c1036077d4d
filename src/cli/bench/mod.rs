//! `heli bench`: timing benchmarks, one subcommand each (timing goals are
//! met here, never in timed tests).
//!
//! - `bench design`: the paper's DE run, one r_c evaluation, scipy's DE;
//!   `--robust`: the robust preset's DE and its scipy twin.
//! - `bench link`: lockstep frames/s through the JSBSim host vs. the bare
//!   JSBSim step rate the host measures itself.
//! - `bench run`: closed-loop frames/s of a scenario with the MCAP log on
//!   and off, and the logging overhead.
//! - `bench sweep`: sweep runs/s beside the bare JSBSim step limit.
//! - `bench replay`: wall time, CPU time and peak memory of `heli replay`
//!   on an hour's linear log.
//! - `bench validate`: the wall time of `heli validate` on the default grid.

mod cpu;
mod design;
mod link;
mod replay;
mod robust_problem;
mod run;
mod sweep;
mod validate;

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
    /// Sweep runs/s (4 s JSBSim runs, realistic at 100 Hz) beside the bare JSBSim step limit.
    Sweep(sweep::Args),
    /// Wall time, CPU time and max RSS of `heli replay` on a 3.6 M-frame linear log.
    Replay(replay::Args),
    /// Wall time of `heli validate` on the default grid (goal 60 s).
    Validate(validate::Args),
}

pub fn run(args: Args) -> CliResult {
    match args.what {
        What::Design(a) => design::run(a),
        What::Link(a) => link::run(a),
        What::Replay(a) => replay::run(a),
        What::Run(a) => run::run(a),
        What::Sweep(a) => sweep::run(a),
        What::Validate(a) => validate::run(a),
    }
}

/// The load averages over 1, 5 and 15 minutes (`/proc/loadavg`).
fn load_average() -> Option<[f64; 3]> {
    let text = std::fs::read_to_string("/proc/loadavg").ok()?;
    let v: Vec<f64> = text
        .split_whitespace()
        .take(3)
        .filter_map(|s| s.parse().ok())
        .collect();
    (v.len() == 3).then(|| [v[0], v[1], v[2]])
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

/// A distribution-free 95 % confidence interval for the median of
/// `values`: the order statistics `x(j)` and `x(n + 1 − j)`, with `j` the
/// largest rank for which a Binomial(n, ½) variable falls below `j` with
/// probability at most 2.5 % (the sign-test interval). None for fewer than
/// 6 values, which are too few for any such interval.
fn median_ci95(values: &[f64]) -> Option<(f64, f64)> {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    // P(B <= k) accumulated in logs: 0.5^n underflows past n = 1074.
    let ln_half_n = n as f64 * 0.5f64.ln();
    let mut ln_choose = 0.0; // ln C(n, k)
    let mut below = 0.0; // P(B <= k - 1)
    let mut j = 0;
    for k in 0..n {
        let p_k = (ln_choose + ln_half_n).exp();
        if below + p_k > 0.025 {
            break;
        }
        below += p_k;
        j = k + 1;
        ln_choose += ((n - k) as f64).ln() - ((k + 1) as f64).ln();
    }
    (j >= 1).then(|| (v[j - 1], v[n - j]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_ci_ranks_match_the_sign_test_table() {
        // Ranks of the 95 % interval for the median (at least 95 %
        // coverage, two-sided): n = 6 → (1, 6), 10 → (2, 9), 20 → (6, 15),
        // 40 → (14, 27), whose tails P(B <= j − 1) are 1/64, 11/1024,
        // 0.02069 and 0.01924 (summed with Python's `math.comb`; the
        // interval is the sign-test one of Conover's Practical
        // Nonparametric Statistics).
        for (n, lo, hi) in [(6, 1, 6), (10, 2, 9), (20, 6, 15), (40, 14, 27)] {
            // Ranks as values, shuffled so that the sort matters.
            let values: Vec<f64> = (1..=n).rev().map(f64::from).collect();
            assert_eq!(
                median_ci95(&values),
                Some((f64::from(lo), f64::from(hi))),
                "n = {n}"
            );
        }
        assert_eq!(median_ci95(&[1.0, 2.0, 3.0, 4.0, 5.0]), None);
        assert_eq!(median_ci95(&[]), None);
        // Large n: no underflow, and the interval narrows around the middle.
        let values: Vec<f64> = (0..2000).map(f64::from).collect();
        let (lo, hi) = median_ci95(&values).unwrap();
        assert!(
            lo > 900.0 && hi < 1100.0 && lo < 999.5 && hi > 999.5,
            "{lo} {hi}"
        );
    }
}
