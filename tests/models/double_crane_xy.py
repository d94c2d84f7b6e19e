"""A double-pendulum crane in Cartesian coordinates: a hook on the winch's string, the payload under it.

The robot at ``xr`` on a rail at height ``h0`` (kinematic) lets out a string of length ``r``
(kinematic) to a hook of mass ``m_h`` at ``(xh, yh)``; from the hook a second string of fixed length
``l2`` holds the payload of mass ``m`` at ``(xm, ym)``. Configurations ``q = (xh, yh, xm, ym, xr, r)``
with the two strings as holonomic constraints; linear damping ``c`` on the payload's velocity. The
tracked output is the payload position. tests/models/double_crane_angles.py is the same system in
minimal coordinates (the two strings' angles); tests/test_double_crane.py closes both.

The built-in reference is the crane's superellipse (virhc/models/crane.py) of the payload; the
reference map puts the robot and the hook straight above the payload.

Loaded by path; imports only :mod:`virhc.codegen.model`, casadi and math.
"""
import math

import casadi as ca

from virhc.codegen.model import KinematicLimits, MechanicalModel, ReferenceParam

L2 = 0.3  # m, the hook-to-payload string


def _lagrangian(q, qdot, p):
    kinetic = 0.5 * p["m_h"] * (qdot[0] ** 2 + qdot[1] ** 2) + 0.5 * p["m"] * (qdot[2] ** 2 + qdot[3] ** 2)
    return kinetic - p["g"] * (p["m_h"] * q[1] + p["m"] * q[3])


def _constraints(q, p):
    xh, yh, xm, ym, xr, r = (q[i] for i in range(6))
    return ca.vertcat(ca.sqrt((xh - xr) ** 2 + (yh - p["h0"]) ** 2) - r,
                      ca.sqrt((xm - xh) ** 2 + (ym - yh) ** 2) - p["l2"])


def _forces(q, qdot, p):
    return ca.vertcat(0.0, 0.0, -p["c"] * qdot[2], -p["c"] * qdot[3])


def _output(q, p):
    return q[2:4]


def _reference_cost(q, p):
    # The robot and the hook straight above the payload.
    return (q[4] - q[2]) ** 2 + (q[0] - q[2]) ** 2


def _reference_guess(y, p):
    return ca.vertcat(y[0], y[1] + p["l2"], y[0], y[1], y[0], p["h0"] - y[1] - p["l2"])


def _superellipse(t, r, p):
    tt = ca.fmin(t, r["tper"])
    th = 2.0 * math.pi * tt / r["tper"] + math.pi / 2.0
    e = 2.0 / r["n"]
    c, s = ca.cos(th), ca.sin(th)
    xm = ca.sign(c) * ca.fabs(c) ** e * r["rx"]
    ym = ca.sign(s) * ca.fabs(s) ** e * r["ry"] + (p["h0"] - r["r0"]) - r["ry"]
    return ca.vertcat(xm, ym)


def _rest_output(p):
    return ca.vertcat(0.0, p["h0"] - 1.0)


PARAMS = {"m_h": 0.1, "m": 0.1244, "g": 9.81, "c": 0.05, "h0": 1.0, "l2": L2}
LIMITS = {"xr": KinematicLimits(min=-1.0, max=1.0, speed=3.0, accel=20.0),
          "r": KinematicLimits(min=0.2, max=1.2, speed=2.0, accel=20.0)}
REFERENCE = {
    "rx": ReferenceParam(0.5, 0.0, 5.0, "m", "half-width"),
    "ry": ReferenceParam(0.125, 0.0, 5.0, "m", "half-height"),
    "n": ReferenceParam(2.5, 0.1, 100.0, "-", "power"),
    "tper": ReferenceParam(10.0, 0.1, 3600.0, "s", "period; the path holds its end point afterwards"),
    "r0": ReferenceParam(1.0, 0.5, 5.0, "m", "payload depth below the rail at the start"),
}
OUTPUT_RANGE = {"xm": (-0.95, 0.95), "ym": (-0.45, 0.45)}

MODEL = MechanicalModel(
    name="double_crane_xy",
    dynamic=("xh", "yh", "xm", "ym"),
    kinematic=("xr", "r"),
    params=PARAMS,
    lagrangian=_lagrangian,
    constraints=_constraints,
    forces=_forces,
    description="double-pendulum crane: hook (xh, yh) on string r from robot xr, payload (xm, ym) on l2 under it",
    limits=LIMITS,
    measured={"xh": 0.002, "yh": 0.002, "xm": 0.002, "ym": 0.002, "xr": 0.0005, "r": 0.0005},
    output=_output,
    output_names=("xm", "ym"),
    reference_cost=_reference_cost,
    reference_guess=_reference_guess,
    rest_output=_rest_output,
    builtin_reference=_superellipse,
    reference_params=REFERENCE,
    workspace={"xh": (-5.0, 5.0), "yh": (-5.0, 5.0), "xm": (-5.0, 5.0), "ym": (-5.0, 5.0),
               "xr": (-1.25, 1.25), "r": (0.001, 1.45)},
    output_range=OUTPUT_RANGE,
    units={"xh": "m", "yh": "m", "xm": "m", "ym": "m", "xr": "m", "r": "m", "m_h": "kg", "m": "kg",
           "g": "m/s^2", "c": "N s/m", "h0": "m", "l2": "m"},
    # As the crane's: the payload weighs most, the hook less, the robot and string follow.
    tuning={"q_diag": (10.0, 10.0, 100.0, 100.0, 0.1, 0.1) + (0.01,) * 4 + (0.1, 0.1),
            "p_diag": (10.0, 10.0, 100.0, 100.0, 0.1, 0.1) + (0.01,) * 4 + (0.1, 0.1),
            "r_diag": (0.1, 0.1)},
)
