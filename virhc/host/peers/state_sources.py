"""What a peer controller is given each tick: the plant's true state, or the measured
configurations with finite-difference velocities. Each returns both coordinate sets:
the continuous model's ``[xr, r, th, vt, v_xr, v_r]`` (acados; the servos' velocities last,
which the model without servos does not take) and the VI's ``[q, p, v]`` (IPOPT).

The true state is the tick's, when the peer's command takes effect (the loop is in lockstep),
so the measurement latency does not reach it; the firmware's EKF gets there from late samples
(it fuses each at the time it was taken). The finite differences extrapolate the measured
configurations over the latency the firmware is told (CONFIGURE ``latency_s``), the same
compensation at first order.
"""
from __future__ import annotations

import math

import numpy as np

from virhc.models import CRANE

from . import continuous_crane as cc

M, H0 = CRANE.params["m"], CRANE.params["h0"]


class TrueState:
    """The plant's exact state now (no noise, no latency): the peers' controller alone, as an
    upper bound, without an estimator's error in the comparison."""

    name = "true"

    def __call__(self, plant, valid, q):
        th, om = plant.angle()
        xm_d, ym_d, vx, vr = plant.velocities()
        xm, ym, xr, r = plant.configs()
        return np.array([*cc.from_plant(th, om, xr, vx, r, vr), vx, vr]), plant.discrete_state()


class FiniteDifference:
    """The measured configurations (noise, latency, dropouts as the scenario has them) and
    backward differences over the time since the previous valid measurement. A dropout
    repeats the previous estimate. No filter: the differences lag half a period and carry the
    measurement noise times sqrt(2)/dt, which is the point of showing them. ``latency_s``:
    the configurations are moved on by that long at the differenced velocities."""

    name = "fd"

    def __init__(self, dt: float, latency_s: float = 0.0, h0: float = H0, m: float = M):
        if not (math.isfinite(latency_s) and 0 <= latency_s <= dt):
            raise ValueError(f"finite differences: latency must be in [0, {dt:g}] s (one period), got {latency_s!r}")
        self.dt, self.latency_s, self.h0, self.m = dt, latency_s, h0, m
        self.prev_q, self.age = None, 0
        self.last = None

    def __call__(self, plant, valid, q):
        q = np.asarray(q, float)
        if not valid and self.last is not None:
            self.age += 1
            return self.last
        if self.prev_q is None:
            qd = np.zeros(4)  # the plant starts at rest
        else:
            qd = (q - self.prev_q) / (self.dt * (self.age + 1))
        self.prev_q, self.age = q, 0
        if self.latency_s > 0:
            q = q + self.latency_s * qd
            q[3] = max(q[3], 1e-3)  # a string length stays positive
        xm, ym, xr, r = q
        th = math.atan2(xm - xr, self.h0 - ym)
        # th' from the payload's velocity relative to the robot (the same differences).
        wx, wy = qd[0] - qd[2], qd[1]
        om = (wx * math.cos(th) + wy * math.sin(th)) / r
        x_cont = np.array([*cc.from_plant(th, om, xr, qd[2], r, qd[3]), qd[2], qd[3]])
        x_disc = np.r_[q, self.m * qd[:2], qd[2:]]
        self.last = (x_cont, x_disc)
        return self.last


def make(name: str, dt: float, latency_s: float = 0.0):
    if name == "true":
        return TrueState()
    if name == "fd":
        return FiniteDifference(dt, latency_s)
    raise ValueError(f"state source must be 'true' or 'fd', got {name!r}")
