"""Protocol conformance checks of scripts/jsbsim_host.py (heli-link v4).

Starts the host several times (Unix socket and TCP, with and without
--fault) and checks the behaviour the protocol promises: the single
LISTENING line on stdout, the error codes and that the connection stays
usable after them, the hello rule, frame counting, the 1 MiB line limit,
the idle timeout, the exit codes and the five fault modes. Prints one JSON
object {"checks": [{"name", "ok", "detail"}], "failed": N}.

    python scripts/plant/host_check.py
"""

import json
import math
import os
import socket
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from plant.bench_client import HostClient  # noqa: E402
from plant.step_frame import HEADER, pack_request, unpack_reply  # noqa: E402

HELLO = {"op": "hello", "protocol": 4, "client": "host_check"}
EXIT_BAD_HELLO, EXIT_IDLE, EXIT_LOST_FRAMING, EXIT_FAULT = 2, 3, 4, 17
NAN, INF = float("nan"), float("inf")

checks = []


def check(name, ok, detail=""):
    checks.append({"name": name, "ok": bool(ok), "detail": detail})


def send(client, obj_or_line):
    line = obj_or_line if isinstance(obj_or_line, bytes) else (json.dumps(obj_or_line) + "\n").encode()
    return client.raw(line)


def error_code(reply_line):
    try:
        reply = json.loads(reply_line)
    except ValueError:
        return None
    return reply.get("code") if isinstance(reply, dict) and reply.get("op") == "error" else None


def step(client, k, c):
    return client.raw_step(pack_request(k, c))


def reply_of(frame):
    """(k, t_s, state) of a reply frame, or None if it is not one."""
    try:
        return unpack_reply(frame)
    except ValueError:
        return None


def check_session(tcp):
    tag = "tcp" if tcp else "unix"
    c = HostClient(tcp=tcp)
    check(f"{tag}: request before hello is bad_state", error_code(send(c, {"op": "trim", "speed_mps": 1.0})) == "bad_state")
    hello = json.loads(send(c, HELLO))
    check(f"{tag}: hello lists the ten leading state fields",
          hello.get("ok") and hello["state_fields"][:10] == ["u_mps", "v_mps", "w_mps", "p_radps", "q_radps", "r_radps",
                                                             "phi_rad", "theta_rad", "psi_rad", "a1_rad"], str(hello)[:200])
    check(f"{tag}: second hello is bad_state", error_code(send(c, HELLO)) == "bad_state")
    check(f"{tag}: not JSON is bad_json", error_code(send(c, b"{not json\n")) == "bad_json")
    check(f"{tag}: NaN literal is bad_json", error_code(send(c, b'["s",0,NaN,0,0,0]\n')) == "bad_json")
    check(f"{tag}: a step as a JSON array (v3) is bad_request", error_code(send(c, b'["s",0,0.1,0,0,0]\n')) == "bad_request")
    check(f"{tag}: unknown op is bad_request", error_code(send(c, {"op": "fly"})) == "bad_request")
    check(f"{tag}: extra field is bad_request", error_code(send(c, {"op": "bye", "now": True})) == "bad_request")
    check(f"{tag}: missing field is bad_request", error_code(send(c, {"op": "trim"})) == "bad_request")
    check(f"{tag}: wrong type is bad_request", error_code(send(c, {"op": "trim", "speed_mps": "4"})) == "bad_request")
    r = send(c, {"op": "trim", "speed_mps": 99.0})
    check(f"{tag}: trim speed out of range names the field", error_code(r) == "out_of_range" and b"speed_mps" in r, r.decode()[:200])
    check(f"{tag}: linearize before trim is bad_state", error_code(send(c, {"op": "linearize"})) == "bad_state")
    check(f"{tag}: step before reset is bad_state", error_code(step(c, 0, [0.08, 0, 0, -0.1])) == "bad_state")
    long_line = b'{"op":"bye","pad":"' + b"x" * (1 << 20) + b'"}\n'
    check(f"{tag}: line over 1 MiB is bad_request", error_code(send(c, long_line)) == "bad_request")
    trim = json.loads(send(c, {"op": "trim", "speed_mps": 4.4704}))
    check(f"{tag}: trim converges", trim.get("ok") and trim["residual"] <= 1e-6, str(trim.get("residual")))
    u = list(trim["controls"].values())
    r = send(c, {"op": "reset", "offsets": {"vt_mps": 1.0}})
    check(f"{tag}: reset with a derived field is bad_request", error_code(r) == "bad_request")
    r = send(c, {"op": "reset", "offsets": {"rotor_rpm": 10.0}})
    check(f"{tag}: rotor speed offset on the ideal profile is bad_request", error_code(r) == "bad_request")
    r = send(c, {"op": "reset", "perturbation": {"mass": 1.0}})
    check(f"{tag}: unknown perturbation key is bad_request", error_code(r) == "bad_request")
    r = send(c, {"op": "reset", "perturbation": {"servo_lag_scale": 10.0}})
    check(f"{tag}: perturbation out of range names the field", error_code(r) == "out_of_range" and b"servo_lag_scale" in r,
          r.decode()[:200])
    reset = json.loads(send(c, {"op": "reset", "offsets": {"u_mps": 2.2352, "w_mps": 2.2352}}))
    check(f"{tag}: reset applies offsets", reset.get("ok") and abs(reset["state"][0] - trim["state"][0] - 2.2352) < 1e-9,
          str(reset.get("state", [])[:3]))
    reply = reply_of(step(c, 0, u))
    check(f"{tag}: step replies frame 1", reply is not None and reply[0] == 1 and len(reply[2]) == len(hello["state_fields"]),
          str(reply)[:200])
    check(f"{tag}: wrong k is bad_state", error_code(step(c, 5, u)) == "bad_state")
    r = step(c, 1, [1.0] + u[1:])
    check(f"{tag}: command out of range names the field", error_code(r) == "out_of_range" and b"delta_coll_rad" in r)
    for bad in (NAN, INF):
        r = step(c, 1, u[:2] + [bad] + u[3:])
        check(f"{tag}: {bad} command is out_of_range and named", error_code(r) == "out_of_range" and b"delta_lat_rad" in r)
    short = pack_request(1, u)[:-8]
    short = short[:2] + HEADER.pack(0, 0x73, len(short) - HEADER.size)[2:] + short[HEADER.size:]
    check(f"{tag}: a step frame of the wrong length is bad_request", error_code(c.raw_step(short)) == "bad_request")
    kind = b"\x00S" + pack_request(1, u)[2:]
    check(f"{tag}: a frame of the wrong kind is bad_request", error_code(c.raw_step(kind)) == "bad_request")
    reply = reply_of(step(c, 1, u))
    check(f"{tag}: connection usable after errors", reply is not None and reply[0] == 2)
    bench = json.loads(send(c, {"op": "bench", "steps": 1000}))
    check(f"{tag}: bench reports a rate", bench.get("ok") and bench["steps_per_s"] > 0)
    lin = json.loads(send(c, {"op": "linearize"}))
    names = [s["name"] for s in lin.get("states", [])]
    check(f"{tag}: linearize returns the full model", lin.get("ok") and names[:8] == ["u", "v", "w", "p", "q", "r", "phi", "theta"]
          and "a1" in names and len(lin["a"]) == len(names) and len(lin["b"][0]) == 4)
    code = c.close()
    check(f"{tag}: bye exits 0", code == 0, f"exit code {code}")
    rest = c.proc.stdout.read()
    check(f"{tag}: nothing but LISTENING on stdout", rest == b"", repr(rest[:200]))


def ready_client(extra_args):
    c = HostClient(extra_args=extra_args)
    send(c, HELLO)
    trim = json.loads(send(c, {"op": "trim", "speed_mps": 0.0}))
    send(c, {"op": "reset"})
    return c, list(trim["controls"].values())


def check_faults():
    c, u = ready_client(["--fault", "exit@3"])
    for k in range(3):
        step(c, k, u)
    c.sock.sendall(pack_request(3, u))
    reply = c.rfile.readline()
    code = c.proc.wait(10)
    check("fault exit: no reply, exit code 17", reply == b"" and code == EXIT_FAULT, f"reply {reply!r}, code {code}")

    c, u = ready_client(["--fault", "garbage@2"])
    step(c, 0, u)
    step(c, 1, u)
    garbage = step(c, 2, u)
    after = reply_of(step(c, 2, u))
    check("fault garbage: one non-JSON line, then carries on", error_code(garbage) is None and garbage.endswith(b"\n")
          and reply_of(garbage) is None and after is not None and after[0] == 3, f"{garbage!r} then {after}")
    c.close()

    c, u = ready_client(["--fault", "nan@1"])
    first, second, third = (reply_of(step(c, k, u))[2] for k in range(3))
    check("fault nan: states become NaN from the frame on", all(v == v for v in first)
          and all(v != v for v in second + third))
    c.close()

    c, u = ready_client(["--fault", "inf@1"])
    states = [reply_of(step(c, k, u))[2] for k in range(3)]
    check("fault inf: one reply carries an infinity, once", states[1][0] == INF
          and all(math.isfinite(v) for v in states[0] + states[1][1:] + states[2]), str([x[:2] for x in states]))
    c.close()

    c, u = ready_client(["--fault", "hang@1", "--idle-timeout", "1"])
    step(c, 0, u)
    c.sock.sendall(pack_request(1, u))
    t0 = time.perf_counter()
    c.sock.settimeout(10)
    try:
        reply = c.rfile.readline()
    except socket.timeout:
        reply = b"<timeout>"
    code = c.proc.wait(10)
    check("fault hang: no reply, exits by itself", reply == b"" and code == EXIT_IDLE,
          f"reply {reply!r}, code {code}, after {time.perf_counter() - t0:.1f} s")


def check_process_rules():
    c = HostClient(extra_args=["--idle-timeout", "1"])
    send(c, HELLO)
    t0 = time.perf_counter()
    code = c.proc.wait(10)
    check("idle timeout: exits 3 without requests", code == EXIT_IDLE, f"code {code} after {time.perf_counter() - t0:.1f} s")

    c = HostClient()
    r = send(c, {"op": "hello", "protocol": 99, "client": "x"})
    code = c.proc.wait(10)
    check("bad hello: bad_request and exit 2", error_code(r) == "bad_request" and code == EXIT_BAD_HELLO, f"code {code}")

    c = HostClient()
    send(c, HELLO)
    r = c.raw(HEADER.pack(0, 0x73, (1 << 20) + 1))
    code = c.proc.wait(10)
    check("frame over 1 MiB: bad_request and exit 4", error_code(r) == "bad_request" and code == EXIT_LOST_FRAMING,
          f"{r!r}, code {code}")

    c = HostClient()
    send(c, HELLO)
    c.rfile.close()
    c.sock.close()
    code = c.proc.wait(10)
    check("client EOF: exit 0", code == 0, f"code {code}")


def main():
    check_session(tcp=False)
    check_session(tcp=True)
    check_faults()
    check_process_rules()
    failed = sum(1 for c in checks if not c["ok"])
    print(json.dumps({"checks": checks, "failed": failed}, indent=1))


if __name__ == "__main__":
    main()
