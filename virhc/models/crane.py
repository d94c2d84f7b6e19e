"""The planar crane of the paper: a payload on a string under a moving robot.

Configurations ``q = [xm, ym, xr, r]``: the payload position (dynamic) and the
robot position on the line ``y = h0`` and the string length (kinematic).
Parameters are the values of the paper's experiment: payload mass 0.1244 kg, damping
0.05 N s/m, rail height h0 = 1 m.

Controller facts: the robot runs on x in [-1, 1] m at up to 3 m/s, the winch holds
0.3 to 1.5 m of string at up to 2 m/s (both servos up to 20 m/s^2); a camera
measures all four configurations; the tracked output is the payload position, and
a payload reference maps to the robot straight above it (cost (xr - xm)^2), i.e.
the closed-form inverse kinematics xr = xm, r = h0 - ym. At rest the payload hangs
1 m below the robot at x = 0. The built-in reference is the paper's superellipse.
"""
import math

import casadi as ca

from ..codegen.model import KinematicLimits, MechanicalModel, ReferenceParam


def _lagrangian(q, qdot, p):
    xm_d, ym_d = qdot[0], qdot[1]
    return 0.5 * p["m"] * (xm_d**2 + ym_d**2) - p["m"] * p["g"] * q[1]


def _constraints(q, p):
    # The payload stays at distance r from the robot at (xr, h0).
    xm, ym, xr, r = q[0], q[1], q[2], q[3]
    return ca.sqrt((xm - xr) ** 2 + (ym - p["h0"]) ** 2) - r


def _forces(q, qdot, p):
    # Linear damping on the payload velocity.
    return -p["c"] * qdot[0:2]


def _output(q, p):
    # The payload position.
    return q[0:2]


def _reference_cost(q, p):
    # The robot straight above the payload.
    return (q[2] - q[0]) ** 2


def _reference_guess(y, p):
    # The closed-form inverse kinematics is the map's solution: Newton starts there.
    return ca.vertcat(y[0], y[1], y[0], p["h0"] - y[1])


def _superellipse(t, r, p):
    # The paper's payload path: a superellipse |x/rx|^n + |y/ry|^n = 1 run once in tper
    # seconds from its top, then held; its top is where a string of length r0 hangs.
    tt = ca.fmin(t, r["tper"])
    th = 2.0 * math.pi * tt / r["tper"] + math.pi / 2.0
    e = 2.0 / r["n"]
    c, s = ca.cos(th), ca.sin(th)
    xm = ca.sign(c) * ca.fabs(c) ** e * r["rx"]
    ym = ca.sign(s) * ca.fabs(s) ** e * r["ry"] + (p["h0"] - r["r0"]) - r["ry"]
    return ca.vertcat(xm, ym)


def _rest_output(p):
    # Hanging at rest 1 m below the robot at x = 0.
    return ca.vertcat(0.0, p["h0"] - 1.0)


CRANE = MechanicalModel(
    name="crane",
    dynamic=("xm", "ym"),
    kinematic=("xr", "r"),
    params={"m": 0.1244, "g": 9.81, "c": 0.05, "h0": 1.0},
    lagrangian=_lagrangian,
    constraints=_constraints,
    forces=_forces,
    description="planar crane: payload (xm, ym) hanging from robot xr at height h0 on a string of length r",
    limits={"xr": KinematicLimits(min=-1.0, max=1.0, speed=3.0, accel=20.0),
            "r": KinematicLimits(min=0.3, max=1.5, speed=2.0, accel=20.0)},
    # A camera tracker: payload to 2 mm, robot and winch encoders to 0.5 mm.
    measured={"xm": 0.002, "ym": 0.002, "xr": 0.0005, "r": 0.0005},
    output=_output,
    output_names=("xm", "ym"),
    reference_cost=_reference_cost,
    reference_guess=_reference_guess,
    rest_output=_rest_output,
    builtin_reference=_superellipse,
    reference_params={
        "rx": ReferenceParam(0.5, 0.0, 5.0, "m", "half-width"),
        "ry": ReferenceParam(0.125, 0.0, 5.0, "m", "half-height"),
        "n": ReferenceParam(2.5, 0.1, 100.0, "-", "power"),
        "tper": ReferenceParam(10.0, 0.1, 3600.0, "s", "period; the path holds its end point afterwards"),
        "r0": ReferenceParam(1.0, 1e-3, 5.0, "m", "string length at the start (top of the path)"),
    },
    # The firmware's workspace (+-5 m), the rail widened by 0.25 m, and a string of 1 mm to
    # 1.75 m (the measured configurations are also held within 0.25 m of the configured limits).
    workspace={"xm": (-5.0, 5.0), "ym": (-5.0, 5.0), "xr": (-1.25, 1.25), "r": (0.001, 1.75)},
    # Where the string can take the payload: below the rail, within the robot's travel.
    output_range={"xm": (-0.95, 0.95), "ym": (-0.45, 0.65)},
    units={"xm": "m", "ym": "m", "xr": "m", "r": "m",
           "m": "kg", "g": "m/s^2", "c": "N s/m", "h0": "m"},
    meanings={"xm": "payload horizontal position", "ym": "payload height",
              "xr": "robot position on the rail", "r": "string length",
              "m": "payload mass", "g": "gravitational acceleration",
              "c": "linear damping on the payload velocity", "h0": "rail height"},
    # The cost weights every experiment here uses (the paper used one Q, R, P for all its runs
    # but does not print them): payload position weighs most, the robot and string follow it,
    # momenta and velocities (whose reference, zero, is infeasible) little. The EKF assumes
    # more measurement noise than the sensors' (margin for the tracker's latency).
    tuning={"q_diag": (100.0, 100.0, 0.1, 0.1, 0.01, 0.01, 0.1, 0.1),
            "p_diag": (100.0, 100.0, 0.1, 0.1, 0.01, 0.01, 0.1, 0.1),
            "r_diag": (0.1, 0.1),
            "meas_std": (3e-3, 3e-3, 1e-3, 1e-3),
            # 0.1 m/s on the kinematic velocities: a servo's velocity is the least certain part
            # of its prediction (docs/estimator.md has the sweep that chose it).
            "proc_std": (1e-3, 1e-3, 1e-3, 1e-3, 5e-3, 5e-3, 0.1, 0.1)},
)
