"""Lockstep throughput of the JSBSim host, measured from a Python client.

Starts scripts/jsbsim_host.py on a Unix socket in a private temporary
directory (or TCP with --tcp), trims at --speed-mps, resets, then times
--frames lockstep steps holding the trim controls, and asks the host for its
bare fdm.run() rate (`bench` op). Prints one JSON object:

    {"frames": N, "seconds": S, "frames_per_s": R, "bare_steps_per_s": B,
     "bare_us_per_step": U, "transport": "unix"|"tcp"}

The Python client costs about as much per frame as the host, so the figure
is a lower bound for the Rust client.

    python scripts/plant/bench_client.py [--frames 50000] [--tcp]
"""

import argparse
import json
import os
import socket
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from plant.step_frame import pack_request, read_frame, unpack_reply  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
HOST = os.path.join(ROOT, "scripts", "jsbsim_host.py")


class HostClient:
    """A minimal heli-link client: starts the host and talks to it."""

    def __init__(self, tcp=False, dt_s=0.001, extra_args=(), python=sys.executable):
        self.tmp = tempfile.TemporaryDirectory(prefix="heli-host-")
        os.chmod(self.tmp.name, 0o700)
        where = ["--tcp", "0"] if tcp else ["--socket", os.path.join(self.tmp.name, "host.sock")]
        self.proc = subprocess.Popen(
            [python, HOST, *where, "--aircraft-dir", os.path.join(ROOT, "aircraft"),
             "--aircraft", "xcell60", "--dt", repr(dt_s), "--idle-timeout", "30", *extra_args],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        line = self.proc.stdout.readline().decode().strip()
        if not line.startswith("LISTENING "):
            raise RuntimeError(f"host did not start: {line!r} {self.proc.stderr.read().decode()}")
        address = line.split(" ", 1)[1]
        if address.startswith("unix:"):
            self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
            self.sock.connect(address[5:])
        else:
            host, port = address[4:].rsplit(":", 1)
            self.sock = socket.create_connection((host, int(port)))
            self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.sock.settimeout(30)
        self.rfile = self.sock.makefile("rb")

    def request(self, obj):
        self.sock.sendall((json.dumps(obj) + "\n").encode())
        reply = json.loads(self.rfile.readline())
        if not (isinstance(reply, dict) and reply.get("ok") is True):
            raise RuntimeError(f"host error: {reply}")
        return reply

    def raw(self, line):
        """Send one raw line, return the raw reply line."""
        self.sock.sendall(line)
        return self.rfile.readline()

    def raw_step(self, frame):
        """Send one raw step frame, return the raw reply (a frame, or an error line)."""
        self.sock.sendall(frame)
        return read_frame(self.rfile)

    def close(self):
        try:
            self.request({"op": "bye"})
        finally:
            self.sock.close()
            code = self.proc.wait(10)
            self.tmp.cleanup()
        return code


def main():
    ap = argparse.ArgumentParser(description="heli-link host lockstep benchmark")
    ap.add_argument("--frames", type=int, default=50000)
    ap.add_argument("--speed-mps", type=float, default=4.4704)
    ap.add_argument("--tcp", action="store_true")
    args = ap.parse_args()
    client = HostClient(tcp=args.tcp)
    client.request({"op": "hello", "protocol": 4, "client": "bench_client"})
    trim = client.request({"op": "trim", "speed_mps": args.speed_mps})
    c = list(trim["controls"].values())
    bare = client.request({"op": "bench", "steps": 20000})
    client.request({"op": "reset"})
    send, rfile = client.sock.sendall, client.rfile
    t0 = time.perf_counter()
    for k in range(args.frames):
        send(pack_request(k, c))
        read_frame(rfile)
    seconds = time.perf_counter() - t0
    last_k, _, _ = unpack_reply(client.raw_step(pack_request(args.frames, c)))
    if last_k != args.frames + 1:
        raise RuntimeError(f"lost lockstep: frame {last_k}")
    client.close()
    print(json.dumps({
        "frames": args.frames,
        "seconds": seconds,
        "frames_per_s": args.frames / seconds,
        "bare_steps_per_s": bare["steps_per_s"],
        "bare_us_per_step": 1e6 / bare["steps_per_s"],
        "transport": "tcp" if args.tcp else "unix",
    }))


if __name__ == "__main__":
    main()
