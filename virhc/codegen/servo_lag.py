"""The VI with first-order velocity servos on its kinematic inputs: the Python twin of
runtime/core/servo_lag.hpp (the firmware's prediction with CONFIGURE ``servo_tau``).

A kinematic input ``u_i`` commands the velocity ``vc = (u_i - q_i) / dt``; a servo with time
constant ``tau`` follows it as ``v' = (vc - v) / tau``, so over one step (``a = exp(-dt/tau)``,
``c = tau (1 - a) / dt``) the actuator reaches ``(1 - c) u + c q + c dt v`` and ends at the
velocity ``(1 - a) vc + a v``. The VI steps with the reached configuration; the state's
kinematic velocity is the servo's. Both maps are affine, so the derivatives follow by the
chain rule (runtime/core/servo_lag.hpp has the algebra).
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from .api import DiscreteModel


class ServoLagModel:
    """A :class:`DiscreteModel` whose kinematic inputs act through velocity servos.

    ``tau`` has one time constant per input (force inputs' entries must be 0); every other
    attribute is the wrapped model's.
    """

    def __init__(self, base: DiscreteModel, tau: Sequence[float]):
        tau = np.asarray(tau, float).reshape(-1)
        nk = len(base.model.kinematic)
        if tau.size != base.nu:
            raise ValueError(f"servo tau needs {base.nu} entries (one per input), got {tau.size}")
        if not np.all(np.isfinite(tau)) or np.any(tau < 0) or np.any(tau[nk:] != 0):
            raise ValueError(f"servo tau must be finite, >= 0, and 0 for force inputs, got {tau.tolist()}")
        self.base, self.tau, self.nk = base, tau, nk
        dt = base.dt
        self.decay = np.array([math.exp(-dt / t) if t > 0 else 0.0 for t in tau[:nk]])
        self.lag = np.array([t * (1 - a) / dt for t, a in zip(tau[:nk], self.decay)])
        nd = base.nq - nk
        self.q_rows = nd + np.arange(nk)
        self.v_rows = base.nq + nd + np.arange(nk)
        # (x, u) -> (x, u_eff) and the velocity rows (x, u) -> v_next, as matrices.
        nx, nu = base.nx, base.nu
        self.M = np.eye(nx + nu)
        self.V = np.zeros((nk, nx + nu))
        for i in range(nk):
            c, a, e = self.lag[i], self.decay[i], nx + i
            self.M[e, self.q_rows[i]], self.M[e, self.v_rows[i]], self.M[e, e] = c, c * dt, 1 - c
            self.V[i, self.q_rows[i]], self.V[i, self.v_rows[i]], self.V[i, e] = -(1 - a) / dt, a, (1 - a) / dt

    def accel_gain(self) -> np.ndarray:
        """Per kinematic input ``g`` of an acceleration bound ``g |vc - v| / dt <= accel``:
        ``dt / tau`` (the servo's initial acceleration ``(vc - v) / tau``), 1 for an ideal one."""
        return np.array([self.dt / t if t > 0 else 1.0 for t in self.tau[:self.nk]])

    def __getattr__(self, name):
        return getattr(self.base, name)

    def __repr__(self) -> str:
        return f"ServoLagModel({self.base!r}, tau={self.tau.tolist()})"

    def reached(self, x, u) -> np.ndarray:
        """The inputs the actuators reach: what the VI steps with."""
        return (self.M[self.nx:] @ np.r_[x, u]).reshape(-1)

    def solve(self, x, u) -> tuple[np.ndarray, int]:
        return self.base.solve(x, self.reached(x, u))

    def state(self, x, u, w) -> np.ndarray:
        out = self.base.state(x, self.reached(x, u), w)
        out[self.v_rows] = self.V @ np.r_[x, u]
        return out

    def step(self, x, u) -> np.ndarray:
        w, _ = self.solve(x, u)
        return self.state(x, u, w)

    def linearize(self, x, u, w=None) -> tuple[np.ndarray, np.ndarray]:
        ue = self.reached(x, u)
        a, b = self.base.linearize(x, ue, w)
        j = np.hstack([a, b]) @ self.M
        j[self.v_rows] = self.V
        return j[:, :self.nx], j[:, self.nx:]

    def hessian_z(self, x, u, z, w=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        z = np.array(z, float).reshape(-1)
        z[self.v_rows] = 0.0  # the velocity rows are affine: no curvature
        hxx, hxu, huu = self.base.hessian_z(x, self.reached(x, u), z, w)
        h = self.M.T @ np.block([[hxx, hxu], [hxu.T, huu]]) @ self.M
        nx = self.nx
        return h[:nx, :nx], h[:nx, nx:], h[nx:, nx:]
