"""The paper's reference: a superellipse traced by the payload, kinematics by IK.

Mirrors the firmware's built-in reference (runtime/reference.*) so host-side
metrics and plots use exactly what the controller tracked.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from codegen.models import CRANE

from . import protocol as proto

_RX, _RY, _N, _TPER, _R0 = proto.Configure().reference  # CONFIGURE's defaults


@dataclass(frozen=True)
class Superellipse:
    rx: float = _RX  # half-width [m]
    ry: float = _RY  # half-height [m]
    n: float = _N  # power
    tper: float = _TPER  # period [s]
    r0: float = _R0  # initial string length [m]
    h0: float = CRANE.params["h0"]  # height of the robot's rail [m] (the model's)

    def payload(self, t) -> np.ndarray:
        """Payload reference (xm, ym) at time(s) t; shape (..., 2)."""
        t = np.asarray(t, dtype=float)
        th = 2 * np.pi * np.minimum(t, self.tper) / self.tper + np.pi / 2
        c, s = np.cos(th), np.sin(th)
        xm = np.abs(c) ** (2 / self.n) * self.rx * np.sign(c)
        ym = np.abs(s) ** (2 / self.n) * self.ry * np.sign(s) + (self.h0 - self.r0) - self.ry
        return np.stack([xm, ym], axis=-1)

    def configs(self, t) -> np.ndarray:
        """Reference configurations [xm, ym, xr, r] by inverse kinematics."""
        pm = self.payload(t)
        return np.concatenate([pm, pm[..., :1], self.h0 - pm[..., 1:2]], axis=-1)
