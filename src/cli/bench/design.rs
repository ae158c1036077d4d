//! `heli bench design`: the paper's full DE run (20,100 evaluations) on one
//! thread and on all threads, one r_c evaluation, and scipy's
//! `differential_evolution` on the same problem, measured in the same run.
//! `--robust` times the robust preset instead (`heli design --robust`:
//! DE-robust over the three realistic servo models in discrete time, with
//! its integral action, gain bound and noise bound) on one thread and on
//! all threads, and its scipy twin (`scripts/bench/scipy_robust_de.py`,
//! `workers` = the thread count) on the same design points, read from the
//! problem file heli writes ([`super::robust_problem`]); the script's doc
//! says what differs (random streams, scipy's serial constraint, no early
//! rejection).

use super::robust_problem;
use crate::cli::args::default_model_path;
use crate::cli::exit::Exit;
use crate::cli::{CliResult, Failure};
use crate::control;
use crate::design::{
    de_design, design_points, paper, preset, robust_de_design, DeDesign, DeOutcome, DesignError,
};
use crate::model::LinearModel;
use crate::pyenv;
use anyhow::Context;
use serde_json::json;
use std::process::Command;
use std::time::Instant;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Repetitions of each Rust DE run (the minimum and median are reported).
    #[arg(long, default_value_t = 5)]
    pub repeat: usize,
    /// Skip the scipy run (no Python needed).
    #[arg(long)]
    pub no_scipy: bool,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Time the robust preset's design (`heli design --robust`) instead.
    #[arg(long)]
    pub robust: bool,
}

/// Minimum and median of a set of timings.
fn min_median(t: Vec<f64>) -> (f64, f64) {
    let min = t.iter().copied().fold(f64::INFINITY, f64::min);
    (min, super::median(&t))
}

/// Times `design` on a pool of `threads`, `repeat` times: (min s, median
/// s, its robustness, its evaluations).
fn time_de(
    design: &(dyn Fn() -> Result<DeOutcome, DesignError> + Sync),
    threads: usize,
    repeat: usize,
) -> Result<(f64, f64, f64, usize), Failure> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(Failure::runtime)?;
    let mut times = Vec::with_capacity(repeat);
    let mut rc = 0.0;
    let mut evaluations = 0;
    for _ in 0..repeat.max(1) {
        let start = Instant::now();
        let out = pool.install(design).map_err(Failure::runtime)?;
        times.push(start.elapsed().as_secs_f64());
        rc = out.report.rc;
        evaluations = out.report.evaluations.unwrap_or(0);
    }
    let (min, median) = min_median(times);
    Ok((min, median, rc, evaluations))
}

/// Mean time of one r_c evaluation of the paper's DEFC closed loop (5×5,
/// E = H = I), with one workspace reused across evaluations as the DE does.
fn time_rc(model: &LinearModel) -> Result<(f64, f64), Failure> {
    let acl = &model.a - &model.b * paper::table_iii(&paper::DEFC_K);
    let n = acl.nrows();
    let eye = nalgebra::DMatrix::identity(n, n);
    let mut workspace = control::HinfWorkspace::new();
    let mut rc = 0.0;
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let reps = 20_000;
        let start = Instant::now();
        for _ in 0..reps {
            rc = workspace
                .stability_radius(std::hint::black_box(&acl), &eye, &eye)
                .map_err(Failure::runtime)?;
        }
        best = best.min(start.elapsed().as_secs_f64() / reps as f64);
    }
    Ok((best, rc))
}

/// Runs `scripts/<script>` in the project's venv with `args`, reading the
/// one JSON object it prints.
fn run_scipy(script: &str, args: &[&std::ffi::OsStr]) -> Result<serde_json::Value, Failure> {
    let env = pyenv::ensure().map_err(Failure::runtime)?;
    let script = env.script(script);
    let out = Command::new(env.python())
        .arg(&script)
        .args(args)
        .output()
        .with_context(|| format!("running {}", script.display()))
        .map_err(Failure::Runtime)?;
    if !out.status.success() {
        return Err(Failure::runtime(anyhow::anyhow!(
            "{} failed ({}): {}",
            script.display(),
            out.status,
            String::from_utf8_lossy(&out.stderr)
        )));
    }
    serde_json::from_slice(&out.stdout)
        .context("reading the scipy benchmark's JSON")
        .map_err(Failure::Runtime)
}

/// The robust preset's scipy twin (`scripts/bench/scipy_robust_de.py`) on
/// the problem file of `points` ([`robust_problem`]), with `workers`
/// processes.
fn run_scipy_robust(
    points: &[crate::design::point::DesignPoint],
    settings: &DeDesign,
    workers: usize,
) -> Result<serde_json::Value, Failure> {
    let file = robust_problem::problem_file(points, settings).map_err(Failure::runtime)?;
    let path =
        std::env::temp_dir().join(format!("heli-robust-problem-{}.json", std::process::id()));
    std::fs::write(&path, file.to_string())
        .with_context(|| format!("writing {}", path.display()))
        .map_err(Failure::Runtime)?;
    let workers = workers.to_string();
    let result = run_scipy(
        "bench/scipy_robust_de.py",
        &[
            "--problem".as_ref(),
            path.as_os_str(),
            "--workers".as_ref(),
            workers.as_ref(),
        ],
    );
    // The file is ours (named by our pid); a failed removal leaves a few
    // kB in the temp directory and changes no result.
    let _ = std::fs::remove_file(&path);
    result
}

/// The goal of the robust preset's design time on 2 threads (s).
const ROBUST_GOAL_S: f64 = 0.5;

/// `--robust`: the preset's design, timed.
fn run_robust(args: &Args, threads: usize) -> CliResult {
    let integral = preset::integral();
    let (files, models): (Vec<_>, Vec<_>) = preset::design_models(&pyenv::project_root())
        .map_err(Failure::input)?
        .into_iter()
        .unzip();
    let settings = preset::settings();
    let design = || robust_de_design(&models, preset::timing(), &settings, preset::NAME, &mut ());
    let (one_min, one_med, rd, evals) = time_de(&design, 1, args.repeat)?;
    let (all_min, all_med, _, _) = time_de(&design, threads, args.repeat)?;
    let scipy = if args.no_scipy {
        None
    } else {
        let points = design_points(&models, preset::timing()).map_err(Failure::runtime)?;
        Some(run_scipy_robust(&points, &settings, threads)?)
    };
    let scipy_s = scipy.as_ref().and_then(|v| v["seconds"].as_f64());
    let ratio_all = scipy_s.map(|s| s / all_min);
    if args.json {
        println!(
            "{}",
            json!({
                "problem": "robust",
                "models": files,
                "evaluations": evals,
                "rd": rd,
                "de_1_thread_s": {"min": one_min, "median": one_med},
                "de_all_threads_s": {"min": all_min, "median": all_med, "threads": threads},
                "integral": integral.label(),
                "max_noise_rate_radps": settings.max_noise_rate_radps,
                "goal_s": ROBUST_GOAL_S,
                "scipy": scipy,
                "speedup_vs_scipy_all_threads": ratio_all,
            })
        );
    } else {
        println!(
            "robust preset (DE-robust, integral {}, noise bound {} rad/s, {evals} evaluations, seed 1, smallest r_d {rd:.6}), {} repetitions:",
            integral.label(),
            settings.max_noise_rate_radps,
            args.repeat
        );
        println!("  1 thread        min {one_min:>8.4} s   median {one_med:>8.4} s");
        println!("  {threads} threads       min {all_min:>8.4} s   median {all_med:>8.4} s   (goal {ROBUST_GOAL_S} s on 2 threads)");
        match &scipy {
            Some(s) => {
                println!(
                    "scipy differential_evolution (same points, region, noise bound, Np/F/CR/generations, deferred, workers {threads}, no polish): {:.3} s, {} evaluations ({} objective calls), smallest r_d {}",
                    s["seconds"].as_f64().unwrap_or(f64::NAN),
                    s["evaluations"],
                    s["objective_calls"],
                    s["rd"].as_f64().map_or("none (infeasible)".into(), |r| format!("{r:.6}"))
                );
                println!(
                    "speed-up: {:.0}x on {threads} threads",
                    ratio_all.unwrap_or(f64::NAN)
                );
            }
            None => println!("scipy: skipped (--no-scipy)"),
        }
    }
    Ok(Exit::Success)
}

pub fn run(args: Args) -> CliResult {
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    if args.robust {
        return run_robust(&args, threads);
    }
    let path = default_model_path();
    let model = LinearModel::load(&path).map_err(Failure::input)?;
    let settings = DeDesign::default();
    let design = || de_design(&model, &settings, &mut ());
    let (one_min, one_med, rc, evals) = time_de(&design, 1, args.repeat)?;
    let (all_min, all_med, _, _) = time_de(&design, threads, args.repeat)?;
    let (rc_s, _) = time_rc(&model)?;
    let scipy = if args.no_scipy {
        None
    } else {
        Some(run_scipy(
            "bench/scipy_de.py",
            &["--model".as_ref(), path.as_os_str()],
        )?)
    };
    let scipy_s = scipy.as_ref().and_then(|v| v["seconds"].as_f64());
    let ratio_one = scipy_s.map(|s| s / one_min);
    let ratio_all = scipy_s.map(|s| s / all_min);
    if args.json {
        println!(
            "{}",
            json!({
                "evaluations": evals,
                "rc": rc,
                "de_1_thread_s": {"min": one_min, "median": one_med},
                "de_all_threads_s": {"min": all_min, "median": all_med, "threads": threads},
                "rc_eval_us": rc_s * 1e6,
                "scipy": scipy,
                "speedup_vs_scipy_1_thread": ratio_one,
                "speedup_vs_scipy_all_threads": ratio_all,
            })
        );
    } else {
        println!(
            "paper DE run ({evals} evaluations, seed 1, best r_c {rc:.6}), {} repetitions:",
            args.repeat
        );
        println!(
            "  1 thread        min {:>8.4} s   median {:>8.4} s",
            one_min, one_med
        );
        println!(
            "  {threads} threads       min {:>8.4} s   median {:>8.4} s",
            all_min, all_med
        );
        println!("one r_c evaluation (5x5, E = H = I): {:.2} us", rc_s * 1e6);
        if let Some(s) = &scipy {
            println!(
                "scipy differential_evolution (same Np/F/CR/generations, deferred, no polish): {:.3} s, {} evaluations, best r_c {:.6}",
                s["seconds"].as_f64().unwrap_or(f64::NAN),
                s["evaluations"],
                s["rc"].as_f64().unwrap_or(f64::NAN)
            );
            println!(
                "speed-up: {:.0}x on 1 thread, {:.0}x on {threads} threads",
                ratio_one.unwrap_or(f64::NAN),
                ratio_all.unwrap_or(f64::NAN)
            );
        }
    }
    Ok(Exit::Success)
}
