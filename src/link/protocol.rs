//! The heli-link wire protocol: message types and the compact step-packet
//! codec. This module doc is the one specification of the protocol (the
//! Python host, `scripts/jsbsim_host.py`, implements it and points here).
//! Changes bump [`PROTOCOL_VERSION`].
//!
//! # heli-link protocol, version 3
//!
//! Version 3 over 2: the `linearize` reply carries the wind inputs,
//! `b_wind`.
//!
//! Version 2 over 1: plant profiles (`--profile`), frames of several JSBSim
//! steps (`--substeps`), plant perturbations on `trim` and `reset`, rotor,
//! engine and servo state fields, the trim's rotor figures, and a trim
//! tolerance above the settling floor.
//!
//! ## Process and transport
//!
//! - The Rust client creates a private directory (mode 0700) and starts the host:
//!   `.venv/bin/python scripts/jsbsim_host.py --socket DIR/host.sock --aircraft-dir aircraft --aircraft xcell60 --dt 0.01 --substeps 10 --profile realistic [--idle-timeout 60] [--spin-us N] [--fault MODE@FRAME]`
//!   or with `--tcp 0` instead of `--socket` (TCP on 127.0.0.1 only; 0 = host picks a port).
//!   `--dt` is the frame (the controller's period, s); JSBSim integrates at
//!   `dt / substeps` (`--substeps`, default 1) and a step request advances
//!   `substeps` JSBSim steps with its commands held. `--profile` is `ideal`
//!   (default) or `realistic` (the aircraft README gives both, parameter by
//!   parameter).
//! - When it is listening, the host prints exactly one line on **stdout**:
//!   `LISTENING unix:/path/to/host.sock` or `LISTENING tcp:127.0.0.1:PORT`,
//!   then flushes; nothing else ever goes to stdout. Diagnostics go to stderr.
//! - One client, one connection. The host exits 0 after `bye` or client EOF;
//!   exits non-zero with a message on stderr on any fatal problem; exits when no
//!   request arrives for `--idle-timeout` seconds (default 60). It never blocks
//!   forever.
//!
//! ## Framing
//!
//! UTF-8, one JSON value per line terminated by `\n`; one reply per request, in
//! order. Lines longer than 1 MiB are an error. Non-finite numbers are never
//! written as `NaN`/`Infinity` (not JSON): a non-finite state value is sent as
//! `null`, and the client treats `null` as NaN (which its divergence check catches).
//!
//! ## Errors
//!
//! Any request may get an error reply:
//! `{"op":"error","ok":false,"code":CODE,"message":TEXT,"request_op":OP_OR_NULL}`
//! with CODE one of:
//! - `bad_json` — the line is not JSON;
//! - `bad_request` — unknown op, missing/extra field, wrong type, protocol mismatch;
//! - `out_of_range` — a value outside its limits (message names the field, value, limits);
//! - `bad_state` — the op is not valid now (step before reset, wrong frame counter, linearize before trim);
//! - `trim_failed` — trim did not converge (message gives the best residual);
//! - `sim_failure` — JSBSim failed (run() returned false, exception);
//! - `internal` — a bug in the host (message has the exception text).
//!
//! After an error the connection stays usable, except after `bad_request` on `hello`.
//!
//! ## Requests (control plane: JSON objects)
//!
//! 1. `hello` (must be first):
//!    `{"op":"hello","protocol":3,"client":"heli/0.1.0"}` →
//!    `{"op":"hello","ok":true,"protocol":3,"jsbsim":"1.3.3","aircraft":"xcell60","profile":"realistic",
//!      "dt_s":0.01,"substeps":10,"integration_dt_s":0.001,
//!      "servos":[{"lag_radps":31.4,"rate_limit_radps":2.54},...],"engine_power_max_w":2000.0,
//!      "state_fields":["u_mps","v_mps","w_mps","p_radps","q_radps","r_radps","phi_rad","theta_rad","psi_rad","a1_rad", ...],
//!      "command_fields":["delta_coll_rad","delta_lon_rad","delta_lat_rad","delta_ped_rad"],
//!      "command_limits":[[lo,hi],[lo,hi],[lo,hi],[lo,hi]]}`
//!    `dt_s` is the frame; `servos` the four servos' lag 1/τ and rate limit
//!    in command order (in force on the realistic profile); `engine_power_max_w`
//!    is `null` on the ideal profile (no engine).
//!    The field lists are the fixed order of every step packet. Names carry units.
//!    The first ten state fields are exactly those shown (body velocities, body rates,
//!    Euler angles, longitudinal flapping a1); further fields follow. This host sends
//!    `b1_rad vt_mps alt_m x_north_m y_east_m`, then `rotor_rpm` (main rotor), `power_w`
//!    (the engine's output on `realistic`; the shaft power the rotors absorb on `ideal`),
//!    `ct` (the main rotor's applied thrust coefficient, bounded at C_T,max on `realistic`),
//!    and per channel `servo_<ch>_cmd_rad`, `servo_<ch>_rad` (commanded and actual servo
//!    position; equal on `ideal`) for `ch` = `coll lon lat ped`.
//!
//! 2. `trim`:
//!    `{"op":"trim","speed_mps":4.4704,"altitude_m":100.0,"tol":1e-7,"max_iter":100,"perturbation":{...}}`
//!    (`altitude_m`, `tol`, `max_iter`, `perturbation` optional; speed 0..25 m/s,
//!    altitude 0..3000 m, tol in (0, 1e-3], default 1e-7, max_iter 1..1000) →
//!    `{"op":"trim","ok":true,"speed_mps":4.4704,"profile":"realistic","perturbation":{...all five...},
//!      "controls":{"delta_coll_rad":..,"delta_lon_rad":..,"delta_lat_rad":..,"delta_ped_rad":..},
//!      "theta_rad":..,"phi_rad":..,"residual":<max abs residual>,
//!      "residuals":[udot,vdot,wdot,pdot,qdot,rdot(,omegadot)],"iterations":N,"seconds":S,
//!      "rotor_rpm":..,"power_w":..,"ct":..,"throttle":<0..1, or null on ideal>,"state":[... state_fields ...]}`
//!    Level flight, zero sideslip, heading north; on `realistic` the rotor at the
//!    governor's set point, its acceleration a seventh residual (rad/s^2) and the
//!    governor's integral (`throttle`) a seventh unknown, the servos at the controls.
//!    The solver aims at a residual of min(tol, 1e-9) and succeeds at `tol` (the
//!    inflow settling leaves a floor near 1e-9). The trim becomes the host's
//!    operating point (used by `linearize` and `reset`).
//!
//!    Determinism: `trim`, `linearize` and `reset` each start from a freshly
//!    loaded JSBSim instance, so their results depend on the request (and, for
//!    `linearize` and `reset`, the last trim) alone, bit for bit, not on the
//!    frames, trims or resets before them. (Made so within version 2: JSBSim
//!    keeps FGRotor's induced inflow, which no property sets, across `run_ic`.)
//!
//! 3. `linearize` (about the current trim; central finite differences):
//!    `{"op":"linearize"}` →
//!    `{"op":"linearize","ok":true,"states":[{"name":"u","unit":"m/s"},...],"inputs":[{"name":"delta_coll","unit":"rad"},...],
//!      "a":[[..]],"b":[[..]],"b_wind":[[..]],"x_trim":[..],"u_trim":[..],"seconds":S}`
//!    The full model: rigid-body states plus flapping, at least
//!    `u v w p q r phi theta` (SI, body axes) and `a1` (plus `b1` if modelled);
//!    inputs `delta_coll delta_lon delta_lat delta_ped` (rad). On `realistic` the
//!    states go on with `servo_coll servo_lon servo_lat servo_ped` (rad), `omega`
//!    (rotor speed, rad/s) and `gov_int` (the governor's integral, 1), and the inputs
//!    (the servo commands) act on the servo states only. `b_wind` (n×2) is the
//!    derivative of the state rates with respect to a body-axis wind (the air
//!    mass's velocity along body x and z, m/s), by the same central
//!    differences: the wind is set after each state is, and the inflow
//!    settled under it. The client extracts sub-models by name.
//!
//! 4. `reset` (to the trim plus offsets; frame counter back to 0):
//!    `{"op":"reset","offsets":{"u_mps":2.2352,"w_mps":2.2352},"controls":{...optional, default trim...},"perturbation":{...optional...}}` →
//!    `{"op":"reset","ok":true,"k":0,"t_s":0.0,"state":[... state_fields ...]}`
//!    Offset keys are the settable state fields: the first eleven and `alt_m`, on
//!    `realistic` also `servo_coll_rad servo_lon_rad servo_lat_rad servo_ped_rad rotor_rpm
//!    throttle`; another key is `bad_request`. Before any `trim`, the operating point is
//!    a hover trim at 100 m.
//!
//!    `perturbation` (on `trim` and `reset`; every key optional, absent = nominal; the
//!    plant keeps it until the next `trim` or `reset`): `mass_scale` (total mass / nominal,
//!    0.5..2), `iyy_scale` (Iyy about the CG / nominal, 0.5..2), `cg_x_m` (CG shift along
//!    body x, forward positive, -0.1..0.1 m), `servo_lag_scale` (servo time constants /
//!    nominal, 0.25..4), `rotor_rpm_scale` (rotor speed or governor set point / nominal,
//!    0.8..1.2). Outside its range → `out_of_range`; an unknown key → `bad_request`.
//!    A reset with a perturbation starts the perturbed plant from the (unperturbed,
//!    or differently perturbed) trim state: the departure is the perturbation's effect.
//!
//! 5. `bench`: `{"op":"bench","steps":20000}` → `{"op":"bench","ok":true,"steps":N,"seconds":S,"steps_per_s":R}`:
//!    bare `fdm.run()` rate (JSBSim steps, not frames) measured inside the host, from the current state,
//!    controls held. Afterwards the simulation state is unspecified: `reset` before stepping.
//!
//! 6. `bye`: `{"op":"bye"}` → `{"op":"bye","ok":true}`, then the host exits 0.
//!
//! 7. `wind`: `{"op":"wind","u_mps":-2.0,"w_mps":-1.0}` (each within ±30 m/s) →
//!    `{"op":"wind","ok":true,"ned_mps":[n,e,d]}`: the air mass moves at `(u, 0, w)`
//!    in the body axes of the current state (a head wind is a negative `u`, an
//!    updraft a negative `w`), held as that constant NED wind from the next step
//!    on. `trim` and `reset` put the air at rest. (Added within version 1: a host
//!    without it answers `bad_request`, unknown op.)
//!
//! ## Step (hot path: compact JSON arrays, fixed field order)
//!
//! Request: `["s",k,c0,c1,c2,c3]` — `k` is the index of the frame whose state the
//! client has (0 right after `reset`), `c*` the commands in `command_fields` order.
//! The host applies the commands, advances one `dt_s` (`substeps` JSBSim steps,
//! commands held), and replies
//! `["S",k+1,t_s,x0,x1,...]` with the state in `state_fields` order.
//! Errors: `k` not the host's current frame → `bad_state`; a non-finite command or
//! one outside `command_limits` → `out_of_range` (the client saturates; the host
//! never clamps silently).
//!
//! Timing: JSBSim's `run()` integrates the rigid body with the accelerations of the
//! previous step, then evaluates the FCS (servos, flapping), rotors and forces with
//! the commands just written. So the reply to request k shows `c_k` in `a1_rad`,
//! `b1_rad` and the servo positions, while the rigid body first feels it one
//! JSBSim step later: against a zero-order-hold linear model at the frame rate,
//! an input delay of one integration step (`dt_s / substeps`; one whole frame
//! when `substeps` = 1). Rigid-body integration is explicit Euler (forced by the host).
//!
//! ## Fault injection (tests only)
//!
//! `--fault MODE@FRAME`: when the step request with `k == FRAME` arrives, the host
//! - `exit`: exits immediately with code 17 without replying;
//! - `hang`: stops replying (sleeps; still exits by itself after the idle timeout);
//! - `garbage`: replies one line that is not JSON, then carries on;
//! - `nan`: from this frame on, sends every state value as `null`.
//!
//! # This implementation
//!
//! Control-plane messages go through serde. The step packets are the hot path
//! (one per simulated millisecond), so [`encode_step`] writes into a reused
//! buffer without allocating, and [`parse_step_reply`] scans the reply in one
//! pass into a reused [`State`]. The parser is strict — exactly the grammar
//! above, JSON number syntax, the expected frame number and field count — and
//! never panics on any input: a reply from another process is outside input.

use super::perturbation::PlantPerturbation;
use super::profile::Profile;
use serde::{Deserialize, Deserializer, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::io::Write;
use thiserror::Error;

/// The protocol version this client speaks.
pub const PROTOCOL_VERSION: u32 = 3;

/// Longest line either side may send (the framing limit).
pub const MAX_LINE_BYTES: usize = 1 << 20;

/// The first state fields every host sends, in this order.
pub const REQUIRED_STATE_FIELDS: [&str; 10] = [
    "u_mps",
    "v_mps",
    "w_mps",
    "p_radps",
    "q_radps",
    "r_radps",
    "phi_rad",
    "theta_rad",
    "psi_rad",
    "a1_rad",
];

/// The command fields, in packet order. The step packet has exactly these.
pub const COMMAND_FIELDS: [&str; 4] = [
    "delta_coll_rad",
    "delta_lon_rad",
    "delta_lat_rad",
    "delta_ped_rad",
];

/// Commands in [`COMMAND_FIELDS`] order (rad).
pub type Commands = [f64; 4];

/// A control-plane request. Serializes to `{"op": ..., ...}`.
#[derive(Debug, Clone, Serialize)]
#[serde(tag = "op", rename_all = "snake_case")]
pub enum Request<'a> {
    Hello {
        protocol: u32,
        client: &'a str,
    },
    Trim(&'a TrimRequest),
    Linearize,
    Reset {
        offsets: BTreeMap<&'a str, f64>,
        #[serde(skip_serializing_if = "Option::is_none")]
        controls: Option<BTreeMap<&'a str, f64>>,
        #[serde(skip_serializing_if = "Option::is_none")]
        perturbation: Option<&'a PlantPerturbation>,
    },
    Bench {
        steps: u64,
    },
    Wind {
        u_mps: f64,
        w_mps: f64,
    },
    Bye,
}

impl Request<'_> {
    /// The `op` string, for error messages.
    pub fn op(&self) -> &'static str {
        match self {
            Request::Hello { .. } => "hello",
            Request::Trim(_) => "trim",
            Request::Linearize => "linearize",
            Request::Reset { .. } => "reset",
            Request::Bench { .. } => "bench",
            Request::Wind { .. } => "wind",
            Request::Bye => "bye",
        }
    }
}

/// What to trim for. `None` fields take the host's defaults.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrimRequest {
    pub speed_mps: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub altitude_m: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tol: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_iter: Option<u32>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub perturbation: Option<PlantPerturbation>,
}

impl TrimRequest {
    /// A trim at `speed_mps` with the host's default altitude and tolerances.
    pub fn at(speed_mps: f64) -> Self {
        TrimRequest {
            speed_mps,
            altitude_m: None,
            tol: None,
            max_iter: None,
            perturbation: None,
        }
    }
}

/// One servo's dynamics as the host announces them.
#[derive(Debug, Clone, Copy, Default, PartialEq, Deserialize)]
pub struct ServoInfo {
    /// 1/τ of its first-order lag.
    pub lag_radps: f64,
    pub rate_limit_radps: f64,
}

/// The host's answer to `hello`.
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
pub struct HelloReply {
    pub protocol: u32,
    pub jsbsim: String,
    pub aircraft: String,
    pub profile: Profile,
    /// The frame.
    pub dt_s: f64,
    /// JSBSim steps per frame.
    pub substeps: u32,
    pub integration_dt_s: f64,
    /// In [`COMMAND_FIELDS`] order.
    pub servos: Vec<ServoInfo>,
    pub engine_power_max_w: Option<f64>,
    pub state_fields: Vec<String>,
    pub command_fields: Vec<String>,
    pub command_limits: Vec<[f64; 2]>,
}

/// The host's answer to `trim`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct TrimReply {
    pub speed_mps: f64,
    pub profile: Profile,
    pub rotor_rpm: f64,
    pub power_w: f64,
    pub ct: f64,
    /// The governor's integral at trim (realistic), else `None`.
    pub throttle: Option<f64>,
    pub controls: BTreeMap<String, f64>,
    pub theta_rad: f64,
    pub phi_rad: f64,
    pub residual: f64,
    pub residuals: Vec<f64>,
    pub iterations: u32,
    pub seconds: f64,
    #[serde(deserialize_with = "nullable_floats")]
    pub state: Vec<f64>,
}

/// A named model signal with its unit, as in the `linearize` reply.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct SignalName {
    pub name: String,
    pub unit: String,
}

/// The host's answer to `linearize`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct LinearizeReply {
    pub states: Vec<SignalName>,
    pub inputs: Vec<SignalName>,
    pub a: Vec<Vec<f64>>,
    pub b: Vec<Vec<f64>>,
    /// The body-axis wind inputs (n×2; version 3).
    pub b_wind: Option<Vec<Vec<f64>>>,
    pub x_trim: Vec<f64>,
    pub u_trim: Vec<f64>,
    pub seconds: f64,
}

/// The host's answer to `reset`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct ResetReply {
    pub k: u64,
    pub t_s: f64,
    #[serde(deserialize_with = "nullable_floats")]
    pub state: Vec<f64>,
}

/// The host's answer to `bench`: the bare JSBSim step rate.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct BenchReply {
    pub steps: u64,
    pub seconds: f64,
    pub steps_per_s: f64,
}

/// The host's answer to `bye` (no payload).
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct ByeReply {}

/// Reply to `wind`: the wind set, in NED (m/s).
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct WindReply {
    pub ned_mps: [f64; 3],
}

/// The protocol's error codes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ErrorCode {
    BadJson,
    BadRequest,
    OutOfRange,
    BadState,
    TrimFailed,
    SimFailure,
    Internal,
}

impl fmt::Display for ErrorCode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            ErrorCode::BadJson => "bad_json",
            ErrorCode::BadRequest => "bad_request",
            ErrorCode::OutOfRange => "out_of_range",
            ErrorCode::BadState => "bad_state",
            ErrorCode::TrimFailed => "trim_failed",
            ErrorCode::SimFailure => "sim_failure",
            ErrorCode::Internal => "internal",
        })
    }
}

/// An error reply from the host.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct ErrorReply {
    pub code: ErrorCode,
    pub message: String,
    #[serde(default)]
    pub request_op: Option<String>,
}

/// `null` in a state array means "not finite" and reads as NaN.
fn nullable_floats<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    let raw: Vec<Option<f64>> = Vec::deserialize(d)?;
    Ok(raw.into_iter().map(|v| v.unwrap_or(f64::NAN)).collect())
}

/// A state received from the host: frame `k` at time `t_s`, values in the
/// hello's `state_fields` order (NaN where the host sent `null`).
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    pub k: u64,
    pub t_s: f64,
    pub x: Vec<f64>,
}

impl State {
    /// An all-NaN state with `n` fields, before any frame arrived.
    pub fn with_fields(n: usize) -> Self {
        State {
            k: 0,
            t_s: f64::NAN,
            x: vec![f64::NAN; n],
        }
    }
}

/// Why a step packet could not be written or read.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PacketError {
    #[error("command {index} ({name}) is {value}, not a finite number", name = COMMAND_FIELDS.get(*index).unwrap_or(&"?"))]
    NonFiniteCommand { index: usize, value: f64 },
    #[error("byte {at}: expected {expected}")]
    Syntax { at: usize, expected: &'static str },
    #[error("frame number is {got}, expected {expected}")]
    WrongFrame { expected: u64, got: u64 },
    #[error("{got} state values, expected {expected}")]
    FieldCount { expected: usize, got: usize },
    #[error("state value {index} is not a finite number or null")]
    NotANumber { index: usize },
}

/// Writes the step request `["s",k,c0,c1,c2,c3]\n` into `buf` (cleared
/// first). Floats use Rust's shortest round-trip form, which is valid JSON
/// and always has a `.` or an exponent, so the host reads them as floats.
/// Never allocates once `buf` has grown to a packet's size.
pub fn encode_step(buf: &mut Vec<u8>, k: u64, commands: &Commands) -> Result<(), PacketError> {
    if let Some((index, &value)) = commands.iter().enumerate().find(|(_, c)| !c.is_finite()) {
        return Err(PacketError::NonFiniteCommand { index, value });
    }
    buf.clear();
    // Writing into a Vec cannot fail.
    let _ = writeln!(
        buf,
        "[\"s\",{k},{:?},{:?},{:?},{:?}]",
        commands[0], commands[1], commands[2], commands[3]
    );
    Ok(())
}

/// Reads the step reply `["S",k,t_s,x0,...]` (optionally followed by
/// whitespace and the line end) into `out`, checking that the frame number
/// is `expected_k` and that there are exactly `out.x.len()` state values.
/// `null` reads as NaN. On error `out` may be partly overwritten.
pub fn parse_step_reply(line: &[u8], expected_k: u64, out: &mut State) -> Result<(), PacketError> {
    // One UTF-8 check for the whole line, so that numbers can be sliced out
    // as text without a check each.
    let text = std::str::from_utf8(line).map_err(|e| PacketError::Syntax {
        at: e.valid_up_to(),
        expected: "UTF-8 text",
    })?;
    let mut p = Scanner {
        s: line,
        text,
        i: 0,
    };
    p.expect(b'[', "'['")?;
    p.expect(b'"', "'\"S\"'")?;
    p.expect_raw(b'S', "'\"S\"'")?;
    p.expect_raw(b'"', "'\"S\"'")?;
    p.expect(b',', "','")?;
    let k = p.frame_number()?;
    if k != expected_k {
        return Err(PacketError::WrongFrame {
            expected: expected_k,
            got: k,
        });
    }
    p.expect(b',', "','")?;
    out.t_s = match p.value()? {
        Value::Number(t) => t,
        Value::Null => {
            return Err(PacketError::Syntax {
                at: p.i,
                expected: "a time in seconds",
            })
        }
    };
    out.k = k;
    let expected = out.x.len();
    let mut got = 0usize;
    loop {
        p.skip_ws();
        match p.peek() {
            Some(b']') => {
                p.i += 1;
                break;
            }
            Some(b',') => p.i += 1,
            _ => {
                return Err(PacketError::Syntax {
                    at: p.i,
                    expected: "',' or ']'",
                })
            }
        }
        let v = match p.value() {
            Ok(Value::Number(v)) => v,
            Ok(Value::Null) => f64::NAN,
            Err(_) => return Err(PacketError::NotANumber { index: got }),
        };
        if let Some(slot) = out.x.get_mut(got) {
            *slot = v;
        }
        got += 1;
    }
    if got != expected {
        return Err(PacketError::FieldCount { expected, got });
    }
    p.skip_ws();
    if p.i != line.len() {
        return Err(PacketError::Syntax {
            at: p.i,
            expected: "the end of the line",
        });
    }
    Ok(())
}

enum Value {
    Number(f64),
    Null,
}

/// A cursor over one packet. Every access is bounds-checked through `get`.
struct Scanner<'a> {
    s: &'a [u8],
    /// `s` as text.
    text: &'a str,
    i: usize,
}

impl Scanner<'_> {
    fn peek(&self) -> Option<u8> {
        self.s.get(self.i).copied()
    }

    fn skip_ws(&mut self) {
        while matches!(self.peek(), Some(b' ' | b'\t' | b'\n' | b'\r')) {
            self.i += 1;
        }
    }

    /// The byte `c` after optional whitespace.
    fn expect(&mut self, c: u8, expected: &'static str) -> Result<(), PacketError> {
        self.skip_ws();
        self.expect_raw(c, expected)
    }

    fn expect_raw(&mut self, c: u8, expected: &'static str) -> Result<(), PacketError> {
        if self.peek() == Some(c) {
            self.i += 1;
            Ok(())
        } else {
            Err(PacketError::Syntax {
                at: self.i,
                expected,
            })
        }
    }

    /// A JSON non-negative integer that fits in u64.
    fn frame_number(&mut self) -> Result<u64, PacketError> {
        self.skip_ws();
        let start = self.i;
        let mut k: u64 = 0;
        while let Some(d @ b'0'..=b'9') = self.peek() {
            k = k
                .checked_mul(10)
                .and_then(|k| k.checked_add(u64::from(d - b'0')))
                .ok_or(PacketError::Syntax {
                    at: start,
                    expected: "a frame number below 2^64",
                })?;
            self.i += 1;
        }
        let digits = self.i - start;
        if digits == 0 || (digits > 1 && self.s.get(start) == Some(&b'0')) {
            return Err(PacketError::Syntax {
                at: start,
                expected: "a frame number",
            });
        }
        Ok(k)
    }

    /// `null` or a number in strict JSON syntax
    /// (`-?(0|[1-9][0-9]*)(\.[0-9]+)?([eE][+-]?[0-9]+)?`) within f64's range.
    fn value(&mut self) -> Result<Value, PacketError> {
        self.skip_ws();
        let start = self.i;
        if self.s.get(start..start + 4) == Some(b"null") {
            self.i += 4;
            return Ok(Value::Null);
        }
        let bad = PacketError::Syntax {
            at: start,
            expected: "a number",
        };
        if self.peek() == Some(b'-') {
            self.i += 1;
        }
        match self.peek() {
            Some(b'0') => self.i += 1,
            Some(b'1'..=b'9') => self.digits(),
            _ => return Err(bad),
        }
        if self.peek() == Some(b'.') {
            self.i += 1;
            if !matches!(self.peek(), Some(b'0'..=b'9')) {
                return Err(bad);
            }
            self.digits();
        }
        if matches!(self.peek(), Some(b'e' | b'E')) {
            self.i += 1;
            if matches!(self.peek(), Some(b'+' | b'-')) {
                self.i += 1;
            }
            if !matches!(self.peek(), Some(b'0'..=b'9')) {
                return Err(bad);
            }
            self.digits();
        }
        // The bytes just scanned are ASCII, so the slice is on character
        // boundaries and the parse succeeds; both are still checked. A
        // number beyond f64's range (`1e400`) parses as infinity: the host
        // sends a non-finite value as `null`, so that is a bad packet, not
        // a divergence.
        self.text
            .get(start..self.i)
            .and_then(|t| t.parse::<f64>().ok())
            .filter(|v| v.is_finite())
            .map(Value::Number)
            .ok_or(bad)
    }

    fn digits(&mut self) {
        while matches!(self.peek(), Some(b'0'..=b'9')) {
            self.i += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn parse(line: &str, k: u64, n: usize) -> Result<State, PacketError> {
        let mut s = State::with_fields(n);
        parse_step_reply(line.as_bytes(), k, &mut s).map(|()| s)
    }

    #[test]
    fn encodes_the_step_packet_as_json_the_host_reads_as_floats() {
        let mut buf = Vec::new();
        encode_step(&mut buf, 42, &[0.1, -1.0, 1e-7, 2.5e20]).unwrap();
        let text = std::str::from_utf8(&buf).unwrap();
        assert_eq!(text, "[\"s\",42,0.1,-1.0,1e-7,2.5e20]\n");
        let v: serde_json::Value = serde_json::from_str(text).unwrap();
        assert_eq!(v[0], "s");
        assert_eq!(v[1].as_u64(), Some(42));
        assert!(v[3].is_f64(), "-1.0 must stay a float, not the integer -1");
    }

    #[test]
    fn rejects_non_finite_commands() {
        let mut buf = Vec::new();
        let err = encode_step(&mut buf, 0, &[0.0, f64::NAN, 0.0, 0.0]).unwrap_err();
        assert!(matches!(err, PacketError::NonFiniteCommand { index: 1, value } if value.is_nan()));
        let err = encode_step(&mut buf, 0, &[0.0, 0.0, 0.0, f64::INFINITY]).unwrap_err();
        assert!(matches!(
            err,
            PacketError::NonFiniteCommand { index: 3, .. }
        ));
        assert!(err.to_string().contains("delta_ped_rad"), "{err}");
    }

    #[test]
    fn parses_a_reply_with_nulls_and_whitespace() {
        let s = parse(" [ \"S\" , 7, 0.007, 1.5, -2e-3 ,null, 0]\r\n", 7, 4).unwrap();
        assert_eq!((s.k, s.t_s), (7, 0.007));
        assert_eq!(&s.x[..2], &[1.5, -2e-3]);
        assert!(s.x[2].is_nan());
        assert_eq!(s.x[3], 0.0);
    }

    #[test]
    fn a_number_beyond_f64_is_a_bad_packet_not_infinity() {
        assert_eq!(
            parse("[\"S\",7,0.1,1e400,2]\n", 7, 2),
            Err(PacketError::NotANumber { index: 0 })
        );
        assert!(parse("[\"S\",7,-1e309,1,2]\n", 7, 2).is_err());
        assert_eq!(parse("[\"S\",7,0.1,1e308,2]\n", 7, 2).unwrap().x[0], 1e308);
    }

    #[test]
    fn rejects_wrong_frames_counts_and_non_numbers() {
        assert_eq!(
            parse("[\"S\",8,0.1,1,2]\n", 7, 2),
            Err(PacketError::WrongFrame {
                expected: 7,
                got: 8
            })
        );
        assert_eq!(
            parse("[\"S\",7,0.1,1]\n", 7, 2),
            Err(PacketError::FieldCount {
                expected: 2,
                got: 1
            })
        );
        assert_eq!(
            parse("[\"S\",7,0.1,1,2,3]\n", 7, 2),
            Err(PacketError::FieldCount {
                expected: 2,
                got: 3
            })
        );
        assert_eq!(
            parse("[\"S\",7,0.1,1,\"x\"]\n", 7, 2),
            Err(PacketError::NotANumber { index: 1 })
        );
        for bad in [
            "[\"S\",7,0.1,NaN,1]",
            "[\"S\",7,0.1,Infinity,1]",
            "[\"S\",7,0.1,+1,1]",
            "[\"S\",7,0.1,1.,1]",
            "[\"S\",7,0.1,.5,1]",
            "[\"S\",7,0.1,1e,1]",
            "[\"S\",7,0.1,nul,1]",
        ] {
            assert!(
                matches!(parse(bad, 7, 2), Err(PacketError::NotANumber { .. })),
                "{bad}"
            );
        }
        for bad in [
            "",
            "[",
            "[\"s\",7,0.1,1,2]",
            "[\"S\",07,0.1,1,2]",
            "[\"S\",7,0.1,01,1]",
            "[\"S\",7,0.1,1é,1]",
            "[\"S\",-7,0.1,1,2]",
            "[\"S\",7,null,1,2]",
            "[\"S\",7,0.1,1,2]x",
            "[\"S\",7,0.1,1,2",
            "[\"S\",99999999999999999999,0.1,1,2]",
            "{\"op\":\"error\"}",
        ] {
            assert!(
                matches!(parse(bad, 7, 2), Err(PacketError::Syntax { .. })),
                "{bad:?}"
            );
        }
        let mut s = State::with_fields(2);
        assert_eq!(
            parse_step_reply(b"[\"S\",7,0.1,1,\xff]", 7, &mut s),
            Err(PacketError::Syntax {
                at: 13,
                expected: "UTF-8 text"
            })
        );
    }

    #[test]
    fn round_trips_commands_bit_for_bit() {
        // A packet written by encode_step, with "s" turned into "S", is a
        // valid reply: the float text round-trips exactly.
        let c = [0.1 + 0.2, -1.0 / 3.0, 5e-324, -1.7976931348623157e308];
        let mut buf = Vec::new();
        encode_step(&mut buf, 3, &c).unwrap();
        buf[2] = b'S';
        let mut s = State::with_fields(3);
        parse_step_reply(&buf, 3, &mut s).unwrap();
        assert_eq!(s.t_s, c[0]);
        assert_eq!(s.x, c[1..].to_vec());
    }

    /// Inputs per property test below: the proptest default (256) is too
    /// few for a parser; 4096 of each kind runs in well under a second.
    const FUZZ_CASES: u32 = 4096;

    /// The step reply in `bytes` as an independent JSON parser reads it:
    /// `["S", k, t_s, x...]` with `k` a `u64`, `t_s` a number and each `x`
    /// a number or null (`None`); `None` when it is not such a reply.
    fn reference_reply(bytes: &[u8]) -> Option<(u64, f64, Vec<Option<f64>>)> {
        let v: serde_json::Value = serde_json::from_slice(bytes).ok()?;
        let items = v.as_array()?;
        if items.first()?.as_str()? != "S" {
            return None;
        }
        let k = items.get(1)?.as_u64()?;
        let t_s = items.get(2)?.as_f64()?;
        let xs = items[3..]
            .iter()
            .map(|x| match x {
                serde_json::Value::Null => Some(None),
                x => x.as_f64().map(Some),
            })
            .collect::<Option<Vec<_>>>()?;
        Some((k, t_s, xs))
    }

    /// `parse_step_reply(bytes, 1, ..)` for three fields agrees with
    /// [`reference_reply`]: what the reference rejects is an error, a
    /// reply of another frame is `WrongFrame`, one of another length is
    /// `FieldCount`, and a good one reads the reference's values exactly
    /// (serde_json is built with `float_roundtrip`: both round correctly).
    fn agrees_with_reference(bytes: &[u8]) -> Result<(), TestCaseError> {
        let mut s = State::with_fields(3);
        let got = parse_step_reply(bytes, 1, &mut s);
        let shown = String::from_utf8_lossy(bytes);
        match reference_reply(bytes) {
            None => prop_assert!(got.is_err(), "accepted {:?}, not a JSON step reply", shown),
            Some((k, _, _)) if k != 1 => prop_assert!(
                matches!(got, Err(PacketError::WrongFrame { expected: 1, got }) if got == k),
                "{:?}: {:?}",
                shown,
                got
            ),
            Some((_, _, xs)) if xs.len() != 3 => prop_assert!(
                matches!(got, Err(PacketError::FieldCount { expected: 3, got }) if got == xs.len()),
                "{:?}: {:?}",
                shown,
                got
            ),
            Some((_, t_s, xs)) => {
                prop_assert!(got.is_ok(), "{:?}: {:?}", shown, got);
                prop_assert_eq!(s.k, 1);
                prop_assert_eq!(s.t_s, t_s);
                for (got, want) in s.x.iter().zip(&xs) {
                    match want {
                        Some(w) => prop_assert_eq!(got, w),
                        None => prop_assert!(got.is_nan()),
                    }
                }
            }
        }
        Ok(())
    }

    /// A value of a near-reply: a number in Rust's or exponent form, null,
    /// or something a lax parser might take for a number.
    fn near_value() -> impl Strategy<Value = String> {
        prop_oneof![
            any::<f64>()
                .prop_filter("finite", |v| v.is_finite())
                .prop_map(|v| format!("{v:?}")),
            (-1e6f64..1e6).prop_map(|v| format!("{v:e}")),
            Just("null".to_string()),
            proptest::sample::select(vec![
                "1e400", "-1e400", "1e-400", "01", "-", ".5", "1.", "+1", "nul", "NaN", "Infinity",
                "\"1\"", "[]", "-0", "1E+2", " 2 ", "0x10",
            ])
            .prop_map(str::to_string),
        ]
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(FUZZ_CASES))]

        #[test]
        fn agrees_with_json_on_arbitrary_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..200)) {
            agrees_with_reference(&bytes)?;
        }

        #[test]
        fn agrees_with_json_on_arbitrary_text(text in "\\PC{0,120}") {
            agrees_with_reference(text.as_bytes())?;
        }

        #[test]
        fn agrees_with_json_on_packet_like_text(text in r#"\[ ?"S" ?,[0-9]{0,3},[-0-9.eE+nul,\] ]{0,60}\]?\n?"#) {
            agrees_with_reference(text.as_bytes())?;
        }

        /// Near-replies: right and wrong frame numbers and field counts,
        /// with numbers, nulls and number-like junk, so that every branch of
        /// the comparison is taken.
        #[test]
        fn agrees_with_json_on_near_replies(
            k in 0u64..3,
            values in proptest::collection::vec(near_value(), 1..6),
            newline in any::<bool>(),
        ) {
            let line = format!("[\"S\",{k},{}]{}", values.join(","), if newline { "\n" } else { "" });
            agrees_with_reference(line.as_bytes())?;
        }

        #[test]
        fn round_trips_any_finite_commands(k in any::<u64>(), c in proptest::array::uniform4(any::<f64>().prop_filter("finite", |v| v.is_finite()))) {
            let mut buf = Vec::new();
            encode_step(&mut buf, k, &c).unwrap();
            buf[2] = b'S';
            let mut s = State::with_fields(3);
            parse_step_reply(&buf, k, &mut s).unwrap();
            prop_assert_eq!(s.k, k);
            prop_assert_eq!(s.t_s, c[0]);
            prop_assert_eq!(s.x, c[1..].to_vec());
        }

        #[test]
        fn agrees_with_serde_json_on_valid_replies(
            k in 0u64..1_000_000,
            xs in proptest::collection::vec(proptest::option::weighted(0.9, -1e6f64..1e6), 1..12),
        ) {
            let json: Vec<serde_json::Value> = std::iter::once(serde_json::json!("S"))
                .chain([serde_json::json!(k), serde_json::json!(0.25)])
                .chain(xs.iter().map(|x| serde_json::json!(x)))
                .collect();
            let line = serde_json::to_string(&json).unwrap() + "\n";
            let mut s = State::with_fields(xs.len());
            parse_step_reply(line.as_bytes(), k, &mut s).unwrap();
            for (got, want) in s.x.iter().zip(&xs) {
                match want {
                    Some(w) => prop_assert_eq!(got, w),
                    None => prop_assert!(got.is_nan()),
                }
            }
        }
    }

    #[test]
    fn requests_serialize_as_the_protocol_says() {
        let hello = Request::Hello {
            protocol: 1,
            client: "heli/0.1.0",
        };
        assert_eq!(
            serde_json::to_string(&hello).unwrap(),
            r#"{"op":"hello","protocol":1,"client":"heli/0.1.0"}"#
        );
        assert_eq!(
            serde_json::to_string(&Request::Linearize).unwrap(),
            r#"{"op":"linearize"}"#
        );
        let trim = TrimRequest::at(4.4704);
        assert_eq!(
            serde_json::to_string(&Request::Trim(&trim)).unwrap(),
            r#"{"op":"trim","speed_mps":4.4704}"#
        );
        let reset = Request::Reset {
            offsets: [("u_mps", 2.0)].into(),
            controls: None,
            perturbation: None,
        };
        assert_eq!(
            serde_json::to_string(&reset).unwrap(),
            r#"{"op":"reset","offsets":{"u_mps":2.0}}"#
        );
        let p = PlantPerturbation {
            mass_scale: 1.2,
            ..Default::default()
        };
        let reset = Request::Reset {
            offsets: BTreeMap::new(),
            controls: None,
            perturbation: Some(&p),
        };
        let v: serde_json::Value = serde_json::to_value(&reset).unwrap();
        assert_eq!(v["perturbation"]["mass_scale"], 1.2);
        assert_eq!(v["perturbation"]["cg_x_m"], 0.0);
    }
}
