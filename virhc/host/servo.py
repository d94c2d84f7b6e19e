"""Velocity servos of the simulated plant: the robot carriage and the winch.

Each takes a velocity command (m/s) held constant over a control period and follows it as a
first-order lag with a speed and an acceleration limit:

    v' = clip((clip(v_cmd, -v_max, v_max) - v) / tau, -a_max, a_max)

``tau = 0`` is the ideal servo: the velocity becomes the (speed-limited) command at once, or,
if ``a_max`` is finite, ramps to it at ``a_max``. The speed limit acts on the command, so an
axis started faster than ``v_max`` slows down at the lag's (limited) rate, it is not clipped.

Over one period this response has a closed form: at most a constant-acceleration ramp (while
the lag would ask for more than ``a_max``) followed by an exponential approach (or a coast).
:meth:`VelocityServo.plan` returns those :class:`Piece` s, so the plant can integrate the
payload piece by piece with a smooth right-hand side on each: no stiff servo state, no kink
for the step-size control to trip on, and the ideal servo's positions are exact.
"""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Piece:
    """One smooth stretch ``[t0, t1]`` of a servo's motion, starting at ``(x0, v0)``.

    ``tau == 0``: constant acceleration ``accel``. ``tau > 0``: exponential approach of the
    velocity to ``target`` with time constant ``tau``.
    """

    t0: float
    t1: float
    x0: float
    v0: float
    accel: float = 0.0
    tau: float = 0.0
    target: float = 0.0

    def eval(self, t: float) -> tuple[float, float, float]:
        """Position, velocity and acceleration at time ``t``."""
        s = t - self.t0
        if self.tau == 0.0:
            a = self.accel
            return self.x0 + self.v0 * s + 0.5 * a * s * s, self.v0 + a * s, a
        e0 = self.target - self.v0
        decay = math.exp(-s / self.tau)
        # -expm1 keeps x accurate for s << tau.
        return (self.x0 + self.target * s + e0 * self.tau * math.expm1(-s / self.tau),
                self.target - e0 * decay, e0 / self.tau * decay)


class VelocityServo:
    """A velocity-commanded axis; ``x`` and ``v`` are its position and velocity now."""

    def __init__(self, tau: float, accel_max: float, speed_max: float, x0: float, v0: float = 0.0):
        if not (math.isfinite(tau) and tau >= 0):
            raise ValueError(f"servo tau must be finite and >= 0, got {tau!r}")
        if not accel_max > 0:
            raise ValueError(f"servo accel_max must be > 0 (inf = none), got {accel_max!r}")
        if not speed_max > 0:
            raise ValueError(f"servo speed_max must be > 0 (inf = none), got {speed_max!r}")
        self.tau, self.accel_max, self.speed_max = float(tau), float(accel_max), float(speed_max)
        self.x, self.v = float(x0), float(v0)

    @property
    def ideal(self) -> bool:
        """True when the velocity jumps to the command (an impulse on the payload)."""
        return self.tau == 0.0 and math.isinf(self.accel_max)

    def plan(self, t0: float, v_cmd: float, duration: float) -> list[Piece]:
        """The motion over ``[t0, t0 + duration]`` under ``v_cmd``; advances ``x, v`` to its end.

        For an ideal servo the single piece starts at the new velocity: the caller sees the
        jump as ``pieces[0].v0 != v`` (before the call).
        """
        t1 = t0 + duration
        vc = min(max(float(v_cmd), -self.speed_max), self.speed_max)
        pieces: list[Piece] = []
        x, v, t = self.x, self.v, t0
        if self.ideal:
            pieces.append(Piece(t, t1, x, vc))
        else:
            e0 = vc - v
            # While |e| / tau > a_max the acceleration saturates: ramp until |e| = a_max tau.
            t_ramp = (abs(e0) - self.accel_max * self.tau) / self.accel_max
            if t_ramp > 0:
                a = math.copysign(self.accel_max, e0)
                t_end = min(t + t_ramp, t1)
                ramp = Piece(t, t_end, x, v, accel=a)
                pieces.append(ramp)
                x, v, _ = ramp.eval(t_end)
                t = t_end
                if self.tau == 0.0 and t < t1:
                    v = vc  # the ramp ended exactly on the target; drop the round-off
            if t < t1:
                pieces.append(Piece(t, t1, x, v) if self.tau == 0.0
                              else Piece(t, t1, x, v, tau=self.tau, target=vc))
        self.x, self.v, _ = pieces[-1].eval(t1)
        return pieces
