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

The Jacobian is by forward differences (step JAC_STEP_RAD); LM damping is
adapted by the gain ratio. Convergence: max |residual| <= tol.
"""

import math
import time

import numpy as np

# Forward-difference step for the Jacobian: 1e-6 rad is well above the
# settling noise (~1e-11 in the accelerations) and well inside the linear range.
JAC_STEP_RAD = 1e-6
DAMPING_START = 1e-3
DAMPING_MAX = 1e12


class TrimFailed(Exception):
    """No trim within the iteration cap; carries the best residual."""

    def __init__(self, message, residual):
        super().__init__(message)
        self.residual = residual


def flight_state(plant, speed_mps, theta, phi, alt_m, lon, lat):
    """The state dict for level flight north at `speed_mps`, zero sideslip."""
    psi = math.atan(math.tan(phi) * math.sin(theta))
    # Body components of the NED velocity (V, 0, 0): first column of the
    # NED->body direction cosine matrix.
    cth, sth = math.cos(theta), math.sin(theta)
    cph, sph = math.cos(phi), math.sin(phi)
    cps, sps = math.cos(psi), math.sin(psi)
    return {
        "u_mps": speed_mps * cth * cps,
        "v_mps": speed_mps * (sph * sth * cps - cph * sps),
        "w_mps": speed_mps * (cph * sth * cps + sph * sps),
        "phi_rad": phi,
        "theta_rad": theta,
        "psi_rad": psi,
        "a1_rad": plant.flap_gain_lon * lon,
        "b1_rad": plant.flap_gain_lat * lat,
        "alt_m": alt_m,
    }


def trim(plant, speed_mps, alt_m=100.0, tol=1e-9, max_iter=100, start=None):
    """Trim `plant` (a jsbsim_plant.Plant). Returns a dict with controls,
    attitude, residuals, iterations, seconds and the state dict; leaves the
    plant at the trim. Raises TrimFailed."""
    t0 = time.perf_counter()

    def residual(z):
        coll, lon, lat, ped, theta, phi = z
        plant.set_commands((coll, lon, lat, ped))
        plant.set_state(flight_state(plant, speed_mps, theta, phi, alt_m, lon, lat))
        return np.array(plant.accelerations())

    z = np.array(start if start is not None else [0.09, 0.0, 0.0, -0.1, 0.0, 0.0], dtype=float)
    r = residual(z)
    cost = float(r @ r)
    mu = DAMPING_START
    iterations = 0
    while float(np.max(np.abs(r))) > tol and iterations < max_iter:
        iterations += 1
        jac = np.empty((6, 6))
        for j in range(6):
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
    coll, lon, lat, ped, theta, phi = (float(v) for v in z)
    return {
        "controls": [coll, lon, lat, ped],
        "theta_rad": theta,
        "phi_rad": phi,
        "residual": best,
        "residuals": [float(v) for v in r],
        "iterations": iterations,
        "seconds": time.perf_counter() - t0,
        "state": flight_state(plant, speed_mps, theta, phi, alt_m, lon, lat),
    }
