"""The industrial crane: a gantry moving in x and z with a winch, a spherical-pendulum payload.

Configurations ``q = [xm, ym, zm, xr, zr, r]``: the payload position (dynamic; y is up) and
the hook's position (xr, zr) on the gantry plane y = h0 and the rope length r (kinematic).
One holonomic constraint, ``|payload - hook| = r``; nx = 12. Parameters as the planar crane's
(payload mass 0.1244 kg, damping 0.05 N s/m, h0 = 1 m).

Controller facts: both gantry axes run on [-1, 1] m at up to 3 m/s, the winch holds 0.3 to
1.5 m of rope at up to 2 m/s (all servos up to 20 m/s^2); every configuration is measured;
the tracked output is the payload position, and a payload reference maps to the hook straight
above it (cost (xr - xm)^2 + (zr - zm)^2): xr = xm, zr = zm, r = h0 - ym. The built-in
reference is a figure eight in the horizontal plane that rises and sinks once per period.
"""
import math

import casadi as ca

from ..codegen.model import KinematicLimits, MechanicalModel, ReferenceParam


def _lagrangian(q, qdot, p):
    return 0.5 * p["m"] * ca.sumsqr(qdot[0:3]) - p["m"] * p["g"] * q[1]


def _constraints(q, p):
    xm, ym, zm, xr, zr, r = (q[i] for i in range(6))
    return ca.sqrt((xm - xr) ** 2 + (ym - p["h0"]) ** 2 + (zm - zr) ** 2) - r


def _forces(q, qdot, p):
    return -p["c"] * qdot[0:3]


def _output(q, p):
    return q[0:3]


def _reference_cost(q, p):
    return (q[3] - q[0]) ** 2 + (q[4] - q[2]) ** 2


def _reference_guess(y, p):
    # The hook straight above the payload: the map's solution.
    return ca.vertcat(y[0], y[1], y[2], y[0], y[2], p["h0"] - y[1])


def _figure_eight(t, r, p):
    # x once and z twice per period: a figure eight; the payload rises by dy and back.
    w = 2.0 * math.pi / r["T"]
    return ca.vertcat(r["ax"] * ca.sin(w * t),
                      p["h0"] - r["r0"] + 0.5 * r["dy"] * (1.0 - ca.cos(w * t)),
                      r["az"] * ca.sin(2.0 * w * t))


_AXIS = dict(speed=3.0, accel=20.0)

CRANE3D = MechanicalModel(
    name="crane3d",
    dynamic=("xm", "ym", "zm"),
    kinematic=("xr", "zr", "r"),
    params={"m": 0.1244, "g": 9.81, "c": 0.05, "h0": 1.0},
    lagrangian=_lagrangian,
    constraints=_constraints,
    forces=_forces,
    description="gantry crane: payload (xm, ym, zm) on a rope of length r from a hook at (xr, h0, zr)",
    limits={"xr": KinematicLimits(min=-1.0, max=1.0, **_AXIS),
            "zr": KinematicLimits(min=-1.0, max=1.0, **_AXIS),
            "r": KinematicLimits(min=0.3, max=1.5, speed=2.0, accel=20.0)},
    measured={"xm": 0.002, "ym": 0.002, "zm": 0.002, "xr": 0.0005, "zr": 0.0005, "r": 0.0005},
    output=_output,
    output_names=("xm", "ym", "zm"),
    reference_cost=_reference_cost,
    reference_guess=_reference_guess,
    rest_output=lambda p: ca.vertcat(0.0, p["h0"] - 1.0, 0.0),
    builtin_reference=_figure_eight,
    reference_params={
        "ax": ReferenceParam(0.4, 0.0, 5.0, "m", "x amplitude of the figure eight"),
        "az": ReferenceParam(0.25, 0.0, 5.0, "m", "z amplitude (twice per period)"),
        "dy": ReferenceParam(0.2, -2.0, 2.0, "m", "rise of the payload at half period"),
        "T": ReferenceParam(12.0, 0.5, 3600.0, "s", "period"),
        "r0": ReferenceParam(1.0, 1e-3, 5.0, "m", "rope length at the start"),
    },
    # Where the rope can take the payload: below the gantry, within the hook's travel.
    output_range={"xm": (-0.95, 0.95), "ym": (-0.45, 0.65), "zm": (-0.95, 0.95)},
    workspace={"xm": (-5.0, 5.0), "ym": (-5.0, 5.0), "zm": (-5.0, 5.0),
               "xr": (-1.25, 1.25), "zr": (-1.25, 1.25), "r": (0.001, 1.75)},
    units={"xm": "m", "ym": "m", "zm": "m", "xr": "m", "zr": "m", "r": "m",
           "m": "kg", "g": "m/s^2", "c": "N s/m", "h0": "m"},
    meanings={"xm": "payload x", "ym": "payload height", "zm": "payload z",
              "xr": "hook x (gantry)", "zr": "hook z (trolley)", "r": "rope length",
              "m": "payload mass", "g": "gravitational acceleration",
              "c": "linear damping on the payload velocity", "h0": "gantry height"},
    # As the planar crane's: payload position first, hook and rope after, momenta and
    # velocities (zero reference, infeasible while moving) little.
    tuning={"q_diag": (100.0,) * 3 + (0.1,) * 3 + (0.01,) * 3 + (0.1,) * 3,
            "p_diag": (100.0,) * 3 + (0.1,) * 3 + (0.01,) * 3 + (0.1,) * 3,
            "r_diag": (0.1,) * 3,
            "meas_std": (3e-3,) * 3 + (1e-3,) * 3,
            "proc_std": (1e-3,) * 6 + (5e-3,) * 3 + (1e-2,) * 3},
)
