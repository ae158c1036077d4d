#!/usr/bin/env python3
"""The paper's DE design run with scipy, for `heli bench design` to compare against.

Same problem as `heli design` (paper Table I): minimize -r_c(A - B K, I, I)
subject to every closed-loop pole in the wedge (zeta = 0.7, rho = -1), every
gain in [-10, 10]; same DE settings (Table II): DE/rand/1/bin, Np = 100,
F = 0.5, CR = 0.9, 200 generations, generation-synchronous updating
(`updating='deferred'`), no polishing, random initialization, no early stop
(`tol=0`, `atol=0`). scipy handles the constraint by Lampinen's feasibility
rules, as heli does, and skips the objective for infeasible trials.

The objective is plain numpy: poles by `numpy.linalg.eigvals`, the H-infinity
norm by the Boyd-Balakrishnan level-set iteration on the Hamiltonian (the
same algorithm heli uses), sigma_max by `numpy.linalg.svd`.

Prints one JSON object: seconds, evaluations, rc, the gain, versions.
"""

import argparse
import json
import sys
import time

import numpy as np
import scipy
from scipy.optimize import NonlinearConstraint, differential_evolution

ZETA = 0.7
RHO = -1.0
BOUND = 10.0
# Relative gap at which the level-set iteration stops (heli uses the same order).
REL_TOL = 1e-10
MAX_ITER = 60


def load_model(path):
    with open(path) as f:
        m = json.load(f)
    return np.array(m["a"], dtype=float), np.array(m["b"], dtype=float)


def sigma_max(a, w):
    n = a.shape[0]
    g = np.linalg.solve(1j * w * np.eye(n) - a, np.eye(n))
    return np.linalg.svd(g, compute_uv=False)[0]


def hinf_norm(a):
    """max_w sigma_max((jwI - A)^-1) for Hurwitz A (E = H = I)."""
    n = a.shape[0]
    poles = np.linalg.eigvals(a)
    freqs = [0.0] + [abs(p.imag) for p in poles if p.imag > 0]
    lower = max(sigma_max(a, w) for w in freqs)
    eye = np.eye(n)
    for _ in range(MAX_ITER):
        gamma = (1.0 + 2.0 * REL_TOL) * lower
        ham = np.block([[a, eye / gamma], [-eye / gamma, -a.T]])
        ev = np.linalg.eigvals(ham)
        scale = max(1.0, np.max(np.abs(ev)))
        im = np.sort(ev.imag[(np.abs(ev.real) < 1e-8 * scale) & (ev.imag >= 0)])
        if im.size == 0:
            return lower
        mids = 0.5 * (im[:-1] + im[1:]) if im.size > 1 else im
        new = max(sigma_max(a, w) for w in mids)
        if new <= lower:
            return lower
        lower = new
    return lower


def wedge_violation(poles):
    re = poles.real
    damping = -re / np.abs(poles)
    return float(np.sum(np.maximum(0.0, re - RHO)) + np.sum(np.maximum(0.0, ZETA - damping)))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--model", required=True)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    a, b = load_model(args.model)
    n, m = a.shape[0], b.shape[1]
    count = {"objective": 0, "constraint": 0}

    def closed_loop(x):
        return a - b @ x.reshape(m, n)

    def constraint(x):
        count["constraint"] += 1
        return wedge_violation(np.linalg.eigvals(closed_loop(x)))

    def objective(x):
        count["objective"] += 1
        acl = closed_loop(x)
        if np.max(np.linalg.eigvals(acl).real) >= 0:
            return 0.0
        return -1.0 / hinf_norm(acl)

    dim = m * n
    start = time.perf_counter()
    res = differential_evolution(
        objective,
        bounds=[(-BOUND, BOUND)] * dim,
        strategy="rand1bin",
        maxiter=200,
        popsize=100 // dim,
        mutation=0.5,
        recombination=0.9,
        init="random",
        updating="deferred",
        polish=False,
        tol=0.0,
        atol=0.0,
        constraints=NonlinearConstraint(constraint, -np.inf, 0.0),
        seed=args.seed,
    )
    seconds = time.perf_counter() - start
    print(
        json.dumps(
            {
                "seconds": seconds,
                "evaluations": int(res.nfev),
                "objective_calls": count["objective"],
                "constraint_calls": count["constraint"],
                "rc": -float(res.fun),
                "k": res.x.reshape(m, n).tolist(),
                "scipy": scipy.__version__,
                "numpy": np.__version__,
                "python": sys.version.split()[0],
            }
        )
    )


if __name__ == "__main__":
    main()
