//! `heli bench link`: lockstep frames per second through the real JSBSim
//! host with the Rust client, beside the bare JSBSim step rate the host
//! measures itself in the same run. With sub-steps (`--profile realistic`
//! defaults to 100 Hz frames of 10 JSBSim steps) the figure that compares
//! is JSBSim sub-steps per second in lockstep against the bare step rate:
//! the socket's cost is paid once per frame.

use crate::cli::exit::Exit;
use crate::cli::{CliResult, Failure};
use crate::link::frame::{encode_step, encode_step_reply, parse_step_reply};
use crate::link::protocol::State;
use crate::link::{BlockingSession, HostConfig, Profile, Stepping, Timeouts, TrimRequest};
use crate::units::MPS_PER_MPH;
use serde::Serialize;
use std::time::Instant;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Timed lockstep frames (and bare steps in the host).
    #[arg(long, default_value_t = 20_000)]
    pub frames: u64,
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
    /// Lockstep JSBSim steps per second over the bare rate.
    ratio: f64,
    /// Encoding a step request and parsing a reply of the host's size, in
    /// this process alone: the Rust side's share of a frame.
    codec_us_per_frame: f64,
    trim_seconds: f64,
}

pub fn run(args: Args) -> CliResult {
    if args.frames == 0 {
        return Err(Failure::input(anyhow::anyhow!(
            "--frames must be at least 1"
        )));
    }
    let stepping = Stepping::new(
        args.rate_hz.unwrap_or(args.profile.default_rate_hz()),
        args.integration_hz,
    )
    .map_err(Failure::input)?;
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
    let t0 = Instant::now();
    for k in WARMUP_FRAMES..WARMUP_FRAMES + args.frames {
        s.step(k, &c).map_err(Failure::link)?;
    }
    let lockstep_s = t0.elapsed().as_secs_f64();
    let state = s
        .step(WARMUP_FRAMES + args.frames, &c)
        .map_err(Failure::link)?
        .clone();

    let substeps = stepping.substeps();
    let bare = s
        .bench(args.frames * u64::from(substeps))
        .map_err(Failure::link)?;
    s.bye().map_err(Failure::link)?;

    let lockstep_frames_per_s = args.frames as f64 / lockstep_s;
    let lockstep_substeps_per_s = lockstep_frames_per_s * f64::from(substeps);
    let figures = LinkFigures {
        profile: args.profile,
        rate_hz: stepping.rate_hz,
        integration_hz: stepping.integration_hz,
        substeps,
        frames: args.frames,
        lockstep_frames_per_s,
        lockstep_us_per_frame: 1e6 * lockstep_s / args.frames as f64,
        bare_steps_per_s: bare.steps_per_s,
        lockstep_substeps_per_s,
        ratio: lockstep_substeps_per_s / bare.steps_per_s,
        codec_us_per_frame: codec_us_per_frame(&state, &c, args.frames)?,
        trim_seconds: trim.reply.seconds,
    };
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&figures).expect("figures serialize")
        );
    } else {
        println!("lockstep through the host: {:.0} frames/s ({:.1} us/frame, {} frames at the 10 mph trim, {} profile, {} JSBSim steps per frame)",
            figures.lockstep_frames_per_s, figures.lockstep_us_per_frame, figures.frames, figures.profile, figures.substeps);
        println!(
            "JSBSim steps in lockstep:  {:.0} steps/s",
            figures.lockstep_substeps_per_s
        );
        println!(
            "bare JSBSim in the host:   {:.0} steps/s",
            figures.bare_steps_per_s
        );
        println!("ratio lockstep/bare:       {:.3}", figures.ratio);
        println!(
            "Rust codec per frame:      {:.2} us (encode request + parse reply)",
            figures.codec_us_per_frame
        );
    }
    Ok(Exit::Success)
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
