//! `heli bench link`: lockstep frames per second through the real JSBSim
//! host with the Rust client, beside the bare JSBSim step rate the host
//! measures itself in the same run. With sub-steps (`--profile realistic`
//! defaults to 100 Hz frames of 10 JSBSim steps) the figure that compares
//! is JSBSim sub-steps per second in lockstep against the bare step rate:
//! the socket's cost is paid once per frame.
//!
//! Paired trials. On a machine shared with other work the bare rate itself
//! moves by a third between runs, so one lockstep stretch against one bare
//! stretch seconds later compares two machines. The timed frames are split
//! into `--trials` trials; each trial is a lockstep stretch and a bare
//! stretch of the same JSBSim steps, back to back, both from a reset to the
//! trim, in alternating order (lockstep first in even trials, bare first in
//! odd ones, so that a drifting load favours neither). `ratio` is the median
//! of the trials' own ratios (lockstep sub-steps/s over bare steps/s), with
//! their least and greatest (`ratio_min`, `ratio_max`), all of them
//! (`ratio_pairs`), the distribution-free 95 % interval of the median from
//! 6 trials on (`ratio_median_ci95`, [`super::median_ci95`]), and the
//! pooled ratio of all lockstep frames against all bare steps
//! (`ratio_pooled`, the figure before the trials were paired). The rates
//! (`lockstep_frames_per_s`, `bare_steps_per_s`) are pooled over the trials.

use super::{load_average, median, median_ci95};
use crate::cli::exit::Exit;
use crate::cli::{CliResult, Failure};
use crate::link::frame::{encode_step, encode_step_reply, parse_step_reply};
use crate::link::protocol::{BenchReply, Commands, State};
use crate::link::{BlockingSession, HostConfig, Profile, Stepping, Timeouts, TrimRequest};
use crate::units::MPS_PER_MPH;
use serde::Serialize;
use std::time::Instant;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Timed lockstep frames (and as many frames' bare steps in the host).
    #[arg(long, default_value_t = 20_000)]
    pub frames: u64,
    /// Paired trials the frames are split into (module doc).
    #[arg(long, default_value_t = 10)]
    pub trials: u64,
    /// Print the figures as JSON.
    #[arg(long)]
    pub json: bool,
    /// The plant profile.
    #[arg(long, value_enum, default_value_t = Profile::Ideal)]
    pub profile: Profile,
    /// Controller frame rate, Hz [default: the profile's: ideal 1000, realistic 100].
    #[arg(long)]
    pub rate_hz: Option<u32>,
    /// JSBSim's integration rate, Hz (an integer multiple of the frame rate).
    #[arg(long, default_value_t = Profile::DEFAULT_INTEGRATION_HZ)]
    pub integration_hz: u32,
}

/// The trim speed of the benchmark: the paper's nominal 10 mph.
const BENCH_SPEED_MPS: f64 = 10.0 * MPS_PER_MPH;
/// Untimed frames first, so that start-up effects (caches, the host's first
/// replies) stay out of the figure.
const WARMUP_FRAMES: u64 = 500;

#[derive(Debug, Serialize)]
struct LinkFigures {
    profile: Profile,
    rate_hz: u32,
    integration_hz: u32,
    substeps: u32,
    frames: u64,
    lockstep_frames_per_s: f64,
    lockstep_us_per_frame: f64,
    bare_steps_per_s: f64,
    /// JSBSim steps per second inside lockstep (frames/s x substeps).
    lockstep_substeps_per_s: f64,
    /// The median over the trials of lockstep JSBSim steps per second over
    /// the bare rate (module doc).
    ratio: f64,
    ratio_min: f64,
    ratio_max: f64,
    /// Each trial's ratio, in trial order.
    ratio_pairs: Vec<f64>,
    /// None for fewer than 6 trials.
    ratio_median_ci95: Option<[f64; 2]>,
    /// All lockstep frames' JSBSim steps per second over all bare steps'.
    ratio_pooled: f64,
    trials: u64,
    load_average_before: Option<[f64; 3]>,
    load_average_after: Option<[f64; 3]>,
    /// Encoding a step request and parsing a reply of the host's size, in
    /// this process alone: the Rust side's share of a frame.
    codec_us_per_frame: f64,
    trim_seconds: f64,
}

pub fn run(args: Args) -> CliResult {
    if args.trials == 0 {
        return Err(Failure::input(anyhow::anyhow!(
            "--trials must be at least 1"
        )));
    }
    if args.frames < args.trials {
        return Err(Failure::input(anyhow::anyhow!(
            "--frames ({}) must be at least --trials ({}): every trial times a frame",
            args.frames,
            args.trials
        )));
    }
    let stepping = Stepping::new(
        args.rate_hz.unwrap_or(args.profile.default_rate_hz()),
        args.integration_hz,
    )
    .map_err(Failure::input)?;
    let load_average_before = load_average();
    let mut config = HostConfig::from_project().map_err(Failure::runtime)?;
    config.set_plant(args.profile, stepping);
    let mut s = BlockingSession::connect(&config, Timeouts::default()).map_err(Failure::link)?;
    let trim = s
        .trim(&TrimRequest::at(BENCH_SPEED_MPS))
        .map_err(Failure::link)?;
    let c = trim.commands;
    s.reset(&[], None).map_err(Failure::link)?;
    for k in 0..WARMUP_FRAMES {
        s.step(k, &c).map_err(Failure::link)?;
    }
    let state = s.step(WARMUP_FRAMES, &c).map_err(Failure::link)?.clone();

    let substeps = stepping.substeps();
    let (mut lockstep_s, mut bare_s, mut bare_steps) = (0.0, 0.0, 0u64);
    let mut ratio_pairs = Vec::new();
    for trial in 0..args.trials {
        // The frames spread over the trials, the first ones one more.
        let frames = args.frames / args.trials + u64::from(trial < args.frames % args.trials);
        let steps = frames * u64::from(substeps);
        let (l_s, bare) = if trial % 2 == 0 {
            let l_s = lockstep_trial(&mut s, frames, &c)?;
            (l_s, bare_trial(&mut s, steps)?)
        } else {
            let bare = bare_trial(&mut s, steps)?;
            (lockstep_trial(&mut s, frames, &c)?, bare)
        };
        lockstep_s += l_s;
        bare_s += bare.seconds;
        bare_steps += bare.steps;
        ratio_pairs.push(steps as f64 / l_s / bare.steps_per_s);
    }
    s.bye().map_err(Failure::link)?;

    let lockstep_frames_per_s = args.frames as f64 / lockstep_s;
    let lockstep_substeps_per_s = lockstep_frames_per_s * f64::from(substeps);
    let bare_steps_per_s = bare_steps as f64 / bare_s;
    let figures = LinkFigures {
        profile: args.profile,
        rate_hz: stepping.rate_hz,
        integration_hz: stepping.integration_hz,
        substeps,
        frames: args.frames,
        lockstep_frames_per_s,
        lockstep_us_per_frame: 1e6 * lockstep_s / args.frames as f64,
        bare_steps_per_s,
        lockstep_substeps_per_s,
        ratio: median(&ratio_pairs),
        ratio_min: ratio_pairs.iter().copied().fold(f64::INFINITY, f64::min),
        ratio_max: ratio_pairs
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max),
        ratio_median_ci95: median_ci95(&ratio_pairs).map(|(lo, hi)| [lo, hi]),
        ratio_pairs,
        ratio_pooled: lockstep_substeps_per_s / bare_steps_per_s,
        trials: args.trials,
        load_average_before,
        load_average_after: load_average(),
        codec_us_per_frame: codec_us_per_frame(&state, &c, args.frames)?,
        trim_seconds: trim.reply.seconds,
    };
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&figures).expect("figures serialize")
        );
    } else {
        println!("lockstep through the host: {:.0} frames/s ({:.1} us/frame, {} frames at the 10 mph trim in {} trials, {} profile, {} JSBSim steps per frame)",
            figures.lockstep_frames_per_s, figures.lockstep_us_per_frame, figures.frames, figures.trials, figures.profile, figures.substeps);
        println!(
            "JSBSim steps in lockstep:  {:.0} steps/s",
            figures.lockstep_substeps_per_s
        );
        println!(
            "bare JSBSim in the host:   {:.0} steps/s",
            figures.bare_steps_per_s
        );
        println!(
            "ratio lockstep/bare:       {:.3} median of {} paired trials (min {:.3}, max {:.3}{}; pooled {:.3})",
            figures.ratio,
            figures.trials,
            figures.ratio_min,
            figures.ratio_max,
            figures
                .ratio_median_ci95
                .map_or(String::new(), |[lo, hi]| format!(
                    ", 95 % interval of the median {lo:.3}..{hi:.3}"
                )),
            figures.ratio_pooled
        );
        println!(
            "Rust codec per frame:      {:.2} us (encode request + parse reply)",
            figures.codec_us_per_frame
        );
        if let (Some(b), Some(a)) = (figures.load_average_before, figures.load_average_after) {
            println!(
                "load average:              {:.2} before, {:.2} after",
                b[0], a[0]
            );
        }
    }
    Ok(Exit::Success)
}

/// One trial's lockstep stretch: `frames` frames from a reset to the trim
/// holding its commands `c`; their wall time, s.
fn lockstep_trial(s: &mut BlockingSession, frames: u64, c: &Commands) -> Result<f64, Failure> {
    s.reset(&[], None).map_err(Failure::link)?;
    let t0 = Instant::now();
    for k in 0..frames {
        s.step(k, c).map_err(Failure::link)?;
    }
    Ok(t0.elapsed().as_secs_f64())
}

/// One trial's bare stretch: `steps` JSBSim steps from a reset to the trim,
/// timed by the host.
fn bare_trial(s: &mut BlockingSession, steps: u64) -> Result<BenchReply, Failure> {
    s.reset(&[], None).map_err(Failure::link)?;
    s.bench(steps).map_err(Failure::link)
}

/// Times the Rust side of a frame without the socket: encode a request and
/// parse a reply frame the way the host writes it.
fn codec_us_per_frame(state: &State, c: &[f64; 4], frames: u64) -> Result<f64, Failure> {
    let mut reply = Vec::new();
    encode_step_reply(&mut reply, state.k, state.t_s, &state.x);
    let mut out = Vec::with_capacity(256);
    let mut parsed = State::with_fields(state.x.len());
    let t0 = Instant::now();
    for _ in 0..frames {
        // Checked every time: a silently failing parse would time as fast.
        encode_step(&mut out, state.k, std::hint::black_box(c)).map_err(Failure::runtime)?;
        parse_step_reply(std::hint::black_box(&reply), state.k, &mut parsed)
            .map_err(Failure::runtime)?;
    }
    Ok(1e6 * t0.elapsed().as_secs_f64() / frames as f64)
}
