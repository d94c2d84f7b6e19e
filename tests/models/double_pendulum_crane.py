"""A 12-state model in one file: the planar crane with a hook between the string and the payload.

A robot at ``xr`` on a rail at height ``h0`` lowers a hook (point mass ``mh``) on a string of
length ``r``; the payload (point mass ``m``) hangs a fixed ``l2`` under the hook on a second
string. Cartesian coordinates with two holonomic constraints (nq 6, nx 12: the size of model
the firmware's RAM sizing has to serve): the hook ``(xh, yh)`` and the payload ``(xp, yp)``
are dynamic, the robot and the string are kinematic inputs. Linear damping ``c`` on both
masses' velocities.

Controller facts as the crane's: the tracked output is the payload position; a reference maps
to the robot, the hook and the payload in one vertical line (cost ``(xr - xp)^2 + (xh - xp)^2``)
with the string ``h0 - yp - l2``; at rest the payload hangs 1 m below the rail. The built-in
reference is the crane's superellipse, its top where a string of ``r0`` puts the payload.

With the defaults the hook mode (the two masses swinging against each other) has a period of
about 0.47 s and the pendulum mode about 2 s.
"""
import math

import casadi as ca

from virhc.codegen.model import KinematicLimits, MechanicalModel, ReferenceParam
from virhc.models.crane import CRANE


def _lagrangian(q, qdot, p):
    kinetic = 0.5 * p["mh"] * (qdot[0] ** 2 + qdot[1] ** 2) + 0.5 * p["m"] * (qdot[2] ** 2 + qdot[3] ** 2)
    return kinetic - p["g"] * (p["mh"] * q[1] + p["m"] * q[3])


def _constraints(q, p):
    xh, yh, xp, yp, xr, r = (q[i] for i in range(6))
    return ca.vertcat(ca.sqrt((xh - xr) ** 2 + (yh - p["h0"]) ** 2) - r,
                      ca.sqrt((xp - xh) ** 2 + (yp - yh) ** 2) - p["l2"])


def _forces(q, qdot, p):
    return -p["c"] * qdot[0:4]


def _output(q, p):
    return q[2:4]


def _reference_cost(q, p):
    return (q[4] - q[2]) ** 2 + (q[0] - q[2]) ** 2


def _reference_guess(y, p):
    yh = y[1] + p["l2"]
    return ca.vertcat(y[0], yh, y[0], y[1], y[0], p["h0"] - yh)


def _superellipse(t, r, p):
    tt = ca.fmin(t, r["tper"])
    th = 2.0 * math.pi * tt / r["tper"] + math.pi / 2.0
    e = 2.0 / r["n"]
    c, s = ca.cos(th), ca.sin(th)
    xp = ca.sign(c) * ca.fabs(c) ** e * r["rx"]
    yp = ca.sign(s) * ca.fabs(s) ** e * r["ry"] + (p["h0"] - r["r0"] - p["l2"]) - r["ry"]
    return ca.vertcat(xp, yp)


def _rest_output(p):
    return ca.vertcat(0.0, p["h0"] - 1.0)


MODEL = MechanicalModel(
    name="dpcrane",
    dynamic=("xh", "yh", "xp", "yp"),
    kinematic=("xr", "r"),
    params={"mh": 0.05, "m": 0.1244, "l2": 0.3, "g": 9.81, "c": 0.05, "h0": 1.0},
    lagrangian=_lagrangian,
    constraints=_constraints,
    forces=_forces,
    description="crane with a hook: hook (xh, yh) on a string r from robot xr at height h0, payload (xp, yp) l2 under it",
    limits={"xr": KinematicLimits(min=-1.0, max=1.0, speed=3.0, accel=20.0),
            "r": KinematicLimits(min=0.3, max=1.2, speed=2.0, accel=20.0)},
    measured={"xh": 0.002, "yh": 0.002, "xp": 0.002, "yp": 0.002, "xr": 0.0005, "r": 0.0005},
    output=_output,
    output_names=("xp", "yp"),
    reference_cost=_reference_cost,
    reference_guess=_reference_guess,
    rest_output=_rest_output,
    builtin_reference=_superellipse,
    # The crane's superellipse, its top where a 0.7 m string puts the payload.
    reference_params={**CRANE.reference_params,
                      "r0": ReferenceParam(0.7, 1e-3, 5.0, "m", "string length at the start (top of the path)")},
    workspace={"xh": (-5.0, 5.0), "yh": (-5.0, 5.0), "xp": (-5.0, 5.0), "yp": (-5.0, 5.0),
               "xr": (-1.25, 1.25), "r": (0.001, 1.45)},
    output_range={"xp": (-0.95, 0.95), "yp": (-0.45, 0.35)},
    units={"xh": "m", "yh": "m", "xp": "m", "yp": "m", "xr": "m", "r": "m",
           "mh": "kg", "m": "kg", "l2": "m", "g": "m/s^2", "c": "N s/m", "h0": "m"},
    meanings={"xh": "hook horizontal position", "yh": "hook height", "xp": "payload horizontal position",
              "yp": "payload height", "xr": "robot position on the rail", "r": "string length to the hook",
              "mh": "hook mass", "m": "payload mass", "l2": "hook-to-payload string length",
              "g": "gravitational acceleration", "c": "linear damping on both masses", "h0": "rail height"},
    # State [q (6), p of the hook and payload (4), v of the robot and winch (2)]: as the crane's,
    # the payload weighs most, the hook, robot and string follow it, momenta and velocities little.
    tuning={"q_diag": (1.0, 1.0, 100.0, 100.0, 0.1, 0.1, 0.01, 0.01, 0.01, 0.01, 0.1, 0.1),
            "p_diag": (1.0, 1.0, 100.0, 100.0, 0.1, 0.1, 0.01, 0.01, 0.01, 0.01, 0.1, 0.1),
            "r_diag": (0.1, 0.1)},
)
