"""What the peers are told of the actuators: exactly what the firmware's prediction is told.

The firmware's RHC gets CONFIGURE ``servo_tau``, ``limits``, ``accel_max`` and the flag
``input_bounds`` from the run's settings (virhc/host/prediction.py, RunSettings.prediction):

- ``nominal``: ideal servos, the model's limits (robot 3 m/s, winch 2 m/s), no acceleration
  bound: the peers are set up as before these fields existed (the same code, the same figures);
- ``realistic``: 30 ms servos, speed limits at the servos' 1.5 m/s, no planning bound on the
  acceleration (the flag is off: the firmware leaves the servos' 20 m/s^2 to them);
- ``limited``: the same servos and speeds, and (flag on) the acceleration bound of
  runtime/core/input_barrier.hpp: with a servo ``|vc - v| <= accel_max tau`` (the servo's
  initial acceleration ``(vc - v) / tau`` within ``accel_max``, where the first-order model is
  exact), without one the second difference ``|vc - v| <= accel_max dt``.

The firmware's barrier tightens its bounds by a 2 % margin because a relaxed barrier can
overshoot; the peers' bounds are hard constraints, so they get the bounds themselves.
``latency_s`` is carried for the record: the peers are given the true state at the tick, when
their command takes effect (the firmware's EKF estimates that state from late samples).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..settings import RunSettings


@dataclass(frozen=True)
class PeerActuation:
    servo_tau: tuple[float, float]  # s per kinematic input (robot, winch); 0 = ideal
    limits: tuple  # xr_min, xr_max, r_min, r_max, v_xr_max, v_r_max (speeds at most the servos')
    accel_max: tuple[float, float]  # m/s^2 per input; 0 = none
    input_bounds: bool  # plan within accel_max (the firmware's CONFIGURE flag)
    latency_s: float
    dt: float

    def __post_init__(self):
        taus = self.servo_tau
        if len(taus) != 2 or not all(math.isfinite(t) and t >= 0 for t in taus):
            raise ValueError(f"peer servo_tau must be 2 finite values >= 0, got {taus!r}")
        if any(t > 0 for t in taus) and not all(t > 0 for t in taus):
            raise ValueError(f"the peers model servos on both axes or on none, got servo_tau {taus!r}")
        if len(self.limits) != 6:
            raise ValueError(f"peer limits must be xr_min, xr_max, r_min, r_max, v_xr_max, v_r_max, "
                             f"got {self.limits!r}")

    @property
    def servo(self) -> bool:
        """The prediction has velocity servos (extra states in the peers' models)."""
        return self.servo_tau[0] > 0

    @property
    def accel_bound(self) -> tuple[float, float] | None:
        """Per input the largest ``|vc - v|`` (m/s) the acceleration bound allows, or None."""
        if not self.input_bounds or not any(a > 0 for a in self.accel_max):
            return None
        return tuple(a * (tau if tau > 0 else self.dt) if a > 0 else math.inf
                     for a, tau in zip(self.accel_max, self.servo_tau))

    def as_message(self) -> dict:
        """The fields of the acados peer's configure message (JSON: no inf)."""
        bound = self.accel_bound
        return {"limits": list(self.limits), "servo_tau": list(self.servo_tau) if self.servo else None,
                "accel_bound": None if bound is None else [b if math.isfinite(b) else 1e9 for b in bound]}


def of(settings: RunSettings) -> PeerActuation:
    """The firmware's CONFIGURE prediction fields for these settings, for a peer."""
    known = settings.prediction()
    return PeerActuation(servo_tau=tuple(float(t) for t in known["servo_tau"][:2]),
                         limits=tuple(float(v) for v in known["limits"]),
                         accel_max=tuple(float(a) for a in known["accel_max"][:2]),
                         input_bounds=bool(settings.prediction_flags() & _input_bounds_flag()),
                         latency_s=float(known["latency_s"]), dt=settings.dt)


def _input_bounds_flag() -> int:
    from .. import protocol as proto

    return proto.CFG_INPUT_BOUNDS
