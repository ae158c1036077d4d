"""Central-difference linearization of the X-Cell plant about a trim.

States x = [u v w p q r phi theta a1 b1] (m/s, rad/s, rad; body axes),
inputs [delta_coll delta_lon delta_lat delta_ped] (rad). On the realistic
profile the states add the four servo positions (rad), the rotor speed
omega (rad/s) and the governor integral gov_int (throttle, 1), and the
inputs are the servo commands: they act on the servo states only. psi is left out:
nothing in the dynamics depends on it. Each derivative evaluation sets the
perturbed state and commands exactly as a reset does (JSBSim run_ic, then
suspended frames until the rotor inflow is steady), so the model treats the
inflow as quasi-steady (FGRotor's 23 ms lag is not a state) and is evaluated
the same way the host starts every run. The derivatives are

- udot..rdot: JSBSim's body accelerations;
- phidot, thetadot: the Euler kinematics from p, q, r, phi, theta;
- a1dot, b1dot: the FCS flapping model's own rate properties;
- realistic: each servo's continuous lag (cmd - position)/tau (the rate
  limit is inactive at these steps), the FCS rotor acceleration, and the
  governor integral's rate K_i (Omega_cmd - Omega).

Step sizes (central, so the truncation error is O(h^2)): 0.01 m/s for
velocities, 1e-3 rad/s for rates, 1e-3 rad for attitude, 1e-4 rad for
flapping and commands. They are large against the settling noise (~1e-10
in the accelerations, giving ~1e-8 in a derivative) and small against the
nonlinearity: at 10 mph, halving every step changes no entry of A by more
than 8e-5 and none of B by more than 3e-5 (measured). The largest change is
in Y_v (dv'/dv = -0.0687 1/s): the fuselage side drag v|v| has no second
derivative at v = 0, so its central difference is proportional to the step.

The wind inputs b_wind (n x 2) are the derivatives with respect to a
body-axis wind (the air mass's velocity along body x and z, m/s, steps of
WIND_STEP_MPS): the state is set as for every other derivative, then the
wind (plant.set_wind_body), and the inflow settled under it. JSBSim's forces
depend on the air-relative velocity, so b_wind comes out as -A[:, {u, w}] up
to the v|v| side drag's difference noise.
"""

import math
import time

import numpy as np

STATES = (
    ("u", "m/s", "u_mps", 0.01),
    ("v", "m/s", "v_mps", 0.01),
    ("w", "m/s", "w_mps", 0.01),
    ("p", "rad/s", "p_radps", 1e-3),
    ("q", "rad/s", "q_radps", 1e-3),
    ("r", "rad/s", "r_radps", 1e-3),
    ("phi", "rad", "phi_rad", 1e-3),
    ("theta", "rad", "theta_rad", 1e-3),
    ("a1", "rad", "a1_rad", 1e-4),
    ("b1", "rad", "b1_rad", 1e-4),
)
# Realistic-profile states: (name, unit, state key, step, key units per
# state unit). The rotor speed is set in rpm.
REALISTIC_STATES = (
    ("servo_coll", "rad", "servo_coll_rad", 1e-4, 1.0),
    ("servo_lon", "rad", "servo_lon_rad", 1e-4, 1.0),
    ("servo_lat", "rad", "servo_lat_rad", 1e-4, 1.0),
    ("servo_ped", "rad", "servo_ped_rad", 1e-4, 1.0),
    ("omega", "rad/s", "rotor_rpm", 0.01, 30.0 / math.pi),
    ("gov_int", "1", "throttle", 1e-4, 1.0),
)
# The wind step of b_wind's central differences, m/s: the velocity states' step.
WIND_STEP_MPS = 0.01

INPUTS = (
    ("delta_coll", "rad", 1e-4),
    ("delta_lon", "rad", 1e-4),
    ("delta_lat", "rad", 1e-4),
    ("delta_ped", "rad", 1e-4),
)


class LinearizeError(Exception):
    """A derivative came out non-finite."""


def states_of(plant):
    """(name, unit, key, step, scale) of every state of `plant`'s model."""
    rigid = tuple(s + (1.0,) for s in STATES)
    return rigid + (REALISTIC_STATES if plant.realistic else ())


def derivatives(plant, state, commands, wind_body_mps=None):
    """f(x, u) in states_of(plant) order at the state dict `state` and
    `commands`, with the body-axis wind `(u_g, w_g)` m/s if given (set after
    the state, since run_ic clears the wind, then the inflow settled)."""
    plant.set_commands(commands)
    plant.set_state(state)
    if wind_body_mps is not None:
        plant.set_wind_body(*wind_body_mps)
        plant.settle()
    acc = plant.accelerations()
    a1dot, b1dot = plant.flapping_rates()
    p, q, r = state["p_radps"], state["q_radps"], state["r_radps"]
    phi, theta = state["phi_rad"], state["theta_rad"]
    phidot = p + (q * math.sin(phi) + r * math.cos(phi)) * math.tan(theta)
    thetadot = q * math.cos(phi) - r * math.sin(phi)
    f = acc + [phidot, thetadot, a1dot, b1dot]
    if plant.realistic:
        f += plant.servo_rates() + plant.rotor_rates()
    return np.array(f)


def linearize(plant, trim):
    """A, B about `trim` (a result of plant.trim.trim); leaves the plant at the trim."""
    t0 = time.perf_counter()
    states = states_of(plant)
    x0 = {key: 0.0 for _, _, key, _, _ in states}
    x0.update(trim["state"])
    u0 = list(trim["controls"])
    n, m = len(states), len(INPUTS)
    a = np.empty((n, n))
    b = np.empty((n, m))
    for j, (_, _, key, h, scale) in enumerate(states):
        xp, xm = dict(x0), dict(x0)
        xp[key] += h * scale
        xm[key] -= h * scale
        a[:, j] = (derivatives(plant, xp, u0) - derivatives(plant, xm, u0)) / (2 * h)
    for j, (_, _, h) in enumerate(INPUTS):
        up, um = list(u0), list(u0)
        up[j] += h
        um[j] -= h
        b[:, j] = (derivatives(plant, x0, up) - derivatives(plant, x0, um)) / (2 * h)
    b_wind = np.empty((n, 2))
    for j in range(2):
        wp, wm = [0.0, 0.0], [0.0, 0.0]
        wp[j], wm[j] = WIND_STEP_MPS, -WIND_STEP_MPS
        b_wind[:, j] = (derivatives(plant, x0, u0, wp) - derivatives(plant, x0, u0, wm)) / (2 * WIND_STEP_MPS)
    plant.set_wind_body(0.0, 0.0)
    plant.set_commands(u0)
    plant.set_state(x0)
    if not (np.all(np.isfinite(a)) and np.all(np.isfinite(b)) and np.all(np.isfinite(b_wind))):
        raise LinearizeError("the linearization has non-finite entries")
    return {
        "states": [{"name": name, "unit": unit} for name, unit, _, _, _ in states],
        "inputs": [{"name": name, "unit": unit} for name, unit, _ in INPUTS],
        "a": a.tolist(),
        "b": b.tolist(),
        "b_wind": b_wind.tolist(),
        "x_trim": [x0[key] / scale for _, _, key, _, scale in states],
        "u_trim": u0,
        "seconds": time.perf_counter() - t0,
    }
