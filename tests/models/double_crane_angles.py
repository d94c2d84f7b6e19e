"""The double-pendulum crane of tests/models/double_crane_xy.py in minimal coordinates.

The same robot, winch, hook and payload, described by the angles of the two strings from the
vertical: ``th1`` (the winch's string, to the hook) and ``th2`` (the hook's string, to the payload),
with the robot ``xr`` and the string length ``r`` kinematic, and no constraint. The payload position,
the tracked output, is a nonlinear function of the configuration, so a diagonal state cost cannot
weigh it; the model's tuning gives no weights at all, and the output weight rule
(virhc.codegen.protocol.output_weight_rule, from ``output_range``) weighs the payload position through
the output cost.

Loaded by path; imports only :mod:`virhc.codegen.model`, casadi, math and the Cartesian model's
shared facts.
"""
import importlib.util
import math
from pathlib import Path

import casadi as ca

from virhc.codegen.model import MechanicalModel

_spec = importlib.util.spec_from_file_location("double_crane_xy", Path(__file__).with_name("double_crane_xy.py"))
_xy = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(_xy)


def _points(q, p):
    th1, th2, xr, r = q[0], q[1], q[2], q[3]
    xh, yh = xr + r * ca.sin(th1), p["h0"] - r * ca.cos(th1)
    return xh, yh, xh + p["l2"] * ca.sin(th2), yh - p["l2"] * ca.cos(th2)


def _velocities(q, qdot, p):
    """Hook and payload velocities (d/dt of _points)."""
    th1, th2, r = q[0], q[1], q[3]
    th1_d, th2_d, xr_d, r_d = qdot[0], qdot[1], qdot[2], qdot[3]
    xh_d = xr_d + r_d * ca.sin(th1) + r * ca.cos(th1) * th1_d
    yh_d = -r_d * ca.cos(th1) + r * ca.sin(th1) * th1_d
    return xh_d, yh_d, xh_d + p["l2"] * ca.cos(th2) * th2_d, yh_d + p["l2"] * ca.sin(th2) * th2_d


def _lagrangian(q, qdot, p):
    _, yh, _, ym = _points(q, p)
    vxh, vyh, vxm, vym = _velocities(q, qdot, p)
    kinetic = 0.5 * p["m_h"] * (vxh**2 + vyh**2) + 0.5 * p["m"] * (vxm**2 + vym**2)
    return kinetic - p["g"] * (p["m_h"] * yh + p["m"] * ym)


def _constraints(q, p):
    return ca.SX(0, 1)


def _forces(q, qdot, p):
    # Linear damping on the payload's velocity, F = -c v_m, as generalized forces on the angles:
    # F . d(payload)/d(th1), F . d(payload)/d(th2).
    th1, th2, r = q[0], q[1], q[3]
    _, _, vxm, vym = _velocities(q, qdot, p)
    fx, fy = -p["c"] * vxm, -p["c"] * vym
    return ca.vertcat(r * (fx * ca.cos(th1) + fy * ca.sin(th1)), p["l2"] * (fx * ca.cos(th2) + fy * ca.sin(th2)))


def _output(q, p):
    return ca.vertcat(*_points(q, p)[2:4])


def _reference_cost(q, p):
    # Both strings hanging straight down.
    return (1.0 - ca.cos(q[0])) + (1.0 - ca.cos(q[1]))


def _reference_guess(y, p):
    return ca.vertcat(0.0, 0.0, y[0], p["h0"] - y[1] - p["l2"])


MODEL = MechanicalModel(
    name="double_crane_th",
    dynamic=("th1", "th2"),
    kinematic=("xr", "r"),
    params=_xy.PARAMS,
    lagrangian=_lagrangian,
    constraints=_constraints,
    forces=_forces,
    description="double-pendulum crane in angles: string r at th1 from robot xr to the hook, l2 at th2 to the payload",
    limits=_xy.LIMITS,
    measured={"th1": 0.002, "th2": 0.002, "xr": 0.0005, "r": 0.0005},
    output=_output,
    output_names=("xm", "ym"),
    reference_cost=_reference_cost,
    reference_guess=_reference_guess,
    rest_output=_xy._rest_output,
    builtin_reference=_xy._superellipse,
    reference_params=_xy.REFERENCE,
    workspace={"th1": (-2 * math.pi, 2 * math.pi), "th2": (-2 * math.pi, 2 * math.pi),
               "xr": (-1.25, 1.25), "r": (0.001, 1.45)},
    output_range=_xy.OUTPUT_RANGE,
    units={"th1": "rad", "th2": "rad", "xr": "m", "r": "m", "xm": "m", "ym": "m", "m_h": "kg", "m": "kg",
           "g": "m/s^2", "c": "N s/m", "h0": "m", "l2": "m"},
)
