"""The crane with its payload's horizontal speed bounded: constraints on the VI state.

The midpoint VI's state carries the payload's discrete momentum ``p_xm``, not its velocity. Over
a step at speed v it is ``(m - c dt / 2) v``: the momentum ``m v`` less half the step's damping
impulse. So the speed bound ``|v| <= V_MAX`` is the state constraint
``|p_xm| / (m - c dt / 2) <= V_MAX``, a path constraint of the whole state (``state=True``).
The same as a box on the state, ``state_bounds={"p_xm": (-m V_MAX, m V_MAX)}``, would hold the
speed to ``m / (m - c dt / 2)`` times V_MAX: 2 % more at 10 Hz, the damping's share.

At a 4 s period the built-in reference asks for up to 0.94 m/s; the plan's bound keeps 0.6 m/s.
"""
import dataclasses

import casadi as ca

from virhc.codegen.model import PathConstraints
from virhc.models.crane import CRANE

V_MAX = 0.6  # m/s, what the plant's payload must never exceed
# The discrete momentum is the payload's mean velocity over a step; while it accelerates, its
# velocity at the step's end runs ahead of that mean (measured: 10 % at the start of the run at
# 10 Hz, when the payload goes from rest to the bound in two steps). The plan keeps a margin.
V_PLAN = 0.9 * V_MAX


def _payload_speed_over(x, u, p):
    v = x[CRANE.nq] / (p["m"] - 0.5 * p["c"] * p["dt"])
    return ca.vertcat(v - V_PLAN, -V_PLAN - v)


MODEL = dataclasses.replace(
    CRANE, name="crane_vmax",
    description="planar crane with the payload's horizontal speed bounded (a constraint on p_xm)",
    path_constraints=PathConstraints(_payload_speed_over, names=("v_xm_max", "v_xm_min"), scales=(0.1, 0.1),
                                     state=True),
)
