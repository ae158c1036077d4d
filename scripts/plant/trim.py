"""Level-flight trim of the X-Cell plant by Levenberg-Marquardt.

Unknowns z = [delta_coll, delta_lon, delta_lat, delta_ped, theta, phi] (rad);
residuals = the six body accelerations [udot vdot wdot pdot qdot rdot]
(m/s^2, rad/s^2) after the inflow has settled. The flight condition is fixed:
velocity `speed_mps` due north and level (flight path angle 0), zero
sideslip, body rates zero. Zero sideslip with a bank angle fixes the heading
psi = atan(tan(phi) sin(theta)) (a small angle), so the velocity stays north.
The flapping states are set to their steady values for q = p = 0:
a1 = A_lon delta_lon, b1 = B_lat delta_lat (the FCS model's equilibrium,
with the gains read from the aircraft).

On the realistic profile the rotor speed is a state: the unknowns add the
governor's integral (the throttle, 0..1, it holds at zero rpm error), the
residuals add the rotor acceleration Omega' (rad/s^2), the rotor runs at the
governor's set point and each servo sits at its command.

The Jacobian is by forward differences (step JAC_STEP_RAD); LM damping is
adapted by the gain ratio. The iteration aims at max |residual| <= min(tol,
GOAL) and stops when no step lowers the cost; the trim succeeds when the
best max |residual| <= tol.

A trim `near` another (a perturbed plant's, near its nominal trim at the
same flight condition) starts from that trim's point and Jacobian and
steps by Broyden's method: one residual per step instead of the n + 1 of
an LM step. Where that does not reach the goal within NEAR_MAX_STEPS steps,
LM goes on from the nominal point. A Monte Carlo over the plant trims every
case: from the nominal trim, ±10 % of mass, ±15 % of Iyy, ±1 cm of CG and
±3 % of rotor speed took six to nine Broyden steps (one residual each) and
about 14 ms, where LM from the generic start took four to six iterations
of eight residuals and about 45 ms (realistic profile, 10 and 16 mph); the
two solutions differed by at most 8e-11 rad.
"""

import math
import time

import numpy as np

from plant.jsbsim_plant import RAD_S_PER_RPM, SERVO_STATES

# Forward-difference step for the Jacobian: 1e-6 rad is well above the
# settling noise (~1e-11 in the accelerations) and well inside the linear range.
JAC_STEP_RAD = 1e-6
DAMPING_START = 1e-3
DAMPING_MAX = 1e12
# What the iteration aims for. The residual has a floor near 1e-9: the
# inflow settles geometrically (ratio e^(-dt/tau) = 0.957 per 1 ms frame),
# so the settling stop at 2e-11 lbf per frame leaves up to ~5e-10 lbf that
# depends on the previous evaluation. Aiming here reproduces the trims that
# reached it; a trim stuck on the floor still succeeds under `tol`.
GOAL = 1e-9
# The default tolerance: two decades above the floor.
DEFAULT_TOL = 1e-7
# Governor integral to start from (throttle; hover needs about 0.3).
THROTTLE_START = 0.3
# Broyden steps tried from a `near` trim before LM takes over: a plant
# perturbed within the protocol's ranges converges in well under this, and
# one that does not (a step that grows the residual, a singular update)
# has cost at most this many residuals before the LM fallback.
NEAR_MAX_STEPS = 12


class TrimFailed(Exception):
    """No trim within the iteration cap; carries the best residual."""

    def __init__(self, message, residual):
        super().__init__(message)
        self.residual = residual


def flight_state(plant, speed_mps, theta, phi, alt_m, controls, throttle=None):
    """The state dict for level flight north at `speed_mps`, zero sideslip,
    flapping in equilibrium; realistic: servos at `controls`, rotor at the
    governor's set point, governor integral `throttle`."""
    lon, lat = controls[1], controls[2]
    psi = math.atan(math.tan(phi) * math.sin(theta))
    # Body components of the NED velocity (V, 0, 0): first column of the
    # NED->body direction cosine matrix.
    cth, sth = math.cos(theta), math.sin(theta)
    cph, sph = math.cos(phi), math.sin(phi)
    cps, sps = math.cos(psi), math.sin(psi)
    u = speed_mps * cth * cps
    state = {
        "u_mps": u,
        "v_mps": speed_mps * (sph * sth * cps - cph * sps),
        "w_mps": speed_mps * (cph * sth * cps + sph * sps),
        "phi_rad": phi,
        "theta_rad": theta,
        "psi_rad": psi,
        "a1_rad": plant.flap_gain_lon * lon + plant.flap_back_rad_per_mps * u,
        "b1_rad": plant.flap_gain_lat * lat,
        "alt_m": alt_m,
    }
    if plant.realistic:
        state.update(zip(SERVO_STATES, controls))
        state["rotor_rpm"] = plant.rotor_omega_cmd_radps() / RAD_S_PER_RPM
        state["throttle"] = throttle
    return state


def trim(plant, speed_mps, alt_m=100.0, tol=DEFAULT_TOL, max_iter=100, start=None, near=None):
    """Trim `plant` (a jsbsim_plant.Plant). Returns a dict with controls,
    attitude, residuals, iterations, seconds, the state dict, the unknowns
    `z` and the last Jacobian (`jacobian`, an array, None if none was
    needed); leaves the plant at the trim. `near`: a result of this function at the same
    flight condition to start from (module doc). Raises TrimFailed."""
    t0 = time.perf_counter()

    realistic = plant.realistic
    n = 7 if realistic else 6

    def state_at(z):
        return flight_state(plant, speed_mps, z[4], z[5], alt_m, z[:4], z[6] if realistic else None)

    def residual(z):
        plant.set_commands(z[:4])
        plant.set_state(state_at(z))
        acc = plant.accelerations()
        if realistic:
            acc.append(plant.rotor_rates()[0])
        return np.array(acc)

    first = [0.09, 0.0, 0.0, -0.1, 0.0, 0.0] + ([THROTTLE_START] if realistic else [])
    if near is not None:
        start = near["z"]
    z = np.array(start if start is not None else first, dtype=float)
    goal = min(tol, GOAL)
    r = residual(z)
    iterations = 0
    jac = None
    if near is not None and near["jacobian"] is not None:
        # Reaching the goal ends the LM loop before it starts.
        z, r, iterations, jac = _broyden(residual, z, r, near["jacobian"], goal)
    cost = float(r @ r)
    mu = DAMPING_START
    while float(np.max(np.abs(r))) > goal and iterations < max_iter:
        iterations += 1
        jac = np.empty((n, n))
        for j in range(n):
            zp = z.copy()
            zp[j] += JAC_STEP_RAD
            jac[:, j] = (residual(zp) - r) / JAC_STEP_RAD
        jtj = jac.T @ jac
        g = jac.T @ r
        while True:
            try:
                dz = -np.linalg.solve(jtj + mu * np.diag(np.diag(jtj) + 1e-12), g)
            except np.linalg.LinAlgError:
                dz = None
            if dz is not None and np.all(np.isfinite(dz)):
                zn = z + dz
                rn = residual(zn)
                cn = float(rn @ rn)
                if np.all(np.isfinite(rn)) and cn < cost:
                    z, r, cost = zn, rn, cn
                    mu = max(mu / 10.0, 1e-15)
                    break
            mu *= 10.0
            if mu > DAMPING_MAX:
                break
        if mu > DAMPING_MAX:
            break
    # Leave the plant exactly at the best point.
    r = residual(z)
    best = float(np.max(np.abs(r)))
    if not best <= tol:
        raise TrimFailed(
            f"trim at {speed_mps} m/s did not converge: best residual {best:.3e} > tol {tol:g} "
            f"after {iterations} iterations", best)
    z = [float(v) for v in z]
    return {
        "controls": z[:4],
        "theta_rad": z[4],
        "phi_rad": z[5],
        "throttle": z[6] if realistic else None,
        "residual": best,
        "residuals": [float(v) for v in r],
        "iterations": iterations,
        "seconds": time.perf_counter() - t0,
        "state": state_at(z),
        "z": z,
        "jacobian": jac,
    }


def _broyden(residual, z, r, jac, goal):
    """Broyden's ("good") method from `z` (residual `r`) with the starting
    Jacobian `jac` (not changed: each update makes a new array): (z, r,
    steps, jac) at the goal, or else at the start
    point with steps 0 and the Jacobian unchanged, for LM to go on from. A
    step is taken whole: the start is near the solution, where the secant
    model holds, and a step that fails to shrink the residual says it does
    not."""
    z0, r0, jac0 = z, r, jac
    for steps in range(1, NEAR_MAX_STEPS + 1):
        try:
            dz = -np.linalg.solve(jac, r)
        except np.linalg.LinAlgError:
            break
        if not np.all(np.isfinite(dz)):
            break
        zn = z + dz
        rn = residual(zn)
        if not np.all(np.isfinite(rn)) or float(np.max(np.abs(rn))) >= float(np.max(np.abs(r))):
            break
        jac = jac + np.outer(rn - r - jac @ dz, dz) / float(dz @ dz)
        z, r = zn, rn
        if float(np.max(np.abs(r))) <= goal:
            return z, r, steps, jac
    return z0, r0, 0, jac0
