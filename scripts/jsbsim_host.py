#!/usr/bin/env python3
"""heli-link host: serves the JSBSim X-Cell 60SE plant to one client.

This module owns the transport and the protocol; the plant itself (property
paths, units, stepping, inflow settling) is scripts/plant/jsbsim_plant.py,
the trim scripts/plant/trim.py, the linearization scripts/plant/linearize.py.

The protocol (heli-link, version PROTOCOL below) is specified once, in the
module doc of src/link/protocol.rs; this file implements it and does not
repeat it.
"""

import argparse
import json
import math
import os
import socket
import struct
import sys
import time
import traceback

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from plant import step_frame  # noqa: E402

PROTOCOL = 4
MAX_LINE = 1 << 20
FAULT_MODES = ("exit", "hang", "garbage", "nan", "inf")
SPEED_LIMITS_MPS = (0.0, 25.0)
WIND_LIMITS_MPS = (-30.0, 30.0)
ALTITUDE_LIMITS_M = (0.0, 3000.0)
TOL_LIMITS = (0.0, 1e-3)
MAX_ITER_LIMITS = (1, 1000)
BENCH_LIMITS = (1, 10_000_000)
HOVER_ALTITUDE_M = 100.0
# Nominal trims kept as starts for perturbed ones (Session.nominal_trim): a
# sweep trims at a few flight conditions, each worth one trim's time.
NOMINAL_TRIMS_KEPT = 16
EXIT_BAD_HELLO = 2
EXIT_IDLE = 3
EXIT_LOST_FRAMING = 4
EXIT_FAULT = 17
NAN = float("nan")


class FrameTooLong(Exception):
    """A frame whose announced payload is over the limit: the stream cannot
    be read on (where the next message starts is unknown)."""

    def __init__(self, announced):
        super().__init__(f"a frame announces {announced} payload bytes, over the {MAX_LINE}-byte limit")


class RequestError(Exception):
    """A request the host refuses; becomes an error reply."""

    def __init__(self, code, message):
        super().__init__(message)
        self.code = code


def is_number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def check_fields(req, required, optional=()):
    for name in required:
        if name not in req:
            raise RequestError("bad_request", f"missing field `{name}`")
    extra = sorted(set(req) - set(required) - set(optional) - {"op"})
    if extra:
        raise RequestError("bad_request", f"unexpected field(s) {', '.join('`%s`' % e for e in extra)}")


def number_in(req, name, limits, default=None, integer=False, open_low=False):
    """Field `name` of `req` as a number within `limits` (inclusive)."""
    if name not in req:
        return default
    v = req[name]
    if not is_number(v) or (integer and not isinstance(v, int)):
        kind = "an integer" if integer else "a number"
        raise RequestError("bad_request", f"field `{name}` must be {kind}, got {json.dumps(v)}")
    lo, hi = limits
    if not math.isfinite(v) or v > hi or v < lo or (open_low and v == lo):
        bracket = "(" if open_low else "["
        raise RequestError("out_of_range", f"field `{name}` = {v!r} is outside {bracket}{lo!r}, {hi!r}]")
    return v


def finite_or_null(values):
    return [v if math.isfinite(v) else None for v in values]


def perturbation_of(req, mod):
    """The `perturbation` field of a trim or reset request, range-checked,
    as a full dict (absent keys at their nominal values)."""
    given = req.get("perturbation", {})
    if not isinstance(given, dict):
        raise RequestError("bad_request", "field `perturbation` must be an object")
    known = {name: limits for name, _, limits in mod.PERTURBATIONS}
    for key in given:
        if key not in known:
            raise RequestError("bad_request", f"perturbation key `{key}` is not one of {', '.join(known)}")
    p = dict(mod.NOMINAL_PERTURBATION)
    for key, limits in known.items():
        v = number_in(given, key, limits)
        if v is not None:
            p[key] = float(v)
    return p


class Session:
    """The state of the one connection: handshake, operating point, frame."""

    def __init__(self, plant, aircraft, fault, idle_timeout_s, frame_dt_s):
        from plant import jsbsim_plant

        self.mod = jsbsim_plant
        self.plant = plant
        self.aircraft = aircraft
        self.idle_timeout_s = idle_timeout_s
        self.bye = False
        self.fault_mode, self.fault_frame = fault if fault else (None, -1)
        self.greeted = False
        self.trim = None          # result of plant.trim.trim()
        self.trim_speed = None
        self.trim_perturbation = None
        # Nominal trims by (speed, altitude, tol, max_iter), for perturbed
        # trims to start from (op_trim); at most NOMINAL_TRIMS_KEPT.
        self.nominal_trims = {}
        self.k = -1               # frame counter; -1 until the first reset
        self.nan_out = False
        self.inf_out = False
        # A frame is `substeps` JSBSim steps of plant.dt_s.
        self.dt_s = frame_dt_s
        self.settable = jsbsim_plant.SETTABLE_STATES + (
            jsbsim_plant.REALISTIC_STATES if plant.realistic else ())
        limits = jsbsim_plant.COMMAND_LIMITS
        self.lo = tuple(l for l, _ in limits)
        self.hi = tuple(h for _, h in limits)
        # What step_frame reads on every frame, bound once.
        self.limits = self.lo + self.hi
        self.request_size = step_frame.REQUEST.size
        self.unpack_request = step_frame.REQUEST.unpack
        n = len(jsbsim_plant.STATE_NAMES)
        self.pack_reply = step_frame.reply_struct(n).pack
        self.reply_head = (step_frame.FRAME_MARK, step_frame.STEP_REPLY, step_frame.reply_payload_bytes(n))

    # --- hot path -------------------------------------------------------------
    def step_frame(self, msg):
        """Serve a binary step request frame (its length already framed).

        A well-formed step in its turn with commands in their limits goes
        straight through (the limits are finite, so a NaN fails them too);
        anything else goes to `step_refused` for its error. Once per frame,
        so every lookup here is one a frame pays for."""
        if len(msg) == self.request_size and msg[1] == step_frame.STEP_REQUEST and self.greeted:
            _, _, _, k, c0, c1, c2, c3 = self.unpack_request(msg)
            lo0, lo1, lo2, lo3, hi0, hi1, hi2, hi3 = self.limits
            if k == self.k and lo0 <= c0 <= hi0 and lo1 <= c1 <= hi1 and lo2 <= c2 <= hi2 and lo3 <= c3 <= hi3:
                return self.step(k, c0, c1, c2, c3)
        return self.step_refused(msg)

    def step_refused(self, msg):
        """The error of a step request `step_frame` did not serve, checked in
        the protocol's order: hello, framing, finite commands, frame counter,
        limits; a request it finds nothing wrong with is served."""
        if not self.greeted:
            raise RequestError("bad_state", "the first request must be hello")
        if len(msg) != step_frame.REQUEST.size or msg[1] != step_frame.STEP_REQUEST:
            raise RequestError("bad_request", f"a step request is a frame of kind 0x73 and {step_frame.REQUEST.size} bytes, "
                               f"got kind {msg[1:2].hex() or 'none'} and {len(msg)} bytes")
        _, _, _, k, *c = step_frame.REQUEST.unpack(msg)
        for i in range(4):
            if not math.isfinite(c[i]):
                raise RequestError("out_of_range", f"command `{self.mod.COMMAND_FIELDS[i]}` = {c[i]!r} is not finite")
        if k != self.k:
            if self.k < 0:
                raise RequestError("bad_state", "step before reset")
            raise RequestError("bad_state", f"step with k = {k} but the host is at frame {self.k}")
        lo, hi = self.lo, self.hi
        for i in range(4):
            if not lo[i] <= c[i] <= hi[i]:
                name = self.mod.COMMAND_FIELDS[i]
                raise RequestError("out_of_range", f"command `{name}` = {c[i]!r} is outside [{lo[i]!r}, {hi[i]!r}]")
        return self.step(k, *c)

    def step(self, k, c0, c1, c2, c3):
        """Frame `k` with commands checked: the reply frame of frame k + 1."""
        if k == self.fault_frame:
            fault = self.fault(k)
            if fault is not None:
                return fault
        if not self.plant.step(c0, c1, c2, c3):
            raise RequestError("sim_failure", f"JSBSim run() returned false at frame {k}")
        self.k = k = k + 1
        x = self.plant.state()
        s = sum(x)
        if s - s != 0.0 or self.nan_out:
            # Non-finite values go as NaN, never as an infinity (the protocol).
            x = [NAN] * len(x) if self.nan_out else [v if math.isfinite(v) else NAN for v in x]
        if self.inf_out:
            self.inf_out = False
            x[0] = math.inf
        return self.pack_reply(*self.reply_head, k, k * self.dt_s, *x)

    def fault(self, k):
        mode = self.fault_mode
        self.fault_frame = -1  # one shot
        print(f"jsbsim_host: injecting fault {mode} at frame {k}", file=sys.stderr, flush=True)
        if mode == "exit":
            os._exit(EXIT_FAULT)
        if mode == "hang":
            time.sleep(self.idle_timeout_s)
            print("jsbsim_host: idle timeout after injected hang", file=sys.stderr, flush=True)
            os._exit(EXIT_IDLE)
        if mode == "garbage":
            return b"this line is not JSON {\n"
        if mode == "inf":
            self.inf_out = True
        else:
            self.nan_out = True
        return None

    # --- control plane --------------------------------------------------------
    def handle(self, req):
        """Serve one parsed request; returns the reply bytes."""
        if isinstance(req, list):
            raise RequestError("bad_request", f"a step is a binary frame in protocol {PROTOCOL}, not a JSON array")
        if not isinstance(req, dict):
            raise RequestError("bad_request", "a request is a JSON object or a step frame")
        op = req.get("op")
        if not isinstance(op, str):
            raise RequestError("bad_request", "field `op` (a string) is missing")
        handler = getattr(self, "op_" + op, None) if op.isidentifier() else None
        if handler is None:
            raise RequestError("bad_request", f"unknown op {op!r}")
        if op != "hello" and not self.greeted:
            raise RequestError("bad_state", "the first request must be hello")
        reply = handler(req)
        reply_obj = {"op": op, "ok": True}
        reply_obj.update(reply)
        return (json.dumps(reply_obj, allow_nan=False) + "\n").encode()

    def op_hello(self, req):
        if self.greeted:
            raise RequestError("bad_state", "hello was already received")
        check_fields(req, ("protocol", "client"))
        if req["protocol"] != PROTOCOL or not is_number(req["protocol"]):
            raise RequestError("bad_request", f"protocol {json.dumps(req['protocol'])} is not supported (this host speaks {PROTOCOL})")
        if not isinstance(req["client"], str):
            raise RequestError("bad_request", "field `client` must be a string")
        self.greeted = True
        print(f"jsbsim_host: client {req['client']}", file=sys.stderr, flush=True)
        m = self.mod
        return {
            "protocol": PROTOCOL,
            "jsbsim": self.plant.jsbsim_version,
            "aircraft": self.aircraft,
            "profile": self.plant.profile,
            "dt_s": self.dt_s,
            "substeps": self.plant.substeps,
            "integration_dt_s": self.plant.dt_s,
            "servos": self.plant.servo_parameters(),
            "engine_power_max_w": self.plant.engine_power_max_w if self.plant.realistic else None,
            "state_fields": list(m.STATE_NAMES),
            "command_fields": list(m.COMMAND_FIELDS),
            "command_limits": [list(l) for l in m.COMMAND_LIMITS],
        }

    def op_trim(self, req):
        from plant import trim as trim_mod

        check_fields(req, ("speed_mps",), ("altitude_m", "tol", "max_iter", "perturbation"))
        speed = number_in(req, "speed_mps", SPEED_LIMITS_MPS)
        alt = number_in(req, "altitude_m", ALTITUDE_LIMITS_M, HOVER_ALTITUDE_M)
        tol = number_in(req, "tol", TOL_LIMITS, trim_mod.DEFAULT_TOL, open_low=True)
        max_iter = number_in(req, "max_iter", MAX_ITER_LIMITS, 100, integer=True)
        perturbation = perturbation_of(req, self.mod)
        self.k = -1  # the trim moves the plant: a step needs a reset first
        condition = (float(speed), float(alt), float(tol), max_iter)
        try:
            near = None
            if perturbation != self.mod.NOMINAL_PERTURBATION:
                near = self.nominal_trim(trim_mod, condition)
            # A fresh JSBSim, and a start that is a function of the flight
            # condition: the trim depends on its request alone.
            self.plant.restart()
            self.plant.set_perturbation(perturbation)
            result = trim_mod.trim(self.plant, *condition, near=near)
        except trim_mod.TrimFailed as e:
            raise RequestError("trim_failed", str(e))
        except self.mod.PlantError as e:
            raise RequestError("sim_failure", str(e))
        self.trim, self.trim_speed, self.trim_perturbation = result, float(speed), perturbation
        x = self.plant.state()
        m = self.mod
        return {
            "speed_mps": speed,
            "profile": self.plant.profile,
            "perturbation": perturbation,
            "rotor_rpm": x[m.STATE_NAMES.index("rotor_rpm")],
            "power_w": x[m.POWER_INDEX],
            "ct": x[m.CT_INDEX],
            "throttle": result["throttle"],
            "controls": dict(zip(self.mod.COMMAND_FIELDS, result["controls"])),
            "theta_rad": result["theta_rad"],
            "phi_rad": result["phi_rad"],
            "residual": result["residual"],
            "residuals": result["residuals"],
            "iterations": result["iterations"],
            "seconds": result["seconds"],
            "state": finite_or_null(x),
        }

    def nominal_trim(self, trim_mod, condition):
        """The unperturbed plant's trim at `condition`, found once on a
        fresh JSBSim, as the start of a perturbed trim (plant.trim's module
        doc: a Monte Carlo over the plant trims every case); None where the
        nominal plant does not trim (or JSBSim fails on it), and the
        perturbed trim starts as any other."""
        if condition not in self.nominal_trims:
            if len(self.nominal_trims) >= NOMINAL_TRIMS_KEPT:
                del self.nominal_trims[next(iter(self.nominal_trims))]
            self.plant.restart()
            self.plant.set_perturbation(self.mod.NOMINAL_PERTURBATION)
            try:
                found = trim_mod.trim(self.plant, *condition)
            except (trim_mod.TrimFailed, self.mod.PlantError):
                found = None
            self.nominal_trims[condition] = found
        return self.nominal_trims[condition]

    def op_linearize(self, req):
        from plant import linearize as lin_mod

        check_fields(req, ())
        if self.trim is None:
            raise RequestError("bad_state", "linearize before trim")
        self.k = -1
        try:
            self.plant.restart()
            self.plant.set_perturbation(self.trim_perturbation)
            result = lin_mod.linearize(self.plant, self.trim)
        except self.mod.PlantError as e:
            raise RequestError("sim_failure", str(e))
        except lin_mod.LinearizeError as e:
            raise RequestError("sim_failure", str(e))
        return result

    def op_reset(self, req):
        check_fields(req, (), ("offsets", "controls", "perturbation"))
        perturbation = perturbation_of(req, self.mod)
        offsets = req.get("offsets", {})
        controls = req.get("controls", {})
        for name, obj in (("offsets", offsets), ("controls", controls)):
            if not isinstance(obj, dict):
                raise RequestError("bad_request", f"field `{name}` must be an object")
        m = self.mod
        for key, v in offsets.items():
            if key not in self.settable:
                raise RequestError("bad_request", f"offset key `{key}` is not a settable state field (one of {', '.join(self.settable)})")
            if not is_number(v) or not math.isfinite(v):
                raise RequestError("bad_request", f"offset `{key}` must be a finite number, got {json.dumps(v)}")
        for key, v in controls.items():
            if key not in m.COMMAND_FIELDS:
                raise RequestError("bad_request", f"controls key `{key}` is not a command field (one of {', '.join(m.COMMAND_FIELDS)})")
            if not is_number(v):
                raise RequestError("bad_request", f"control `{key}` must be a number, got {json.dumps(v)}")
            i = m.COMMAND_FIELDS.index(key)
            if not math.isfinite(v) or not self.lo[i] <= v <= self.hi[i]:
                raise RequestError("out_of_range", f"control `{key}` = {v!r} is outside [{self.lo[i]!r}, {self.hi[i]!r}]")
        if self.trim is None:
            self.op_trim({"op": "trim", "speed_mps": 0.0})
        state = dict(self.trim["state"])
        for key, v in offsets.items():
            state[key] = state.get(key, 0.0) + float(v)
        lo, hi = ALTITUDE_LIMITS_M
        if not lo <= state["alt_m"] <= hi:
            raise RequestError("out_of_range", f"offset `alt_m` gives altitude {state['alt_m']!r} m, outside [{lo!r}, {hi!r}]")
        commands = list(self.trim["controls"])
        for key, v in controls.items():
            commands[m.COMMAND_FIELDS.index(key)] = float(v)
        try:
            # A fresh JSBSim: the run depends on nothing flown before it.
            self.plant.restart()
            self.plant.set_perturbation(perturbation)
            self.plant.set_commands(commands)
            self.plant.set_state(state)
        except m.PlantError as e:
            self.k = -1
            raise RequestError("sim_failure", str(e))
        self.k = 0
        return {"k": 0, "t_s": 0.0, "state": finite_or_null(self.plant.state())}

    def op_bench(self, req):
        check_fields(req, ("steps",))
        steps = number_in(req, "steps", BENCH_LIMITS, integer=True)
        if self.trim is None:
            self.op_trim({"op": "trim", "speed_mps": 0.0})
        self.k = -1
        run = self.plant.fdm.run
        t0 = time.perf_counter()
        for _ in range(steps):
            if not run():
                raise RequestError("sim_failure", "JSBSim run() returned false during bench")
        seconds = time.perf_counter() - t0
        return {"steps": steps, "seconds": seconds, "steps_per_s": steps / seconds if seconds > 0 else None}

    def op_wind(self, req):
        check_fields(req, ("u_mps", "w_mps"))
        u = number_in(req, "u_mps", WIND_LIMITS_MPS)
        w = number_in(req, "w_mps", WIND_LIMITS_MPS)
        return {"ned_mps": self.plant.set_wind_body(float(u), float(w))}

    def op_bye(self, req):
        check_fields(req, ())
        self.bye = True
        return {}


def error_reply(code, message, request_op):
    return (json.dumps({"op": "error", "ok": False, "code": code, "message": message,
                        "request_op": request_op}) + "\n").encode()


def strict_json(line):
    def no_constant(name):
        raise ValueError(f"{name} is not JSON")
    return json.loads(line, parse_constant=no_constant)


# --spin-us: how long the host polls its socket for the next request before
# sleeping in recv(). A lockstep client sends the next step a few tens of
# microseconds after the reply, and a process (or a virtual CPU) that has
# gone to sleep takes about as long again to be woken, on each side of every
# frame. The client asks for it when the host and the client each have a
# core (HostConfig::spin on the Rust side); by default the host sleeps at once.


class SpinReader:
    """Lines from a blocking socket whose receive times out after
    idle_timeout_s (SO_RCVTIMEO): poll for spin_s without blocking, then
    block in recv() itself. One system call per request when the request
    is there or the host sleeps at once, where a select() before the recv()
    cost a second one, and a refused non-blocking recv() a Python exception,
    on every frame."""

    def __init__(self, conn, idle_timeout_s, spin_s):
        self.conn = conn
        self.spin_s = spin_s
        self.buf = bytearray()
        conn.setblocking(True)
        whole = int(idle_timeout_s)
        micros = min(int((idle_timeout_s - whole) * 1e6), 999_999)
        conn.setsockopt(socket.SOL_SOCKET, socket.SO_RCVTIMEO, struct.pack("ll", whole, micros))

    def _recv(self):
        conn = self.conn
        if self.spin_s > 0.0:
            deadline = time.perf_counter() + self.spin_s
            while True:
                # Yield first: the host comes here right after a reply, and
                # the client takes longer than one poll to answer it, so a
                # poll first is a refused recv() (a Python exception, 2 us)
                # on every frame. The yield lets a client on this core run
                # at once (and returns at once when none waits).
                os.sched_yield()
                try:
                    return conn.recv(1 << 16, socket.MSG_DONTWAIT)
                except BlockingIOError:
                    if time.perf_counter() > deadline:
                        break
        try:
            return conn.recv(1 << 16)
        except BlockingIOError:  # SO_RCVTIMEO ran out: EAGAIN
            raise TimeoutError from None

    def _fill(self, n):
        """Reads until the buffer holds `n` bytes; False at EOF before."""
        while len(self.buf) < n:
            chunk = self._recv()
            if not chunk:
                return False
            self.buf += chunk
        return True

    def read_message(self, limit):
        """The next message: a whole frame, or a line as readline() gives it;
        b"" at EOF; what there is of a frame cut by EOF. FrameTooLong for a
        frame announcing more than MAX_LINE payload bytes."""
        if not self.buf:
            chunk = self._recv()
            if not chunk:
                return b""
            # The lockstep case: one whole frame per recv, no copying.
            if chunk[0] == step_frame.FRAME_MARK and len(chunk) >= step_frame.HEADER.size \
                    and len(chunk) == step_frame.HEADER.size + step_frame.HEADER.unpack_from(chunk)[2]:
                return chunk
            self.buf += chunk
        if self.buf[0] != step_frame.FRAME_MARK:
            return self.readline(limit)
        end = step_frame.HEADER.size
        if self._fill(end):
            announced = step_frame.HEADER.unpack_from(self.buf)[2]
            if announced > MAX_LINE:
                raise FrameTooLong(announced)
            end += announced
            self._fill(end)
        msg = bytes(self.buf[:end])
        del self.buf[:end]
        return msg

    def readline(self, limit):
        """The next line (with its newline), at most `limit` bytes, or b"" at EOF."""
        while True:
            end = self.buf.find(b"\n", 0, limit)
            if end >= 0:
                line = bytes(self.buf[: end + 1])
                del self.buf[: end + 1]
                return line
            if len(self.buf) >= limit:
                line = bytes(self.buf[:limit])
                del self.buf[:limit]
                return line
            chunk = self._recv()
            if not chunk:
                line = bytes(self.buf)
                self.buf.clear()
                return line
            self.buf += chunk


def serve(conn, session, idle_timeout_s, spin_s):
    """Request/reply loop on one connection; returns the process exit code."""
    rfile = SpinReader(conn, idle_timeout_s, spin_s)
    send = conn.sendall

    step_frame_of = session.step_frame
    while True:
        try:
            line = rfile.read_message(MAX_LINE + 1)
        except FrameTooLong as e:
            send(error_reply("bad_request", str(e), "s"))
            print(f"jsbsim_host: {e}; cannot read on, exiting", file=sys.stderr, flush=True)
            return EXIT_LOST_FRAMING
        except (socket.timeout, TimeoutError):
            print(f"jsbsim_host: no request for {idle_timeout_s} s, exiting", file=sys.stderr, flush=True)
            return EXIT_IDLE
        if not line:
            print("jsbsim_host: client closed the connection", file=sys.stderr, flush=True)
            return 0
        if line[0] != step_frame.FRAME_MARK and len(line) > MAX_LINE and not line.endswith(b"\n"):
            # Drop the rest of the over-long line before answering.
            while True:
                rest = rfile.readline(MAX_LINE)
                if not rest or rest.endswith(b"\n"):
                    break
            send(error_reply("bad_request", f"line longer than {MAX_LINE} bytes", None))
            continue
        request_op = None
        try:
            if line[0] == step_frame.FRAME_MARK:
                request_op = "s"
                send(step_frame_of(line))
                continue
            try:
                req = strict_json(line)
            except (ValueError, UnicodeDecodeError) as e:
                raise RequestError("bad_json", f"request is not JSON: {e}")
            if isinstance(req, dict) and isinstance(req.get("op"), str):
                request_op = req["op"]
            elif isinstance(req, list) and req and isinstance(req[0], str):
                request_op = req[0]
            reply = session.handle(req)
            send(reply)
            if session.bye:
                return 0
        except RequestError as e:
            send(error_reply(e.code, str(e), request_op))
            if request_op == "hello" and e.code == "bad_request":
                print(f"jsbsim_host: bad hello: {e}", file=sys.stderr, flush=True)
                return EXIT_BAD_HELLO
        except (BrokenPipeError, ConnectionResetError):
            print("jsbsim_host: client connection lost", file=sys.stderr, flush=True)
            return 0
        except Exception as e:  # a bug in the host: report it, keep serving
            traceback.print_exc(file=sys.stderr)
            send(error_reply("internal", f"{type(e).__name__}: {e}", request_op))


def parse_fault(text):
    mode, sep, frame = text.partition("@")
    if not sep or mode not in FAULT_MODES:
        raise argparse.ArgumentTypeError(f"--fault must be MODE@FRAME with MODE in {', '.join(FAULT_MODES)}, got {text!r}")
    try:
        k = int(frame)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--fault frame must be an integer, got {frame!r}")
    if k < 0:
        raise argparse.ArgumentTypeError(f"--fault frame must be >= 0, got {k}")
    return mode, k


def positive_float(text):
    v = float(text)
    if not math.isfinite(v) or v <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text!r}")
    return v


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    where = ap.add_mutually_exclusive_group(required=True)
    where.add_argument("--socket", help="Unix socket path (its directory must exist and be private)")
    where.add_argument("--tcp", type=int, metavar="PORT", help="TCP port on 127.0.0.1 (0: any free port)")
    ap.add_argument("--aircraft-dir", required=True)
    ap.add_argument("--aircraft", required=True)
    ap.add_argument("--dt", type=positive_float, required=True, help="frame length, s")
    ap.add_argument("--substeps", type=int, default=1, help="JSBSim steps per frame (JSBSim's dt = dt / substeps)")
    ap.add_argument("--profile", choices=("ideal", "realistic"), default="ideal", help="plant profile")
    ap.add_argument("--idle-timeout", type=positive_float, default=60.0, help="s without a request before exiting")
    ap.add_argument("--spin-us", type=float, default=0.0,
                    help="us to poll the socket for the next request before sleeping (0: sleep at once)")
    ap.add_argument("--fault", type=parse_fault, help="MODE@FRAME (tests only)")
    args = ap.parse_args(argv)

    from plant.jsbsim_plant import Plant, reserve_stdout

    # The protocol owns stdout; anything JSBSim's C++ code prints goes to stderr.
    proto_out = reserve_stdout()

    if args.substeps < 1:
        raise SystemExit(f"jsbsim_host: --substeps must be at least 1, got {args.substeps}")
    plant = Plant(args.aircraft_dir, args.aircraft, args.dt / args.substeps, args.profile, args.substeps)
    session = Session(plant, args.aircraft, args.fault, args.idle_timeout, args.dt)

    if args.socket is not None:
        server = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        server.bind(args.socket)
        address = "unix:" + args.socket
    else:
        if not 0 <= args.tcp <= 65535:
            raise SystemExit(f"jsbsim_host: --tcp port {args.tcp} is outside 0..65535")
        server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        server.bind(("127.0.0.1", args.tcp))
        address = "tcp:127.0.0.1:%d" % server.getsockname()[1]
    server.listen(1)
    server.settimeout(args.idle_timeout)
    proto_out.write(f"LISTENING {address}\n")
    proto_out.flush()
    try:
        conn, _ = server.accept()
    except (socket.timeout, TimeoutError):
        print(f"jsbsim_host: no client within {args.idle_timeout} s, exiting", file=sys.stderr, flush=True)
        return EXIT_IDLE
    finally:
        server.close()
        if args.socket is not None:
            try:
                os.unlink(args.socket)
            except OSError:
                pass
    if args.tcp is not None:
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    with conn:
        return serve(conn, session, args.idle_timeout, args.spin_us * 1e-6)


if __name__ == "__main__":
    try:
        code = main()
    except SystemExit:
        raise
    except BaseException as e:  # never die silently
        traceback.print_exc(file=sys.stderr)
        print(f"jsbsim_host: fatal: {type(e).__name__}: {e}", file=sys.stderr, flush=True)
        code = 1
    sys.stderr.flush()
    os._exit(code)
