"""The crane in continuous time for the peers: written once, for either CasADi.

The project's pinned CasADi (.venv) and acados's vendored one (.venv-acados) must not meet,
so nothing here imports casadi: every function takes the casadi module ``ca`` as its first
argument. Only the standard library is imported (acados_peer.py loads this file by path).

State ``x = [xr, r, th, vt]``: robot position, string length, string angle from the vertical
and the payload's tangential velocity ``vt = xr' cos th + r th'``. Input ``u = [v_xr, v_r]``:
the velocities the plant's servos take. Why ``vt`` and not ``om = th'``: with ideal servos
the commanded velocity jumps at each tick, and the plant (virhc/host/plant.py) resolves the jump
by an impulsive string tension, which keeps ``vt`` and changes ``om`` by ``-dv_xr cos th / r``.
In ``(xr, r, th, vt)`` with piecewise-constant velocity inputs that jump is no event at all,
so this model is exactly the `nominal` plant (ideal servos, nominal mass and damping):

    xr' = v_xr,  r' = v_r,  th' = om = (vt - v_xr cos th) / r,
    vt' = -g sin th - (c/m) vt - om (v_xr sin th + v_r)

(tangential Newton ``a_t = -g sin th - (c/m) v_t``, and ``d(v.e_t)/dt = a_t - om v_radial``).

With velocity servos (the firmware's prediction with CONFIGURE ``servo_tau``,
runtime/core/servo_lag.hpp) the velocities are states: ``x = [xr, r, th, vt, v_xr, v_r]``,
input the *commanded* velocities ``vc``, and each servo is ``v' = (vc - v) / tau``. The four
equations above hold as they are with the servos' (now continuous) velocities: ``xr''``
cancels from ``vt'`` (``vt' = xr'' cos th - xr' om sin th + r' om + r om'`` and the plant's
tangential equation ``r om' = -g sin th - (c/m) vt - xr'' cos th - 2 r' om``).
"""
from __future__ import annotations

import math

NX, NU = 4, 2
NX_SERVO = NX + NU  # with servos: the servos' velocities appended
NY, NY_E = 10, 4  # stage / terminal cost outputs (see cost_y)


def omega(ca, x, u):
    """String angle rate th' from the state and the running velocities."""
    return (x[3] - u[0] * ca.cos(x[2])) / x[1]


def rhs(ca, x, u, prm):
    """x' = f(x, u) at parameters ``prm`` (dict with m, g, c, h0)."""
    th, vt = x[2], x[3]
    s = ca.sin(th)
    om = omega(ca, x, u)
    v_radial = u[0] * s + u[1]
    return ca.vertcat(u[0], u[1], om, -prm["g"] * s - prm["c"] / prm["m"] * vt - om * v_radial)


def rhs_servo(ca, x, vc, prm, tau):
    """x' of the model with first-order velocity servos (time constants ``tau``, each > 0):
    ``x = [xr, r, th, vt, v_xr, v_r]``, ``vc`` the commanded velocities."""
    v = x[NX:NX_SERVO]
    return ca.vertcat(rhs(ca, x[:NX], v, prm), (vc[0] - v[0]) / tau[0], (vc[1] - v[1]) / tau[1])


def payload(ca, x, prm):
    """Payload position (xm, ym)."""
    return ca.vertcat(x[0] + x[1] * ca.sin(x[2]), prm["h0"] - x[1] * ca.cos(x[2]))


def payload_velocity(ca, x, u):
    """Payload velocity v = v_xr e_x + v_r e_r + (vt - v_xr cos th) e_t."""
    s, c = ca.sin(x[2]), ca.cos(x[2])
    wt = x[3] - u[0] * c
    return ca.vertcat(u[0] + u[1] * s + wt * c, -u[1] * c + wt * s)


def cost_y(ca, x, u, prm, dt):
    """Stage cost outputs, in the order of the firmware's weights diag(Q) then diag(R).

    The firmware weighs the VI state ``[xm, ym, xr, r, m xm', m ym', v_xr, v_r]`` with Q and the
    next kinematic configuration ``u_k = (xr, r)_{k+1}`` with R; here the same quantities of the
    continuous state: the payload momentum and the kinematic velocities over the stage (the
    stage's input, where the VI has the previous period's), and ``(xr, r) + dt u``.
    """
    pv = payload_velocity(ca, x, u)
    return ca.vertcat(payload(ca, x, prm), x[0], x[1], prm["m"] * pv[0], prm["m"] * pv[1],
                      u[0], u[1], x[0] + dt * u[0], x[1] + dt * u[1])


def cost_y_servo(ca, x, vc, prm, dt):
    """cost_y of the servo model, in the same order. The VI's state holds the servos' velocities
    at the tick (servo_lag.hpp), here the state's ``v``; its input ``u_k`` is the configuration
    commanded for the next tick, ``(xr, r) + dt vc``, as the firmware sends ``vc = (u - q) / dt``."""
    v = x[NX:NX_SERVO]
    pv = payload_velocity(ca, x, v)
    return ca.vertcat(payload(ca, x, prm), x[0], x[1], prm["m"] * pv[0], prm["m"] * pv[1],
                      v[0], v[1], x[0] + dt * vc[0], x[1] + dt * vc[1])


def cost_y_e(ca, x, prm):
    """Terminal cost outputs: the configurations (P's first four entries). The terminal
    momentum and velocity terms of P (weights 0.01, 0.1 against 100) need the input, which
    the terminal stage does not have; they are left out."""
    return ca.vertcat(payload(ca, x, prm), x[0], x[1])


def from_plant(th, om, xr, v_xr, r, v_r):
    """The model's state from the plant's (numbers, no casadi): vt = v_xr cos th + r om."""
    return [xr, r, th, v_xr * math.cos(th) + r * om]


def stage_reference(q_now, q_next):
    """The stage's cost reference from the reference configurations at t_k and t_{k+1}."""
    return [*q_now, 0.0, 0.0, 0.0, 0.0, q_next[2], q_next[3]]


def weights(q_diag, r_diag, p_diag):
    """(diag W, diag W_e) in the order of cost_y / cost_y_e."""
    return [*q_diag, *r_diag], list(p_diag[:4])
