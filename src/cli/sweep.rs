//! `heli sweep plan|run|report`: a scenario flown over a grid and a Monte
//! Carlo of its fields and of the plant (the file format, the case list
//! and the results directory: [`crate::sweep`]).
//!
//! - `heli sweep plan FILE [--json]` lists the cases (each case's scenario
//!   read and checked). `--json`: `{"name", "sweep_id", "cases", "axes":
//!   [{"path", "kind", "unit"}], "list": [{"case", "values": {PATH: VALUE}}]}`.
//! - `heli sweep run FILE --out DIR [--shard I/N] [--jobs N] [--keep-logs
//!   none|failed|all] [--refly STOP,...] [--log-compression C]
//!   [--log-encoding json|cdr]` flies the shard's cases not yet in DIR
//!   (its logs written as `heli run`'s), and first, with `--refly`, drops
//!   the lines of the shard's own file whose `stop` is one of those named,
//!   so that those cases fly again. It exits 0
//!   when every case of the shard has its line (failing cases included: the
//!   report judges them), 130 when interrupted, 2 for a bad sweep file or
//!   shard, 3 when the results cannot be written. `--json`: `{"sweep_id",
//!   "shard", "shard_cases", "skipped", "flown", "failed", "interrupted",
//!   "removed_logs", "refly_cases", "wall_s", "results"}` (`removed_logs`:
//!   the logs of cases with no line deleted first, cut flights' and the
//!   re-flown cases' old ones; `refly_cases`: the lines `--refly`
//!   dropped; `shard_cases` and `skipped`, the
//!   shard's cases and those already done, are whole even when Ctrl-C
//!   came while they were read).
//! - `heli sweep report DIR... [--out DIR]` merges the shards into
//!   `sweep.md`, `sweep.json` and figures (in the first DIR by default);
//!   it exits 1 when a case fails the criteria or is missing, 3 when it
//!   cannot write the report.

use super::exit::Exit;
use super::run::{host_fault_from_env, LogFormatArgs};
use super::{CliResult, Failure};
use crate::run::{interrupt, FlightOptions};
use crate::shown::escaped;
use crate::sweep::exec::{run_shard, ExecOptions, KeepLogs};
use crate::sweep::plan::Shard;
use crate::sweep::record::PlanRecord;
use crate::sweep::report::{merge, ranges, write_report};
use crate::sweep::{Plan, SweepError, SweepFile};
use anyhow::anyhow;
use serde_json::json;
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    what: What,
}

#[derive(Debug, clap::Subcommand)]
enum What {
    /// List the cases of a sweep file.
    Plan(PlanArgs),
    /// Fly one shard of a sweep (the cases not yet in --out).
    Run(RunArgs),
    /// Merge shards' results into sweep.md, sweep.json and figures.
    Report(ReportArgs),
}

#[derive(Debug, clap::Args)]
struct PlanArgs {
    /// The sweep file (heli-sweep/1 TOML).
    file: PathBuf,
    /// Print the case list as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, clap::Args)]
struct RunArgs {
    /// The sweep file (heli-sweep/1 TOML).
    file: PathBuf,
    /// The results directory (created if missing; shared by all shards).
    #[arg(long)]
    out: PathBuf,
    /// This shard, I/N with 0 <= I < N: the cases i with i % N == I.
    #[arg(long, default_value = "0/1")]
    shard: String,
    /// Cases flown at once, one plant each [default: number of cores].
    #[arg(long)]
    jobs: Option<usize>,
    /// Which runs' MCAP logs to keep in DIR/logs.
    #[arg(long, value_enum, default_value = "failed")]
    keep_logs: KeepLogs,
    /// Fly again the shard's cases recorded with these stops, e.g.
    /// host_exited,timeout,not_run (a comma-separated list; any stop a
    /// line can carry: completed, diverged, limit_cycle, host_exited,
    /// timeout, error, interrupted, not_run).
    #[arg(long, value_delimiter = ',', value_name = "STOP,...")]
    refly: Vec<String>,
    #[command(flatten)]
    log: LogFormatArgs,
    /// Print the shard's summary as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Debug, clap::Args)]
struct ReportArgs {
    /// Results directories of one sweep (one per shard, or one shared).
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    /// Where sweep.md, sweep.json and the figures go [default: the first DIR].
    #[arg(long)]
    out: Option<PathBuf>,
}

pub fn run(args: Args) -> CliResult {
    match args.what {
        What::Plan(a) => plan(a),
        What::Run(a) => run_cmd(a),
        What::Report(a) => report(a),
    }
}

fn sweep_failure(e: SweepError) -> Failure {
    if e.is_input() {
        Failure::input(e)
    } else {
        Failure::runtime(e)
    }
}

/// Reads the sweep file and its base scenario, checking every axis.
pub fn load_plan(file: &Path) -> Result<Plan, Failure> {
    let sweep = SweepFile::load(file).map_err(sweep_failure)?;
    Plan::new(sweep).map_err(sweep_failure)
}

fn plan(args: PlanArgs) -> CliResult {
    let plan = load_plan(&args.file)?;
    // Every case's scenario is read first, so that a bad draw is found
    // before anything is printed; the list is then printed as it is drawn
    // again, never held whole.
    for i in 0..plan.total() {
        let case = plan.case(i).map_err(sweep_failure)?;
        plan.materialize(&case).map_err(sweep_failure)?;
    }
    let record = plan.record();
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    let written = if args.json {
        print_plan_json(&plan, &record, &mut out)
    } else {
        print_plan_text(&plan, &record, &mut out)
    };
    written
        .and_then(|()| out.flush())
        .map_err(|e| Failure::runtime(anyhow!("writing the case list: {e}")))?;
    Ok(Exit::Success)
}

/// `{"name", "sweep_id", "cases", "axes", "list": [{"case", "values"}]}`,
/// one case per line.
fn print_plan_json(plan: &Plan, record: &PlanRecord, out: &mut impl Write) -> std::io::Result<()> {
    let head = json!({"name": record.name, "sweep_id": record.sweep_id, "cases": record.cases,
                      "axes": record.axes});
    let head = serde_json::to_string(&head).expect("JSON serializes");
    // The head object without its closing brace, then the list.
    write!(out, "{},\"list\":[", &head[..head.len() - 1])?;
    for i in 0..plan.total() {
        let case = plan.case(i).expect("drawn above");
        let item = json!({"case": i, "values": plan.values_json(&case)});
        let sep = if i == 0 { "" } else { "," };
        write!(out, "{sep}\n{item}")?;
    }
    writeln!(out, "\n]}}")
}

fn print_plan_text(plan: &Plan, record: &PlanRecord, out: &mut impl Write) -> std::io::Result<()> {
    writeln!(
        out,
        "sweep {} ({}): {} cases of scenario {}",
        record.name,
        record.sweep_id,
        record.cases,
        escaped(&plan.file.scenario.display().to_string())
    )?;
    for i in 0..plan.total() {
        let case = plan.case(i).expect("drawn above");
        let text: Vec<String> = plan
            .values_json(&case)
            .iter()
            .map(|(k, v)| format!("{k} = {v}"))
            .collect();
        writeln!(out, "{i:>7}  {}", text.join(", "))?;
    }
    Ok(())
}

fn run_cmd(args: RunArgs) -> CliResult {
    interrupt::install();
    let shard = Shard::parse(&args.shard).map_err(sweep_failure)?;
    if args.jobs == Some(0) {
        return Err(Failure::input(anyhow!("--jobs must be at least 1")));
    }
    let plan = load_plan(&args.file)?;
    let jobs = args
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let opts = ExecOptions {
        out: args.out.clone(),
        shard,
        jobs,
        keep_logs: args.keep_logs,
        flight: FlightOptions {
            fault: host_fault_from_env()?,
            log_format: args.log.log_format(),
            ..FlightOptions::default()
        },
        progress: true,
        refly: args.refly,
    };
    let o = run_shard(&plan, &opts).map_err(sweep_failure)?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&json!({
                "sweep_id": plan.sweep_id, "shard": shard.to_string(), "shard_cases": o.shard_cases,
                "skipped": o.skipped, "flown": o.flown, "failed": o.failed,
                "interrupted": o.interrupted, "removed_logs": o.removed_logs,
                "refly_cases": o.refly_cases, "wall_s": o.wall_s,
                "results": args.out.join(shard.file_name()),
            }))
            .expect("JSON serializes")
        );
    } else {
        let again = match o.refly_cases {
            0 => String::new(),
            n => format!(", {n} of them again"),
        };
        println!(
            "sweep {} shard {shard}: {} cases, {} already done, {} flown ({} failing the criteria{again}) in {:.1} s -> {}",
            plan.file.name,
            o.shard_cases,
            o.skipped,
            o.flown,
            o.failed,
            o.wall_s,
            escaped(&args.out.join(shard.file_name()).display().to_string())
        );
    }
    if o.interrupted {
        eprintln!("heli: interrupted; run the same shard again to fly the cases left");
        return Ok(Exit::Interrupted);
    }
    Ok(Exit::Success)
}

fn report(args: ReportArgs) -> CliResult {
    let merged = merge(&args.dirs).map_err(sweep_failure)?;
    let out = args.out.unwrap_or_else(|| args.dirs[0].clone());
    let files = write_report(&merged, &out).map_err(sweep_failure)?;
    let failed = merged.failed.len();
    println!(
        "sweep {}: {} cases, {} ran, {} passed, {failed} failed, {} missing -> {}",
        merged.plan.name,
        merged.plan.cases,
        merged.ran(),
        merged.passed(),
        merged.missing.len(),
        escaped(&files.markdown.display().to_string())
    );
    if !merged.missing.is_empty() {
        println!("missing cases: {}", ranges(&merged.missing));
    }
    Ok(if failed > 0 || !merged.missing.is_empty() {
        Exit::CheckFailed
    } else {
        Exit::Success
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Args as _;

    /// `--refly`'s help lists the stops by hand; it must name each one
    /// `heli sweep run` accepts.
    #[test]
    fn the_refly_help_names_every_stop_a_line_can_carry() {
        let cmd = RunArgs::augment_args(clap::Command::new("run"));
        let refly = cmd
            .get_arguments()
            .find(|a| a.get_id() == "refly")
            .expect("--refly is an argument");
        let help = refly.get_help().expect("--refly has help").to_string();
        for stop in crate::sweep::criteria::recorded_stops() {
            assert!(
                help.contains(stop),
                "--refly's help does not name {stop:?}: {help}"
            );
        }
    }
}
