//! The heli-link wire protocol: message types. This module doc is the one
//! specification of the protocol (the Python host, `scripts/jsbsim_host.py`,
//! implements it and points here; the binary step frame's codec is
//! [`super::frame`]). Changes bump [`PROTOCOL_VERSION`].
//!
//! # heli-link protocol, version 4
//!
//! Version 4 over 3: the step request and reply are binary frames (little-endian
//! f64s behind a length prefix, see *Step*), not JSON arrays. A frame is exact
//! (no decimal round trip) and costs the host a `struct.pack` instead of
//! formatting thirty numbers as text on every frame. The control plane and the
//! error replies are the JSON lines of version 3.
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
//! Two kinds of message share the stream, one reply per request, in order:
//! - a **frame** (the step, see *Step*) begins with the byte `0x00`;
//! - anything else is a **line**: UTF-8, one JSON value terminated by `\n`
//!   (a JSON text never begins with NUL). Lines longer than 1 MiB are an error.
//!
//! A frame is `0x00`, a kind byte (`s` = 0x73 request, `S` = 0x53 reply), the
//! payload's length in bytes (u32, little-endian), then the payload: integers
//! u64 and reals IEEE-754 f64, all little-endian. A payload over 1 MiB is an
//! error the stream cannot recover from: the host answers `bad_request` and
//! exits 4 (it cannot find the next message); the client refuses the session.
//!
//! Non-finite numbers are never written as `NaN`/`Infinity` in a line (not
//! JSON): a non-finite state value is sent as `null` there, as NaN in a frame,
//! and the client treats both as NaN (which its divergence check catches). An
//! infinity in a reply frame is a bad packet, not a divergence.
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
//! After an error the connection stays usable, except after `bad_request` on
//! `hello` (the host exits 2) and after a frame over 1 MiB (the host exits 4).
//!
//! ## Requests (control plane: JSON objects)
//!
//! 1. `hello` (must be first):
//!    `{"op":"hello","protocol":4,"client":"heli/0.1.0"}` →
//!    `{"op":"hello","ok":true,"protocol":4,"jsbsim":"1.3.3","aircraft":"xcell60","profile":"realistic",
//!      "dt_s":0.01,"substeps":10,"integration_dt_s":0.001,
//!      "servos":[{"lag_radps":31.4,"rate_limit_radps":2.54},...],"engine_power_max_w":2000.0,
//!      "state_fields":["u_mps","v_mps","w_mps","p_radps","q_radps","r_radps","phi_rad","theta_rad","psi_rad","a1_rad", ...],
//!      "command_fields":["delta_coll_rad","delta_lon_rad","delta_lat_rad","delta_ped_rad"],
//!      "command_limits":[[lo,hi],[lo,hi],[lo,hi],[lo,hi]]}`
//!    `dt_s` is the frame; `servos` the four servos' lag 1/τ and rate limit
//!    in command order (in force on the realistic profile); `engine_power_max_w`
//!    is `null` on the ideal profile (no engine).
//!    A host that speaks another version answers `bad_request` (naming both
//!    versions) and exits 2; the client checks the version the host announces
//!    and refuses any other.
//!    The field lists are the fixed order of every step frame. Names carry units.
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
//!    A perturbed trim starts from the unperturbed plant's trim at the same
//!    speed, altitude, `tol` and `max_iter` (found once per host on a fresh
//!    JSBSim, a function of those four alone), by Broyden steps from its
//!    Jacobian: about a third of a trim from the generic start, for a Monte
//!    Carlo over the plant that trims every case. (Within version 4: the
//!    solution moves within the tolerance, about 1e-11 rad.)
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
//! ## Step (hot path: binary frames, fixed field order)
//!
//! Request, 46 bytes: `00 73`, length 40 (u32), then `k` (u64) and `c0 c1 c2 c3`
//! (f64) — `k` is the index of the frame whose state the client has (0 right
//! after `reset`), `c*` the commands in `command_fields` order.
//! The host applies the commands, advances one `dt_s` (`substeps` JSBSim steps,
//! commands held), and replies with a frame of 22 + 8·N bytes (N = the number
//! of `state_fields`): `00 53`, length 16 + 8·N (u32), then `k+1` (u64), `t_s`
//! (f64, finite) and `x0 … x(N-1)` (f64) in `state_fields` order. The frame
//! counter is what detects a lost or repeated reply: the client expects
//! exactly `k+1` and exactly 16 + 8·N payload bytes.
//! Errors (a JSON error line, as for any request): `k` not the host's current
//! frame → `bad_state`; a non-finite command or one outside `command_limits` →
//! `out_of_range` (the client saturates; the host never clamps silently); a frame
//! of another kind or length, or a step as a JSON array (version 3's form) →
//! `bad_request`.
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
//! - `nan`: from this frame on, sends every state value as NaN;
//! - `inf`: this frame's reply carries +infinity as its first state value (a
//!   bad packet: the client must refuse it as such, not fly on it).
//!
//! # This implementation
//!
//! Control-plane messages go through serde. The step frames are the hot path
//! (one per controller frame); [`super::frame`] writes and reads them in
//! reused buffers, strictly (kind, length, frame counter, finite values) and
//! without panicking on any input: a reply from another process is outside
//! input.

use super::perturbation::PlantPerturbation;
use super::profile::Profile;
use serde::{Deserialize, Deserializer, Serialize};
use std::collections::BTreeMap;
use std::fmt;

/// The protocol version this client speaks.
pub const PROTOCOL_VERSION: u32 = 4;

/// Longest line, and longest frame payload, either side may send (the
/// framing limit).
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

/// The command fields, in frame order. The step request has exactly these.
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
/// hello's `state_fields` order (NaN where the host sent `null` or NaN).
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

#[cfg(test)]
mod tests {
    use super::*;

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
