"""Per-model test cases: random points near operating conditions, and an
independent continuous-time reference for the order-of-accuracy check.

The continuous references are written in the pendulum angle, not in the VI's
coordinates, so they share no code with the model description.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np


@dataclass
class ModelCase:
    name: str
    sample_q: Callable[[np.random.Generator], np.ndarray]  # a consistent configuration
    momentum_scale: float
    kin_speed: float
    # Order check: kinematic path rho(t) and its derivatives, angle ODE, angle -> q.
    rho: Callable[[float], np.ndarray]
    rho_d: Callable[[float], np.ndarray]
    angle_ode: Callable[[float, np.ndarray, dict], list]
    angle_to_q: Callable[[float, float, dict], np.ndarray]
    angle_to_qdot: Callable[[float, float, float, dict], np.ndarray]
    # A random output reference the actuators can reach (for the reference map).
    sample_y: Callable[[np.random.Generator, dict], np.ndarray] = None


def sample_state(case: ModelCase, mdl, rng: np.random.Generator):
    """A random (x, u) near operating conditions for ``mdl`` (a DiscreteModel)."""
    q = case.sample_q(rng)
    nd = mdl.model.nd
    p = rng.uniform(-1, 1, nd) * case.momentum_scale
    v = rng.uniform(-1, 1, mdl.nu) * case.kin_speed
    u = q[nd:] + mdl.dt * rng.uniform(-1, 1, mdl.nu) * case.kin_speed
    return np.r_[q, p, v], u


# --- crane ---------------------------------------------------------------------
def _crane_q(rng):
    th, r, xr = rng.uniform(-0.6, 0.6), rng.uniform(0.6, 1.4), rng.uniform(-0.8, 0.8)
    return np.array([xr + r * np.sin(th), 1.0 - r * np.cos(th), xr, r])


def _crane_rho(t):
    return np.array([0.2 * np.sin(1.3 * t), 1.0 + 0.1 * np.sin(0.9 * t)])


def _crane_rho_d(t):
    return np.array([0.26 * np.cos(1.3 * t), 0.09 * np.cos(0.9 * t)])


def _crane_rho_dd(t):
    return np.array([-0.338 * np.sin(1.3 * t), -0.081 * np.sin(0.9 * t)])


def _crane_ode(t, s, prm):
    # Tangential balance of a pendulum with moving pivot (xr, h0) and length r(t).
    th, om = s
    xr, r = _crane_rho(t)
    xr_d, r_d = _crane_rho_d(t)
    xr_dd, _ = _crane_rho_dd(t)
    v_tan = xr_d * np.cos(th) + r * om
    om_d = (-prm["g"] * np.sin(th) - prm["c"] / prm["m"] * v_tan
            - xr_dd * np.cos(th) - 2 * r_d * om) / r
    return [om, om_d]


def _crane_angle_to_q(t, th, prm):
    xr, r = _crane_rho(t)
    return np.array([xr + r * np.sin(th), prm["h0"] - r * np.cos(th), xr, r])


def _crane_angle_to_qdot(t, th, om, prm):
    _, r = _crane_rho(t)
    xr_d, r_d = _crane_rho_d(t)
    return np.array([xr_d + r_d * np.sin(th) + r * np.cos(th) * om,
                     -r_d * np.cos(th) + r * np.sin(th) * om, xr_d, r_d])


def _crane_y(rng, prm):
    # Payload anywhere under the rail with the string within its limits.
    return np.array([rng.uniform(-1.0, 1.0), prm["h0"] - rng.uniform(0.3, 1.5)])


def crane_inverse_kinematics(y, prm):
    """The closed-form crane IK the runtime retypes today: robot above the payload."""
    return np.array([y[0], y[1], y[0], prm["h0"] - y[1]])


# --- pendulum on a cart ----------------------------------------------------------
def _pend_q(rng):
    return np.array([rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)])


def _pend_rho(t):
    return np.array([0.3 * np.sin(1.1 * t)])


def _pend_rho_d(t):
    return np.array([0.33 * np.cos(1.1 * t)])


def _pend_ode(t, s, prm):
    th, om = s
    xc_dd = -0.363 * np.sin(1.1 * t)
    l, m = prm["l"], prm["m"]
    om_d = -prm["g"] / l * np.sin(th) - xc_dd / l * np.cos(th) - prm["c"] / (m * l * l) * om
    return [om, om_d]


def _pend_angle_to_q(t, th, prm):
    return np.array([th, _pend_rho(t)[0]])


def _pend_angle_to_qdot(t, th, om, prm):
    return np.array([om, _pend_rho_d(t)[0]])


def _pend_y(rng, prm):
    return np.array([rng.uniform(-1.0, 1.0)])


CASES = {
    "crane": ModelCase("crane", _crane_q, 0.1, 0.5, _crane_rho, _crane_rho_d, _crane_ode,
                       _crane_angle_to_q, _crane_angle_to_qdot, _crane_y),
    "pendcart": ModelCase("pendcart", _pend_q, 0.2, 0.5, _pend_rho, _pend_rho_d, _pend_ode,
                          _pend_angle_to_q, _pend_angle_to_qdot, _pend_y),
}
