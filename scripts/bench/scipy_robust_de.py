#!/usr/bin/env python3
"""The robust preset's design (`heli design --robust`) with scipy, for `heli bench design --robust`.

Same problem as DE-robust (`src/design/robust.rs`), read from the problem
file `heli bench design --robust` writes (format `heli-robust-problem-1`):
the design points' loop matrices as heli builds them (ZOH plant at the
preset's rate, servo states, int_u, the delay line, the perturbation
channel E_d, H_d and the noise entry J, sigma), so both solvers see the
same numbers. Per candidate gain K (m x n_k, row-major), exactly as heli:

- the closed loop A_cl = A0 - G K S at every point;
- constraint: the region violation of the z-plane poles summed over the
  points (wedge with the speed band, `control::region`), ranked by
  `region_rank` behind every noise excess; inside the region, the noise
  excess sum_points sum_i max(0, rms_i - bound) (`design::noise`, by
  `scipy.linalg.solve_discrete_lyapunov`);
- objective: -min_points r_d, the discrete stability radius over the unit
  circle by the same bilinear level set as `control::dhinf` (numpy
  eigenvalues and SVDs).

DE settings as heli's: DE/rand/1/bin, Np, F, CR and generations from the
file, generation-synchronous updating (`updating='deferred'`, required by
`workers`), no polishing, uniform random initial population of exactly Np
vectors (`init` array), no early stop (`tol=0`, `atol=0`), seed from the
file. scipy compares a single scalar constraint by Lampinen's rules, which
on one scalar are heli's feasibility rules (Deb).

What differs, by construction:
- the random streams (numpy's PCG64 seeded with the same seed, heli's
  ChaCha8), so the two runs search differently and end at different gains;
- scipy evaluates the constraint serially in the calling process
  (`_calculate_population_feasibilities`, scipy 1.17.1) and only the
  objective on the `workers` processes; heli evaluates everything on its
  threads;
- scipy has no early rejection: every feasible trial gets its exact r_d.

Prints one JSON object: seconds, evaluations (Np x (generations + 1), as
heli counts them), objective_calls (scipy's nfev), rd (the best's smallest
r_d), the gain, feasible, versions.
"""

import argparse
import json
import sys
import time

import numpy as np
import scipy
from scipy.linalg import solve_discrete_lyapunov
from scipy.optimize import NonlinearConstraint, differential_evolution

FORMAT = "heli-robust-problem-1"
# `control::hinf::HINF_REL_TOL`, `control::dhinf::D_MARGIN`, `AXIS_TOL`,
# `HINF_MAX_STEPS`: the level set's tolerances, as heli's.
HINF_REL_TOL = 5e-13
D_MARGIN = 1e-7
AXIS_TOL = 1e-8
HINF_MAX_STEPS = 50


def load_problem(path):
    with open(path) as f:
        p = json.load(f)
    if p.get("format") != FORMAT:
        raise SystemExit(f"{path}: format {p.get('format')!r}, expected {FORMAT!r}")
    points = []
    for q in p["points"]:
        points.append(
            {
                "name": q["name"],
                "dt_s": float(q["dt_s"]),
                "n_k": int(q["n_k"]),
                "a0": np.array(q["a0"], dtype=float),
                "g": np.array(q["g"], dtype=float),
                "e": np.array(q["e"], dtype=float),
                "h": np.array(q["h"], dtype=float),
                "j": np.array(q["j"], dtype=float),
                "sigma": np.array(q["sigma"], dtype=float),
            }
        )
    p["points"] = points
    return p


def closed_loop(point, k):
    acl = point["a0"].copy()
    acl[:, : point["n_k"]] -= point["g"] @ k
    return acl


def region_violation(poles, dt_s, wedge, deadbeat_radius):
    """`Wedge::check_discrete`: the violation of z-plane poles."""
    zeta, rho, omega_max = wedge["zeta"], wedge["rho"], wedge["omega_max_radps"]
    total = 0.0
    for z in poles:
        mag = max(abs(z), sys.float_info.min)
        s = complex(np.log(mag) / dt_s, np.arctan2(z.imag, z.real) / dt_s)
        speed = 0.0 if abs(z) <= deadbeat_radius else abs(s.imag)
        s_mag = abs(s)
        damping = 0.0 if s_mag == 0.0 else -s.real / s_mag
        total += max(0.0, s.real - rho) + max(0.0, zeta - damping) * s_mag
        total += max(0.0, speed - omega_max)
    return total


def noise_rates(point, acl, k):
    """`design::noise::noise_rate_rms`: RMS command rate per input (rad/s)."""
    sigma = np.diag(point["sigma"])
    k_sigma = k @ sigma
    b_w = point["j"] @ sigma - point["g"] @ k_sigma
    p = solve_discrete_lyapunov(acl, b_w @ b_w.T)
    ks = np.zeros((k.shape[0], acl.shape[0]))
    ks[:, : point["n_k"]] = k
    m = -(ks @ acl - ks)
    n = k_sigma - ks @ b_w
    cov = m @ p @ m.T + n @ n.T + k_sigma @ k_sigma.T
    return np.sqrt(np.maximum(np.diag(cov), 0.0)) / point["dt_s"]


def sigma_max(m):
    return np.linalg.svd(m, compute_uv=False)[0] if m.size else 0.0


def dhinf_norm(a, e, h):
    """`control::dhinf`: sup over the unit circle of sigma_max(H (zI - A)^-1 E);
    inf when A is not Schur."""
    n = a.shape[0]
    poles = np.linalg.eigvals(a)
    if np.max(np.abs(poles)) >= 1.0:
        return np.inf
    eye = np.eye(n)
    mm = np.linalg.inv(eye + a)
    ac = mm @ (a - eye)
    b = mm @ e
    c = 2.0 * h @ mm
    d = -(h @ b)
    d_gain = sigma_max(d)

    def gain(w):
        if np.isinf(w):
            return d_gain
        x = np.linalg.solve(1j * w * eye - ac, b)
        return np.sqrt(1.0 + w * w) * sigma_max(h @ x)

    def crossings(level):
        p, q = b.shape[1], c.shape[0]
        g2 = level * level
        r_inv = np.linalg.inv(d.T @ d - g2 * np.eye(p))
        s_inv = np.linalg.inv(d @ d.T - g2 * np.eye(q))
        br = b @ r_inv
        ham = np.block(
            [
                [ac - br @ d.T @ c, -level * br @ b.T],
                [level * c.T @ s_inv @ c, -ac.T + c.T @ d @ br.T],
            ]
        )
        ev = np.linalg.eigvals(ham)
        radius = np.max(np.abs(ev))
        on_axis = (ev.imag >= 0.0) & (np.abs(ev.real) <= AXIS_TOL * radius)
        return np.sort(ev.imag[on_axis])

    starts = [0.0, np.inf]
    starts += [np.tan(0.5 * abs(np.arctan2(z.imag, z.real))) for z in poles]
    starts += [np.tan(0.5 * np.pi * k / (2 * n + 2)) for k in range(1, 2 * n + 2)]
    best = 0.0
    for w in starts:
        best = max(best, gain(w))
    if best == 0.0:
        return 0.0
    floor = d_gain * (1.0 + D_MARGIN)
    for _ in range(HINF_MAX_STEPS):
        level = max(best * (1.0 + 2.0 * HINF_REL_TOL), floor)
        freqs = crossings(level)
        improved = False
        for lo, hi in zip(freqs[:-1], freqs[1:]):
            g = gain(0.5 * (lo + hi))
            if g > best:
                improved |= g > level
                best = g
        if not improved:
            return best
    raise RuntimeError("discrete H-infinity level set did not converge")


def gain_of(x, problem):
    m = problem["points"][0]["g"].shape[1]
    return np.asarray(x, dtype=float).reshape(m, -1)


def constraint(x, problem):
    """The total violation heli's `RobustProblem` gives an infeasible K."""
    k = gain_of(x, problem)
    violation = 0.0
    for point in problem["points"]:
        poles = np.linalg.eigvals(closed_loop(point, k))
        violation += region_violation(
            poles, point["dt_s"], problem["wedge"], problem["deadbeat_radius"]
        )
    if violation > 0.0:
        return problem["region_rank"] + violation
    excess = 0.0
    for point in problem["points"]:
        rates = noise_rates(point, closed_loop(point, k), k)
        excess += float(np.sum(np.maximum(rates - problem["max_noise_rate_radps"], 0.0)))
    return excess


def objective(x, problem):
    """-min over the points of r_d (a feasible K: every loop is Schur)."""
    k = gain_of(x, problem)
    worst = np.inf
    for point in problem["points"]:
        norm = dhinf_norm(closed_loop(point, k), point["e"], point["h"])
        worst = min(worst, 0.0 if np.isinf(norm) else (np.inf if norm == 0.0 else 1.0 / norm))
    return -worst


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--problem", required=True, help="problem file from heli bench design --robust")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    problem = load_problem(args.problem)
    de = problem["de"]
    dim = problem["points"][0]["g"].shape[1] * problem["points"][0]["n_k"]
    bound = problem["bound"]
    rng = np.random.default_rng(de["seed"])
    init = rng.uniform(-bound, bound, size=(de["np"], dim))
    start = time.perf_counter()
    res = differential_evolution(
        objective,
        bounds=[(-bound, bound)] * dim,
        args=(problem,),
        strategy="rand1bin",
        maxiter=de["generations"],
        init=init,
        mutation=de["f"],
        recombination=de["cr"],
        updating="deferred",
        workers=args.workers,
        polish=False,
        tol=0.0,
        atol=0.0,
        constraints=NonlinearConstraint(lambda x: constraint(x, problem), -np.inf, 0.0),
        seed=de["seed"],
    )
    seconds = time.perf_counter() - start
    feasible = constraint(res.x, problem) == 0.0
    print(
        json.dumps(
            {
                "seconds": seconds,
                # Candidates judged, as heli counts them (Np per generation
                # and the initial population); scipy's nfev counts only the
                # objective's calls (the feasible trials).
                "evaluations": int(de["np"]) * (int(res.nit) + 1),
                "objective_calls": int(res.nfev),
                "generations": int(res.nit),
                "population": int(de["np"]),
                "workers": args.workers,
                "feasible": bool(feasible),
                "rd": -float(res.fun) if feasible else None,
                "k": gain_of(res.x, problem).tolist(),
                "scipy": scipy.__version__,
                "numpy": np.__version__,
                "python": sys.version.split()[0],
            }
        )
    )


if __name__ == "__main__":
    main()
