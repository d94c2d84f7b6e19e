"""What the controller's prediction is told of the actuators and the sensor by default.

CONFIGURE ``servo_tau`` (the time constant of each kinematic input's velocity servo) and
``latency_s`` (the age of a measurement on arrival) make the firmware predict with the plant's
actuators and fuse each sample at the time it was taken (runtime/core/servo_lag.hpp, ekf.hpp);
the speed ``limits`` keep its commands within what the servos can do, and ``accel_max`` with
``flags`` input_bounds (where the scenario asks for it: ``limited``) make RHC plan within the
servos' acceleration too (docs/constraints.md). A run tells it what its
plant scenario has, as an engineer would tell it the servos' datasheet values and the camera's
measured delay: the ``nominal`` plant has ideal servos and no latency, so its runs send zeros
and the model's limits (the firmware's prediction of the paper, unchanged). A run file or the
command line may override any of these fields (``--servo-tau``, ``--latency``; 0 switches one off).

The estimator interpolates within one period, so a latency longer than the period is sent as
one period (the firmware refuses more).
"""
from __future__ import annotations

import math
from typing import Sequence


def known_actuation(servos: Sequence[tuple[float, float, float]], latency_s: float, limits: Sequence[float],
                    rate_hz: float) -> dict:
    """CONFIGURE ``servo_tau`` (one per input: the kinematic inputs' lags, then 0 for each force
    input), ``latency_s`` (at most one period) and ``limits`` (the model's ``limits``, per input
    min, max, then speed, with each kinematic speed at most its servo's) for a plant with these
    servos (``(tau, accel_max, speed_max)`` per kinematic input) and this latency."""
    nu = len(limits) // 3
    if len(servos) > nu:
        raise ValueError(f"{len(servos)} servos for {nu} inputs")
    pad = (0.0,) * (nu - len(servos))
    taus = tuple(float(tau) for tau, _, _ in servos) + pad
    accel = tuple(float(a) if math.isfinite(a) else 0.0 for _, a, _ in servos) + pad
    limits = list(map(float, limits))
    for i, (_, _, speed) in enumerate(servos):
        limits[2 * nu + i] = min(limits[2 * nu + i], float(speed))
    return {"servo_tau": taus, "latency_s": min(float(latency_s), 1.0 / rate_hz), "limits": tuple(limits),
            "accel_max": accel}



def known_actuation_of(plant, nk: int, limits: Sequence[float], rate_hz: float) -> dict:
    """:func:`known_actuation` of a :class:`virhc.host.model_plant.ModelPlantConfig`."""
    return known_actuation(plant.servo_settings(nk), plant.latency_s, limits, rate_hz)


def configure_flags_of(plant) -> int:
    """The CONFIGURE flag bits the plant's setup asks for: input_bounds where the servos'
    acceleration limit matters (``plan_within_limits``; only the optimizer can respect it:
    the final clamp knows positions and speeds, not how fast a servo can change its velocity),
    and with it terminal_lqr: under that bound a short window cannot undo in its last steps a
    swing it leaves behind, so its end is weighed by what the swing still costs (the LQR's
    cost-to-go; without it 15 steps at 30 Hz let the load run away on ``limited``)."""
    from . import protocol as proto

    return proto.CFG_INPUT_BOUNDS | proto.CFG_TERMINAL_LQR if plant.plan_within_limits else 0
