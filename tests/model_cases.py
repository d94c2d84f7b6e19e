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
    # The angles and rates a swing of amplitude th0 starts from (default: (th0, 0), one angle);
    # a model with several angles takes arrays in angle_ode, angle_to_q and angle_to_qdot.
    swing: Callable[[float], tuple] = None
    # Scale of random force inputs (models with force_inputs).
    force_scale: float = 1.0


def initial_angles(case: ModelCase, th0: float) -> tuple[np.ndarray, np.ndarray]:
    """The angle state (angles, rates) a swing of amplitude ``th0`` of ``case`` starts from."""
    if case.swing is None:
        return np.array([th0]), np.array([0.0])
    th, om = case.swing(th0)
    return np.atleast_1d(np.asarray(th, dtype=float)), np.atleast_1d(np.asarray(om, dtype=float))


def sample_state(case: ModelCase, mdl, rng: np.random.Generator):
    """A random (x, u) near operating conditions for ``mdl`` (a DiscreteModel)."""
    q = case.sample_q(rng)
    nd, nk, nf = mdl.model.nd, mdl.model.nk, mdl.model.nf
    p = rng.uniform(-1, 1, nd) * case.momentum_scale
    v = rng.uniform(-1, 1, nk) * case.kin_speed
    u = np.r_[q[nd:] + mdl.dt * rng.uniform(-1, 1, nk) * case.kin_speed,  # the kinematic inputs
              rng.uniform(-1, 1, nf) * case.force_scale]  # the force inputs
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


# --- crane in 3-D ------------------------------------------------------------------
# Hook at P = (xr, h0, zr); payload at P + r e(th, ph) with the unit vector
#     e = (sin th cos ph, -cos th cos ph, sin ph):
# th swings in the x-y plane (the planar crane's angle at ph = 0), ph out of it (towards z).
# Tangent basis e_th = de/dth = (cos th cos ph, sin th cos ph, 0), |e_th| = cos ph, and
# e_ph = de/dph = (-sin th sin ph, cos th sin ph, cos ph), |e_ph| = 1, orthogonal to e_th and e.
def _crane3d_e(th, ph):
    return np.array([np.sin(th) * np.cos(ph), -np.cos(th) * np.cos(ph), np.sin(ph)])


def _crane3d_e_th(th, ph):
    return np.array([np.cos(th) * np.cos(ph), np.sin(th) * np.cos(ph), 0.0])


def _crane3d_e_ph(th, ph):
    return np.array([-np.sin(th) * np.sin(ph), np.cos(th) * np.sin(ph), np.cos(ph)])


def _crane3d_q(rng):
    th, ph = rng.uniform(-0.6, 0.6, 2)
    r, xr, zr = rng.uniform(0.6, 1.4), rng.uniform(-0.8, 0.8), rng.uniform(-0.8, 0.8)
    return np.r_[np.array([xr, 1.0, zr]) + r * _crane3d_e(th, ph), xr, zr, r]


def _crane3d_rho(t):
    return np.array([0.2 * np.sin(1.3 * t), 0.15 * np.sin(1.7 * t + 0.3), 1.0 + 0.1 * np.sin(0.9 * t)])


def _crane3d_rho_d(t):
    return np.array([0.26 * np.cos(1.3 * t), 0.255 * np.cos(1.7 * t + 0.3), 0.09 * np.cos(0.9 * t)])


def _crane3d_rho_dd(t):
    return np.array([-0.338 * np.sin(1.3 * t), -0.4335 * np.sin(1.7 * t + 0.3), -0.081 * np.sin(0.9 * t)])


def _crane3d_ode(t, s, prm):
    # The payload's acceleration a = P'' + r'' e + 2 r' e' + r e'' balances gravity -g y_hat,
    # damping -(c/m) v (v = P' + r' e + r e') and the rope tension (along e); projected on the
    # tangent vectors e_th and e_ph the tension drops out. With e'' = e_th th'' + e_ph ph''
    # + e_thth th'^2 + 2 e_thph th' ph' + e_phph ph'^2 and the dot products
    #   e_thth.e_th = 0, e_thth.e_ph = cos ph sin ph, e_thph.e_th = -sin ph cos ph,
    #   e_thph.e_ph = 0, e_phph = -e:
    #   e_th:  P''.e_th + 2 r' cos^2 ph th' + r (cos^2 ph th'' - 2 sin ph cos ph th' ph')
    #            = -g sin th cos ph - (c/m) (P'.e_th + r cos^2 ph th')
    #   e_ph:  P''.e_ph + 2 r' ph' + r (ph'' + sin ph cos ph th'^2)
    #            = -g cos th sin ph - (c/m) (P'.e_ph + r ph')
    # (at ph = 0 the first is the planar crane's equation).
    th, ph, om_th, om_ph = s
    xr_d, zr_d, r_d = _crane3d_rho_d(t)
    xr_dd, zr_dd, _ = _crane3d_rho_dd(t)
    r = _crane3d_rho(t)[2]
    e_th, e_ph = _crane3d_e_th(th, ph), _crane3d_e_ph(th, ph)
    p_d, p_dd = np.array([xr_d, 0.0, zr_d]), np.array([xr_dd, 0.0, zr_dd])
    g, damp = prm["g"], prm["c"] / prm["m"]
    sp, cp = np.sin(ph), np.cos(ph)
    rhs_th = (-g * np.sin(th) * cp - damp * (p_d @ e_th + r * cp**2 * om_th) - p_dd @ e_th
              - 2 * r_d * cp**2 * om_th + 2 * r * sp * cp * om_th * om_ph)
    rhs_ph = (-g * np.cos(th) * sp - damp * (p_d @ e_ph + r * om_ph) - p_dd @ e_ph
              - 2 * r_d * om_ph - r * sp * cp * om_th**2)
    return [om_th, om_ph, rhs_th / (r * cp**2), rhs_ph / r]


def _crane3d_angle_to_q(t, th, prm):
    xr, zr, r = _crane3d_rho(t)
    return np.r_[np.array([xr, prm["h0"], zr]) + r * _crane3d_e(*th), xr, zr, r]


def _crane3d_angle_to_qdot(t, th, om, prm):
    _, _, r = _crane3d_rho(t)
    xr_d, zr_d, r_d = _crane3d_rho_d(t)
    v = (np.array([xr_d, 0.0, zr_d]) + r_d * _crane3d_e(*th)
         + r * (_crane3d_e_th(*th) * om[0] + _crane3d_e_ph(*th) * om[1]))
    return np.r_[v, xr_d, zr_d, r_d]


def _crane3d_y(rng, prm):
    # Payload anywhere under the gantry with the rope within its limits.
    return np.array([rng.uniform(-1.0, 1.0), prm["h0"] - rng.uniform(0.3, 1.5), rng.uniform(-1.0, 1.0)])


def _crane3d_swing(th0):
    # Out of the x-y plane and with a rate: the payload swings on a cone, not in a plane.
    return np.array([th0, 0.5 * th0]), np.array([0.0, 0.8 * th0])


def crane3d_inverse_kinematics(y, prm):
    """The hook straight above the payload: xr = xm, zr = zm, r = h0 - ym."""
    return np.array([y[0], y[1], y[2], y[0], y[2], prm["h0"] - y[1]])


# --- cart-pole (a force input; no kinematic configuration, so no kinematic path) ----------
def _cartpole_q(rng):
    return np.array([rng.uniform(-1.0, 1.0), rng.uniform(-0.6, 0.6)])


def _cartpole_y(rng, prm):
    return np.array([rng.uniform(-1.0, 1.0)])


CASES = {
    "crane": ModelCase("crane", _crane_q, 0.1, 0.5, _crane_rho, _crane_rho_d, _crane_ode,
                       _crane_angle_to_q, _crane_angle_to_qdot, _crane_y),
    "cartpole": ModelCase("cartpole", _cartpole_q, 0.2, 0.0, None, None, None, None, None, _cartpole_y,
                          force_scale=10.0),
    "pendcart": ModelCase("pendcart", _pend_q, 0.2, 0.5, _pend_rho, _pend_rho_d, _pend_ode,
                          _pend_angle_to_q, _pend_angle_to_qdot, _pend_y),
    "crane3d": ModelCase("crane3d", _crane3d_q, 0.1, 0.5, _crane3d_rho, _crane3d_rho_d, _crane3d_ode,
                         _crane3d_angle_to_q, _crane3d_angle_to_qdot, _crane3d_y, _crane3d_swing),
}
