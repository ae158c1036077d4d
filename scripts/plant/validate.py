"""Plant-side validation: trim, drift, linear-vs-nonlinear agreement, a1 lag.

Runs the X-Cell plant in-process (the same Plant, trim and linearize code the
host uses) and prints one JSON object:

- "speeds": per operating point (4, 10, 16 mph, then 4, 10, 16 m/s):
  trim residual (max |body acceleration|, m/s^2 and rad/s^2), iterations and
  seconds; the linearization time; `drift_5s`: max |u - u_trim| and
  |w - w_trim| (m/s) over 5 s holding the trim controls; `a1_tau_s`
  = -1/A[a1][a1]; `eigenvalues` of the full A; and `nrmse` for two inputs,
  a collective step and a longitudinal-cyclic doublet (DOUBLET_HALF_S up,
  DOUBLET_HALF_S down), over 2 s, at each amplitude of AMPLITUDES_DEG.
- "sweep": trim success and residual from 0 to 20 m/s (robustness).

NRMSE (per state i): RMS over the 2 s of (x_lin_i - x_nl_i), divided by the
range max(x_nl_i) - min(x_nl_i) of the nonlinear response (both as
deviations from trim). For each run the output gives
- `lon_max`: the maximum over the longitudinal states u w q theta a1 of the
  full 10-state model's response (the states the design study uses; this is
  the figure the 5 % threshold applies to, at NOMINAL_AMPLITUDE_DEG);
- `all_max` and `all_worst`: the maximum over every state the input excites
  (range at least EXCITED_FRACTION of the largest range among the states of
  the same unit; a state that barely moves has a meaningless normalized
  error), and which state it is;
- `lon5_max`: the same as `lon_max` for the extracted 5-state model
  [u w q theta a1] x [delta_coll delta_lon] (reported, no threshold: it drops
  the lateral coupling by design);
- `states` (nominal amplitude only): every state's NRMSE and range.
The amplitude sweep separates nonlinearity (the error halves with the
amplitude) from model mismatch (a floor that stays).

The linear model is simulated exactly (zero-order hold, matrix exponential)
with its input delayed by one frame, which is how the host applies commands
to the rigid body (see jsbsim_plant).

    python scripts/plant/validate.py [--write-models]

--write-models also writes aircraft/xcell60/linear/jsbsim-{4,10,16}mph.json
(the longitudinal model in the heli-linear-model/1 format).
"""

import argparse
import json
import math
import os
import sys
import time

import numpy as np
from scipy.linalg import expm

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from plant.jsbsim_plant import STATE_NAMES, Plant, reserve_stdout  # noqa: E402
from plant.linearize import STATES, linearize  # noqa: E402
from plant.trim import trim  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
MPH = 0.44704  # m/s per mph
DT_S = 0.001
HOLD_S = 5.0
RESPONSE_S = 2.0
# Input amplitudes (deg, both inputs); the threshold is checked at the nominal one.
AMPLITUDES_DEG = (0.1, 0.05, 0.025)
NOMINAL_AMPLITUDE_DEG = 0.025
DOUBLET_HALF_S = 0.5
EXCITED_FRACTION = 0.01
LON_STATES = ("u", "w", "q", "theta", "a1")
LON_INPUTS = (0, 1)  # delta_coll, delta_lon
NAMES = [s[0] for s in STATES]
STATE_INDEX = [STATE_NAMES.index(s[2]) for s in STATES]
UNITS = [s[1] for s in STATES]


def simulate_nonlinear(plant, tr, inputs):
    """Reset to trim, apply `inputs` (frames x 4 deviations); returns the
    state deviations (frames+1 x 10, linearization state order)."""
    u0 = np.array(tr["controls"])
    plant.set_commands(u0)
    plant.set_state(tr["state"])
    x0 = np.array(plant.state())[STATE_INDEX]
    out = [np.zeros(len(STATES))]
    for du in inputs:
        c = u0 + du
        if not plant.step(*c):
            raise RuntimeError("JSBSim run() failed during the validation run")
        out.append(np.array(plant.state())[STATE_INDEX] - x0)
    return np.array(out)


def simulate_linear(a, b, inputs):
    """Exact ZOH discretization, input delayed by one frame."""
    n, m = b.shape
    big = np.zeros((n + m, n + m))
    big[:n, :n] = a
    big[:n, n:] = b
    e = expm(big * DT_S)
    phi, gam = e[:n, :n], e[:n, n:]
    x = np.zeros(n)
    out = [x]
    previous = np.zeros(m)
    for du in inputs:
        x = phi @ x + gam @ previous
        previous = du
        out.append(x)
    return np.array(out)


def nrmse(lin, nl, names, units):
    """Per-state NRMSE (see the module doc) and which states are excited."""
    ranges = nl.max(axis=0) - nl.min(axis=0)
    largest = {}
    for i, unit in enumerate(units):
        largest[unit] = max(largest.get(unit, 0.0), ranges[i])
    per_state = {}
    for i, name in enumerate(names):
        rms = float(np.sqrt(np.mean((lin[:, i] - nl[:, i]) ** 2)))
        excited = ranges[i] > 0 and ranges[i] >= EXCITED_FRACTION * largest[units[i]]
        per_state[name] = {"nrmse": rms / ranges[i] if ranges[i] > 0 else None,
                           "range": float(ranges[i]), "excited": bool(excited)}
    return per_state


def summarize(full, lon5):
    lon_max = max(full[s]["nrmse"] for s in LON_STATES if full[s]["excited"])
    worst = max((v["nrmse"], k) for k, v in full.items() if v["excited"])
    return {"lon_max": lon_max, "all_max": worst[0], "all_worst": worst[1],
            "lon5_max": max(lon5[s]["nrmse"] for s in LON_STATES if lon5[s]["excited"])}


def input_history(kind, amplitude_rad):
    frames = int(round(RESPONSE_S / DT_S))
    du = np.zeros((frames, 4))
    if kind == "collective_step":
        du[:, 0] = amplitude_rad
    else:
        half = int(round(DOUBLET_HALF_S / DT_S))
        du[:half, 1] = amplitude_rad
        du[half:2 * half, 1] = -amplitude_rad
    return du


def drift(plant, tr):
    frames = int(round(HOLD_S / DT_S))
    dev = simulate_nonlinear(plant, tr, np.zeros((frames, 4)))
    return {"u_mps": float(np.max(np.abs(dev[:, NAMES.index("u")]))),
            "w_mps": float(np.max(np.abs(dev[:, NAMES.index("w")])))}


def lon_model(lin):
    si = [NAMES.index(s) for s in LON_STATES]
    a = np.array(lin["a"])[np.ix_(si, si)]
    b = np.array(lin["b"])[np.ix_(si, list(LON_INPUTS))]
    return si, a, b


def write_model(lin, speed, unit, name):
    si, a, b = lon_model(lin)
    model = {
        "format": "heli-linear-model/1",
        "name": name,
        "source": "JSBSim 1.3.3 X-Cell 60SE (aircraft/xcell60), central-difference linearization "
                  "about the level-flight trim (scripts/plant/validate.py --write-models)",
        "operating_point": {"speed": speed, "unit": unit, "altitude_m": 100.0},
        "states": [lin["states"][i] for i in si],
        "inputs": [lin["inputs"][j] for j in LON_INPUTS],
        "a": a.tolist(),
        "b": b.tolist(),
        "trim": {"x": [lin["x_trim"][i] for i in si], "u": [lin["u_trim"][j] for j in LON_INPUTS]},
        "notes": "Longitudinal block of the 10-state model; the lateral coupling is dropped. "
                 "Inflow quasi-steady. a1 > 0 is the disc tilted aft; delta_lon > 0 tilts it aft.",
    }
    path = os.path.join(ROOT, "aircraft", "xcell60", "linear", name + ".json")
    with open(path, "w") as f:
        json.dump(model, f, indent=2)
        f.write("\n")


def validate_point(plant, speed_mps, label, write):
    tr = trim(plant, speed_mps)
    lin = linearize(plant, tr)
    a, b = np.array(lin["a"]), np.array(lin["b"])
    result = {
        "speed_mps": speed_mps,
        "trim_residual": tr["residual"],
        "trim_iterations": tr["iterations"],
        "trim_seconds": tr["seconds"],
        "linearize_seconds": lin["seconds"],
        "a1_tau_s": -1.0 / a[NAMES.index("a1"), NAMES.index("a1")],
        "eigenvalues": [[float(e.real), float(e.imag)] for e in np.linalg.eigvals(a)],
        "drift_5s": drift(plant, tr),
        "nrmse": {},
    }
    si, a5, b5 = lon_model(lin)
    for kind in ("collective_step", "lon_doublet"):
        runs = {}
        for amplitude_deg in AMPLITUDES_DEG:
            du = input_history(kind, math.radians(amplitude_deg))
            nl = simulate_nonlinear(plant, tr, du)
            full = nrmse(simulate_linear(a, b, du), nl, NAMES, UNITS)
            lon5 = nrmse(simulate_linear(a5, b5, du[:, list(LON_INPUTS)]), nl[:, si],
                         list(LON_STATES), [UNITS[i] for i in si])
            run = summarize(full, lon5)
            if amplitude_deg == NOMINAL_AMPLITUDE_DEG:
                run["states"] = full
            runs[repr(amplitude_deg)] = run
        result["nrmse"][kind] = runs
    if write and label is not None:
        write_model(lin, *label)
    return result


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--write-models", action="store_true")
    args = ap.parse_args()
    out = reserve_stdout()
    plant = Plant(os.path.join(ROOT, "aircraft"), "xcell60", DT_S)
    points = [(f"{v}mph", v * MPH, (v, "mph", f"jsbsim-{v}mph")) for v in (4, 10, 16)]
    points += [(f"{v}m/s", float(v), None) for v in (4, 10, 16)]
    report = {"dt_s": DT_S,
              "nrmse_definition": "RMS(x_lin - x_nl) / (max - min of x_nl), per state, deviations from trim",
              "amplitudes_deg": list(AMPLITUDES_DEG), "nominal_amplitude_deg": NOMINAL_AMPLITUDE_DEG,
              "speeds": {}, "sweep": []}
    for key, speed, label in points:
        report["speeds"][key] = validate_point(plant, speed, label, args.write_models)
    for v in range(0, 21, 2):
        t0 = time.perf_counter()
        try:
            tr = trim(plant, float(v))
            report["sweep"].append({"speed_mps": v, "ok": True, "residual": tr["residual"],
                                    "theta_rad": tr["theta_rad"], "seconds": tr["seconds"]})
        except Exception as e:  # report, never crash the sweep
            report["sweep"].append({"speed_mps": v, "ok": False, "error": str(e),
                                    "seconds": time.perf_counter() - t0})
    out.write(json.dumps(report, indent=1) + "\n")
    out.flush()


if __name__ == "__main__":
    main()
