//! `heli bench sweep [--runs N] [--jobs N] [--profile P] [--rate-hz R]
//! [--integration-hz I] [--json]`: sweep throughput, runs per second,
//! beside the bare JSBSim step limit measured in the same invocation, and
//! where a run's time goes.
//!
//! The sweep is a Monte Carlo of 4 s runs of the shipped `jsbsim-de-10mph`
//! scenario on the realistic profile at 100 Hz (10 JSBSim steps of 1 ms per
//! frame: 4,000 JSBSim steps per run) by default, flown by `heli sweep
//! run`'s own machinery on `--jobs` workers with no logs. The cases start
//! at the trim of a plant whose mass is drawn from 0.99, 1 and 1.01 of
//! nominal: every case flies its 4 s, a worker trims once per mass, and
//! the design is made once. The design must hold the plant it is flown
//! on, sensors included, or the cases stop early and the figure flatters:
//! - on `realistic`, the robust preset's design at one point: DE on the
//!   10 mph `-servo` linearization, in discrete time at the run's rate
//!   with the scenario format's default delay (one frame, the preset's),
//!   and with the preset's pole-speed limit (`design::preset`), so it holds
//!   the servos and the IMU-class sensor noise the profile flies with;
//! - on `ideal` (true states, no servos), the scenario's DE with its gains
//!   bounded to ±0.5.
//!
//! Two figures: `runs_per_s`, the cases over the
//! whole shard's wall time (host starts, trims and the design included),
//! and `runs_per_s_flying`, the cases over the time the workers spent
//! flying them (the steady rate of a long sweep).
//!
//! The limit: the host's bare JSBSim step rate (its `bench` request, no
//! lockstep) over a run's JSBSim steps, times the workers (one host each,
//! one core each): no sweep of such runs can go faster on this machine.
//!
//! The profile, on one more host of the same plant: its start (process,
//! Python, model load, handshake), a trim, a reset (a fresh JSBSim and the
//! inflow settled), and a run's frames in lockstep at the trim, split into
//! the JSBSim steps (at the bare rate) and the rest of a frame (socket
//! round trip, the host's Python around the steps: unpacking the request,
//! reading the state, packing the reply). The profile holds the trim
//! commands: no law is computed in it. Its frames are split once more by
//! the CPU clocks ([`super::cpu`]): the host's CPU time, this (client)
//! thread's, and the rest of the wall time, when neither ran: the hand-offs
//! (a process woken by the other's message, waiting for a core). A client
//! that spins while it waits (an idle machine) overlaps the host's clock;
//! then there is no rest to report (`idle_us_per_frame` null).
//!
//! The sweep's CPU: this process's CPU time (workers, design) and its
//! exited hosts' (the workers' hosts say goodbye and are waited for) over
//! the sweep, per run (`cpu_s_per_run`, host starts, trims and the design
//! included), beside a run's wall time per worker (`wall_s_per_run_flying`,
//! the workers' flying time per run): a run that costs less CPU than its
//! wall time per worker waits on something other than the cores' work.

use super::cpu::{children_cpu_s, process_cpu_s, thread_cpu_s};
use super::load_average;
use crate::cli::exit::Exit;
use crate::cli::{CliResult, Failure};
use crate::design::preset;
use crate::link::{BlockingSession, HostConfig, Profile, Stepping, Timeouts, TrimRequest};
use crate::pyenv::project_root;
use crate::sweep::exec::{run_shard, ExecOptions, KeepLogs};
use crate::sweep::plan::Shard;
use crate::sweep::record::read_records;
use crate::sweep::{Plan, SweepFile};
use crate::units::MPS_PER_MPH;
use anyhow::anyhow;
use serde_json::json;
use std::time::Instant;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Runs (sweep cases) timed.
    #[arg(long, default_value_t = 60)]
    pub runs: u64,
    /// Workers, one JSBSim host each [default: number of cores].
    #[arg(long)]
    pub jobs: Option<usize>,
    /// The plant profile.
    #[arg(long, value_enum, default_value_t = Profile::Realistic)]
    pub profile: Profile,
    /// Frame rate of the runs, Hz [default: the profile's: ideal 1000, realistic 100].
    #[arg(long)]
    pub rate_hz: Option<u32>,
    /// JSBSim's integration rate, Hz (an integer multiple of the frame rate).
    #[arg(long, default_value_t = Profile::DEFAULT_INTEGRATION_HZ)]
    pub integration_hz: u32,
    /// Print the figures as JSON.
    #[arg(long)]
    pub json: bool,
}

/// The base scenario benchmarked, relative to the project root.
const BENCH_SCENARIO: &str = "scripts/scenarios/jsbsim-de-10mph.toml";
/// Simulated seconds per run.
const RUN_S: f64 = 4.0;
/// The DE gains' bound on `ideal`: the scenario's ±2 design at 1000 Hz
/// chatters at lower frame rates; ±0.5 flies 4 s from the trim.
const IDEAL_DE_BOUND: f64 = 0.5;
/// The model of the design on `realistic`, relative to the project root.
const REALISTIC_MODEL: &str = "aircraft/xcell60/linear/jsbsim-realistic-10mph-servo.json";
/// Issue 13's goal, runs per second on 2 cores.
const GOAL_RUNS_PER_S: f64 = 30.0;
/// Runs timed for the profile, each from a reset.
const PROFILE_RUNS: u64 = 5;

/// The controller axes of the module doc's design for `profile`.
fn design_axes(profile: Profile, stepping: Stepping) -> String {
    match profile {
        Profile::Ideal => {
            format!("[[axis]]\npath = \"controller.bound\"\ngrid = [{IDEAL_DE_BOUND:?}]\n")
        }
        Profile::Realistic => format!(
            "[[axis]]\npath = \"controller.model\"\ngrid = [{:?}]\n\
             [[axis]]\npath = \"controller.rate_hz\"\ngrid = [{}]\n\
             [[axis]]\npath = \"controller.omega_max_radps\"\ngrid = [{:?}]\n",
            project_root().join(REALISTIC_MODEL),
            stepping.rate_hz,
            preset::OMEGA_MAX_RADPS,
        ),
    }
}

fn sweep_text(runs: u64, profile: Profile, stepping: Stepping) -> String {
    let scenario = project_root().join(BENCH_SCENARIO);
    let design = design_axes(profile, stepping);
    format!(
        "format = \"heli-sweep/1\"\nname = \"bench-sweep\"\nscenario = {scenario:?}\nseed = 1\ncases = {runs}\n\
         [[axis]]\npath = \"plant.profile\"\ngrid = [\"{}\"]\n\
         [[axis]]\npath = \"plant.integration_hz\"\ngrid = [{}]\n\
         [[axis]]\npath = \"run.rate_hz\"\ngrid = [{}]\n\
         [[axis]]\npath = \"run.duration_s\"\ngrid = [{RUN_S:?}]\n\
         {design}\
         [[axis]]\npath = \"initial.u\"\ngrid = [\"0 mph\"]\n\
         [[axis]]\npath = \"initial.w\"\ngrid = [\"0 mph\"]\n\
         [[axis]]\npath = \"plant.mass_scale\"\nrandom = \"choice\"\nvalues = [0.99, 1.0, 1.01]\n",
        profile.as_str(),
        stepping.integration_hz,
        stepping.rate_hz,
    )
}

/// Where one host's time goes (module doc, "The profile").
#[derive(Debug, Clone, Copy)]
struct HostProfile {
    start_s: f64,
    trim_s: f64,
    reset_s: f64,
    lockstep_us_per_frame: f64,
    /// The frames' CPU time, µs per frame: the host's, the client thread's.
    host_cpu_us_per_frame: Option<f64>,
    client_cpu_us_per_frame: Option<f64>,
    bare_steps_per_s: f64,
}

/// Profiles one host: `PROFILE_RUNS` runs of `frames_per_run` lockstep
/// frames at the trim, each after its reset.
fn profile_host(
    profile: Profile,
    stepping: Stepping,
    frames_per_run: u64,
) -> Result<HostProfile, Failure> {
    let mut config = HostConfig::from_project().map_err(Failure::runtime)?;
    config.set_plant(profile, stepping);
    let t = Instant::now();
    let mut s = BlockingSession::connect(&config, Timeouts::default()).map_err(Failure::link)?;
    let start_s = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let trim = s
        .trim(&TrimRequest::at(10.0 * MPS_PER_MPH))
        .map_err(Failure::link)?;
    let trim_s = t.elapsed().as_secs_f64();
    let c = trim.commands;
    let host_pid = s.host_pid();
    let host_cpu = || host_pid.and_then(process_cpu_s);
    let (mut reset_s, mut frames_s) = (0.0, 0.0);
    let (mut host_cpu_s, mut client_cpu_s) = (Some(0.0), Some(0.0));
    for _ in 0..PROFILE_RUNS {
        let t = Instant::now();
        s.reset(&[], None).map_err(Failure::link)?;
        reset_s += t.elapsed().as_secs_f64();
        let (host0, client0) = (host_cpu(), thread_cpu_s());
        let t = Instant::now();
        for k in 0..frames_per_run {
            s.step(k, &c).map_err(Failure::link)?;
        }
        frames_s += t.elapsed().as_secs_f64();
        let add = |sum: Option<f64>, a: Option<f64>, b: Option<f64>| Some(sum? + b? - a?);
        host_cpu_s = add(host_cpu_s, host0, host_cpu());
        client_cpu_s = add(client_cpu_s, client0, thread_cpu_s());
    }
    let frames = (PROFILE_RUNS * frames_per_run) as f64;
    let bare = s
        .bench(frames_per_run * u64::from(stepping.substeps()))
        .map_err(Failure::link)?;
    s.bye().map_err(Failure::link)?;
    Ok(HostProfile {
        start_s,
        trim_s,
        reset_s: reset_s / PROFILE_RUNS as f64,
        lockstep_us_per_frame: 1e6 * frames_s / frames,
        host_cpu_us_per_frame: host_cpu_s.map(|t| 1e6 * t / frames),
        client_cpu_us_per_frame: client_cpu_s.map(|t| 1e6 * t / frames),
        bare_steps_per_s: bare.steps_per_s,
    })
}

pub fn run(args: Args) -> CliResult {
    if args.runs == 0 {
        return Err(Failure::input(anyhow!("--runs must be at least 1")));
    }
    if args.jobs == Some(0) {
        return Err(Failure::input(anyhow!("--jobs must be at least 1")));
    }
    let stepping = Stepping::new(
        args.rate_hz.unwrap_or(args.profile.default_rate_hz()),
        args.integration_hz,
    )
    .map_err(Failure::input)?;
    let jobs = args
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    crate::run::interrupt::install();
    let load_before = load_average();
    let dir = std::env::temp_dir().join(format!("heli-bench-sweep-{}", std::process::id()));
    let sweep_path = dir.join("bench-sweep.toml");
    std::fs::create_dir_all(&dir).map_err(Failure::runtime)?;
    std::fs::write(&sweep_path, sweep_text(args.runs, args.profile, stepping))
        .map_err(Failure::runtime)?;
    let cpu = || Some(process_cpu_s(std::process::id())? + children_cpu_s()?);
    let cpu0 = cpu();
    let measured = measure(&sweep_path, &dir, jobs);
    let cpu1 = cpu();
    let _ = std::fs::remove_dir_all(&dir);
    let (flown, wall_s, flying_s) = measured?;
    let cpu_s_per_run = cpu0.zip(cpu1).map(|(a, b)| (b - a) / flown as f64);
    let frames_per_run = (RUN_S * f64::from(stepping.rate_hz)).round() as u64;
    let steps_per_run = frames_per_run * u64::from(stepping.substeps());
    let p = profile_host(args.profile, stepping, frames_per_run)?;
    let workers = jobs.min(args.runs as usize);
    let runs_per_s = flown as f64 / wall_s;
    let runs_per_s_flying = flown as f64 / (flying_s / workers as f64);
    let limit = p.bare_steps_per_s / steps_per_run as f64 * workers as f64;
    let jsbsim_us_per_frame = 1e6 * f64::from(stepping.substeps()) / p.bare_steps_per_s;
    let wall_s_per_run_flying = flying_s / flown as f64;
    // A client that spins while it waits runs during the host's work too:
    // then the clocks overlap and leave no hand-off time to separate (null).
    let idle_us_per_frame = p
        .host_cpu_us_per_frame
        .zip(p.client_cpu_us_per_frame)
        .map(|(h, c)| p.lockstep_us_per_frame - h - c)
        .filter(|idle| *idle >= 0.0);
    let figures = json!({
        "scenario": BENCH_SCENARIO, "profile": args.profile, "runs": flown, "jobs": workers,
        "rate_hz": stepping.rate_hz, "integration_hz": stepping.integration_hz,
        "substeps": stepping.substeps(), "run_s": RUN_S, "wall_s": wall_s,
        "runs_per_s": runs_per_s, "runs_per_s_flying": runs_per_s_flying,
        "bare_jsbsim_steps_per_s": p.bare_steps_per_s, "limit_steps_per_run": steps_per_run,
        "limit_runs_per_s": limit, "goal_runs_per_s": GOAL_RUNS_PER_S,
        "cores": std::thread::available_parallelism().map_or(1, |n| n.get()),
        "cpu_s_per_run": cpu_s_per_run, "wall_s_per_run_flying": wall_s_per_run_flying,
        "load_average_before": load_before, "load_average_after": load_average(),
        "host_profile": {
            "start_s": p.start_s, "trim_s": p.trim_s, "reset_s": p.reset_s,
            "lockstep_us_per_frame": p.lockstep_us_per_frame,
            "jsbsim_us_per_frame": jsbsim_us_per_frame,
            "rest_us_per_frame": p.lockstep_us_per_frame - jsbsim_us_per_frame,
            "host_cpu_us_per_frame": p.host_cpu_us_per_frame,
            "client_cpu_us_per_frame": p.client_cpu_us_per_frame,
            "idle_us_per_frame": idle_us_per_frame,
            "frames_per_run": frames_per_run,
            "run_s_one_host": p.reset_s + 1e-6 * p.lockstep_us_per_frame * frames_per_run as f64,
        },
    });
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&figures).expect("JSON serializes")
        );
    } else {
        println!(
            "sweep of {flown} runs of {RUN_S} s at {} Hz ({} steps of JSBSim each; {BENCH_SCENARIO}, {} profile, from the trim, mass 0.99/1/1.01) on {workers} workers:",
            stepping.rate_hz, stepping.substeps(), args.profile
        );
        println!(
            "  {runs_per_s:.2} runs/s overall ({wall_s:.2} s, host starts, trims and the design included), \
             {runs_per_s_flying:.2} runs/s flying"
        );
        println!(
            "  bare JSBSim: {:.0} steps/s per host, so at most {limit:.2} runs/s of \
             {steps_per_run} steps on {workers} hosts",
            p.bare_steps_per_s
        );
        println!(
            "  one host: start {:.3} s, trim {:.3} s, reset {:.4} s; a frame {:.1} us = JSBSim {:.1} us + {:.1} us socket and host Python (no law)",
            p.start_s,
            p.trim_s,
            p.reset_s,
            p.lockstep_us_per_frame,
            jsbsim_us_per_frame,
            p.lockstep_us_per_frame - jsbsim_us_per_frame
        );
        if let (Some(h), Some(c)) = (p.host_cpu_us_per_frame, p.client_cpu_us_per_frame) {
            match idle_us_per_frame {
                Some(i) => println!(
                    "  a frame by CPU: host {h:.1} us, client {c:.1} us, neither {i:.1} us (hand-offs)"
                ),
                None => println!(
                    "  a frame by CPU: host {h:.1} us, client {c:.1} us: they overlap (the client spins while it waits), so no hand-off time is separated"
                ),
            }
        }
        if let Some(cpu) = cpu_s_per_run {
            println!(
                "  sweep CPU per run {:.1} ms (all processes, start-up included) against {:.1} ms wall per run and worker flying",
                1e3 * cpu,
                1e3 * wall_s_per_run_flying
            );
        }
        if let (Some(b), Some(a)) = (load_before, load_average()) {
            println!("  load average {:.2} before, {:.2} after", b[0], a[0]);
        }
        println!(
            "  goal {GOAL_RUNS_PER_S} runs/s on 2 cores: {}",
            if runs_per_s_flying >= GOAL_RUNS_PER_S {
                "met"
            } else if limit < GOAL_RUNS_PER_S {
                "NOT met (beyond the bare JSBSim limit)"
            } else {
                "NOT met"
            }
        );
    }
    Ok(Exit::Success)
}

/// Flies the sweep: (runs, shard wall time, summed flying time of the runs).
fn measure(
    sweep_path: &std::path::Path,
    dir: &std::path::Path,
    jobs: usize,
) -> Result<(usize, f64, f64), Failure> {
    let file = SweepFile::load(sweep_path).map_err(Failure::runtime)?;
    let plan = Plan::new(file).map_err(Failure::runtime)?;
    let out = dir.join("results");
    let opts = ExecOptions {
        out: out.clone(),
        shard: Shard::WHOLE,
        jobs,
        keep_logs: KeepLogs::None,
        flight: crate::run::FlightOptions::default(),
        progress: false,
        refly: vec![],
    };
    let o = run_shard(&plan, &opts).map_err(Failure::runtime)?;
    let records = read_records(&out, &plan.sweep_id).map_err(Failure::runtime)?;
    if let Some(bad) = records.iter().find(|r| r.stop != "completed") {
        return Err(Failure::runtime(anyhow!(
            "benchmark run {} stopped {}: {}",
            bad.case,
            bad.stop,
            bad.message
        )));
    }
    let flying_s = records.iter().map(|r| r.wall_s).sum();
    Ok((o.flown, o.wall_s, flying_s))
}
