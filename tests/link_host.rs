//! The link against the real JSBSim host (`scripts/jsbsim_host.py` in the
//! project venv, provisioned by `heli::pyenv::ensure()`; the first run
//! builds the venv, about a minute): handshake, reset/step, trim,
//! linearize, and the injected faults.

use heli::link::protocol::{COMMAND_FIELDS, REQUIRED_STATE_FIELDS};
use heli::link::{
    BlockingSession, Fault, FaultMode, HostConfig, HostTrim, LinkError, Timeouts, TrimRequest,
};
use heli::units::MPS_PER_MPH;
use std::time::{Duration, Instant};

/// The trim residual the task asks for (max abs body acceleration,
/// m/s^2 and rad/s^2).
const TRIM_RESIDUAL_TOL: f64 = 1e-6;

fn config(fault: Option<Fault>) -> HostConfig {
    let mut c = HostConfig::from_project().expect("the venv and the host script are available");
    c.fault = fault;
    // A hung host must still go away by itself soon after the test.
    c.idle_timeout_s = Some(20.0);
    c
}

fn connect(fault: Option<Fault>, timeouts: Timeouts) -> BlockingSession {
    BlockingSession::connect(&config(fault), timeouts).unwrap_or_else(|e| panic!("connect: {e}"))
}

/// Trims at 10 mph, checking the residual.
fn trim_10_mph(s: &mut BlockingSession) -> HostTrim {
    let trim = s
        .trim(&TrimRequest::at(10.0 * MPS_PER_MPH))
        .unwrap_or_else(|e| panic!("trim: {e}"));
    assert!(
        trim.reply.residual <= TRIM_RESIDUAL_TOL,
        "residual {}",
        trim.reply.residual
    );
    trim
}

/// Steps from frame 0 up to (not including) `until`, panicking on error.
fn step_until(s: &mut BlockingSession, c: &[f64; 4], until: u64) {
    for k in 0..until {
        s.step(k, c).unwrap_or_else(|e| panic!("step {k}: {e}"));
    }
}

/// A host with `mode` armed at `frame`, trimmed at 10 mph, reset, and
/// stepped up to that frame; returns it with the trim commands.
fn armed(mode: FaultMode, frame: u64, timeouts: Timeouts) -> (BlockingSession, [f64; 4]) {
    let mut s = connect(Some(Fault { mode, frame }), timeouts);
    let trim = trim_10_mph(&mut s);
    s.reset(&[], None).unwrap_or_else(|e| panic!("reset: {e}"));
    step_until(&mut s, &trim.commands, frame);
    (s, trim.commands)
}

#[test]
fn handshake_announces_the_protocol_fields() {
    let s = connect(None, Timeouts::default());
    let info = s.info();
    assert_eq!(info.protocol, heli::link::protocol::PROTOCOL_VERSION);
    assert_eq!(info.dt_s, 0.001);
    assert_eq!(info.aircraft, "xcell60");
    assert_eq!(info.profile, heli::link::Profile::Ideal);
    assert_eq!((info.substeps, info.integration_dt_s), (1, 0.001));
    for name in [
        "rotor_rpm",
        "power_w",
        "ct",
        "servo_coll_cmd_rad",
        "servo_ped_rad",
    ] {
        assert!(info.state_fields.iter().any(|f| f == name), "{name}");
    }
    assert_eq!(&info.state_fields[..10], &REQUIRED_STATE_FIELDS);
    assert_eq!(info.command_fields, COMMAND_FIELDS);
    let status = s.bye().unwrap();
    assert!(status.success(), "{status}");
}

#[test]
fn steps_advance_time_by_dt_and_trim_holds_the_state() {
    let mut s = connect(None, Timeouts::default());
    let trim = trim_10_mph(&mut s);
    let u = s.state_index("u_mps").unwrap();
    let start = s.reset(&[("w_mps", 0.5)], None).unwrap().clone();
    assert_eq!((start.k, start.t_s), (0, 0.0));
    let dt = s.info().dt_s;
    for k in 0..50 {
        let st = s.step(k, &trim.commands).unwrap();
        assert_eq!(st.k, k + 1);
        // t_s = (k+1) dt as the host computes it, to rounding.
        assert!(
            (st.t_s - (k + 1) as f64 * dt).abs() < 1e-12,
            "t = {} at frame {}",
            st.t_s,
            st.k
        );
        assert!(st.x.iter().all(|v| v.is_finite()));
    }
    // A wrong frame number is the host's bad_state, and the link survives.
    let err = s.step(7, &trim.commands).unwrap_err();
    assert!(
        matches!(
            err,
            LinkError::Remote {
                code: heli::link::protocol::ErrorCode::BadState,
                ..
            }
        ),
        "{err}"
    );
    // Back at the trim with no offset, 50 ms do not move u by more than
    // the trim residual could (|du| <= 50 ms * 1e-6 m/s^2, with margin for
    // the rounding of the reset).
    let x0 = s.reset(&[], None).unwrap().x[u];
    step_until(&mut s, &trim.commands, 50);
    let x50 = s.step(50, &trim.commands).unwrap().x[u];
    assert!(
        (x50 - x0).abs() < 1e-5,
        "u drifted from {x0} to {x50} at trim"
    );
}

/// How closely two runs from the same reset agree: JSBSim's reset is not
/// bit-exact (measured differences up to 2e-12 in states of order 1e-3),
/// so this slack, far below what a wrong frame or command would change.
const RESET_REPEAT_TOL: f64 = 1e-9;

#[test]
fn a_split_step_is_the_whole_step_and_keeps_the_lockstep_order() {
    let mut s = connect(None, Timeouts::default());
    let trim = trim_10_mph(&mut s);
    let out_of_turn = |e: LinkError| matches!(e, LinkError::OutOfTurn { .. });
    s.reset(&[("u_mps", 1.0)], None).unwrap();
    let whole: Vec<_> = (0..5)
        .map(|k| s.step(k, &trim.commands).unwrap().clone())
        .collect();
    s.reset(&[("u_mps", 1.0)], None).unwrap();
    assert!(out_of_turn(s.receive_step().unwrap_err()), "nothing sent");
    for (k, expected) in (0..5).zip(&whole) {
        s.send_step(k, &trim.commands).unwrap();
        // While the host steps, every other request waits its turn...
        assert!(out_of_turn(s.send_step(k + 1, &trim.commands).unwrap_err()));
        assert!(out_of_turn(s.reset(&[], None).unwrap_err()));
        assert!(out_of_turn(s.wind(1.0, 0.0).unwrap_err()));
        // ...and refusing them leaves the link usable.
        let got = s.receive_step().unwrap();
        assert_eq!((got.k, got.t_s), (expected.k, expected.t_s));
        for (a, b) in got.x.iter().zip(&expected.x) {
            assert!(
                (a - b).abs() <= RESET_REPEAT_TOL * b.abs().max(1.0),
                "{a} vs {b}"
            );
        }
    }
    assert_eq!(s.reset(&[], None).unwrap().k, 0);
}

#[test]
fn trim_at_10_mph_converges_and_linearize_has_the_announced_shape() {
    let mut s = connect(None, Timeouts::default());
    let trim = trim_10_mph(&mut s);
    assert_eq!(trim.reply.residuals.len(), 6);
    let lin = s.linearize().unwrap();
    let (n, m) = (lin.states.len(), lin.inputs.len());
    assert!(n >= 9 && m == 4, "{n} states, {m} inputs");
    assert_eq!(lin.a.len(), n);
    assert!(lin
        .a
        .iter()
        .all(|r| r.len() == n && r.iter().all(|v| v.is_finite())));
    assert_eq!(lin.b.len(), n);
    assert!(lin
        .b
        .iter()
        .all(|r| r.len() == m && r.iter().all(|v| v.is_finite())));
    assert_eq!((lin.x_trim.len(), lin.u_trim.len()), (n, m));
    // The wind inputs (protocol version 3): a heave wind moves w' as
    // minus the heave velocity does, by the linearization's own numbers.
    let b_wind = lin
        .b_wind
        .as_ref()
        .expect("a version-3 linearize sends b_wind");
    assert_eq!(b_wind.len(), n);
    assert!(b_wind
        .iter()
        .all(|r| r.len() == 2 && r.iter().all(|v| v.is_finite())));
    let w = lin.states.iter().position(|s| s.name == "w").unwrap();
    assert!(
        (b_wind[w][1] + lin.a[w][w]).abs() < 1e-3 * lin.a[w][w].abs(),
        "b_wind[w][w_g] = {}, A[w][w] = {}",
        b_wind[w][1],
        lin.a[w][w]
    );
    for name in heli::link::linear::LONGITUDINAL_STATES {
        assert!(lin.states.iter().any(|s| s.name == name), "no state {name}");
    }
}

#[test]
fn an_exiting_host_is_reported_with_its_status_and_stderr() {
    let (mut s, c) = armed(FaultMode::Exit, 5, Timeouts::default());
    match s.step(5, &c) {
        Err(LinkError::HostExited { status, stderr, .. }) => {
            assert_eq!(status.code(), Some(17));
            assert!(stderr.0.iter().any(|l| l.contains("exit")), "{stderr}");
        }
        other => panic!("expected HostExited, got {other:?}"),
    }
    assert!(matches!(s.step(6, &c), Err(LinkError::Unusable(_))));
}

#[test]
fn a_hanging_host_times_out_within_the_frame_timeout() {
    let frame = Duration::from_millis(500);
    let timeouts = Timeouts {
        frame,
        ..Timeouts::default()
    };
    let (mut s, c) = armed(FaultMode::Hang, 3, timeouts);
    let t0 = Instant::now();
    let err = s.step(3, &c).unwrap_err();
    let took = t0.elapsed();
    assert!(
        matches!(err, LinkError::Timeout { op: "step", after, .. } if after == frame),
        "{err}"
    );
    // The timeout fires at `frame`; the slack covers a loaded machine.
    assert!(took < frame + Duration::from_secs(1), "took {took:?}");
}

#[test]
fn a_garbage_reply_is_reported_with_the_line() {
    let (mut s, c) = armed(FaultMode::Garbage, 2, Timeouts::default());
    match s.step(2, &c) {
        Err(LinkError::Garbage {
            op: "step", line, ..
        }) => assert!(line.contains("not JSON"), "{line}"),
        other => panic!("expected Garbage, got {other:?}"),
    }
    // One complete bad line leaves the stream in step: after a reset the
    // session carries on (the fault fires at frame 2 only once it is reached).
    s.reset(&[], None).unwrap();
    assert_eq!(s.step(0, &c).unwrap().k, 1);
}

#[test]
fn a_nan_state_comes_through_as_nan() {
    let (mut s, c) = armed(FaultMode::Nan, 4, Timeouts::default());
    assert!(s.step(4, &c).unwrap().x.iter().all(|v| v.is_nan()));
    assert!(s.step(5, &c).unwrap().x.iter().all(|v| v.is_nan()));
}

#[test]
fn a_host_of_another_protocol_version_is_refused_as_a_mismatch() {
    // A stand-in for a version 3 host: it answers hello as the protocol
    // says a host of another version does (bad_request naming both), exits 2.
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("host_v3.py");
    std::fs::write(
        &script,
        r#"import json, socket, sys
path = sys.argv[sys.argv.index("--socket") + 1]
server = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
server.bind(path)
server.listen(1)
print("LISTENING unix:" + path, flush=True)
conn, _ = server.accept()
hello = json.loads(conn.makefile("rb").readline())
conn.sendall((json.dumps({"op": "error", "ok": False, "code": "bad_request", "request_op": "hello",
    "message": "protocol %d is not supported (this host speaks 3)" % hello["protocol"]}) + "\n").encode())
sys.exit(2)
"#,
    )
    .unwrap();
    let mut c = config(None);
    c.script = script;
    match BlockingSession::connect(&c, Timeouts::default()) {
        Err(e @ LinkError::Handshake(_)) => {
            let msg = e.to_string();
            let ours = format!("protocol {}", heli::link::protocol::PROTOCOL_VERSION);
            assert!(msg.contains(&ours) && msg.contains("speaks 3"), "{msg}");
            // A protocol error, not the user's input: the CLI exits 3.
            assert!(!e.is_bad_input());
        }
        other => panic!("expected Handshake, got {other:?}"),
    }
}

#[test]
fn a_host_that_dies_at_start_up_is_reported_with_its_stderr() {
    let mut c = config(None);
    c.aircraft = "no_such_aircraft".into();
    match BlockingSession::connect(&c, Timeouts::default()) {
        Err(LinkError::HostExited {
            op: "start-up",
            status,
            stderr,
        }) => {
            assert!(!status.success());
            assert!(!stderr.0.is_empty(), "the host said nothing on stderr");
        }
        other => panic!("expected HostExited at start-up, got {other:?}"),
    }
    let mut c = config(None);
    c.script = c.script.with_file_name("no_such_host.py");
    assert!(matches!(
        BlockingSession::connect(&c, Timeouts::default()),
        Err(LinkError::NoScript(_))
    ));
}
