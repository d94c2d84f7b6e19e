"""The planar crane of the paper: a payload on a string under a moving robot.

Configurations ``q = [xm, ym, xr, r]``: the payload position (dynamic) and the
robot position on the line ``y = h0`` and the string length (kinematic).
Parameters are the values of the paper's experiment: payload mass 0.1244 kg, damping
0.05 N s/m, rail height h0 = 1 m.
"""
import casadi as ca

from ..model import MechanicalModel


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


CRANE = MechanicalModel(
    name="crane",
    dynamic=("xm", "ym"),
    kinematic=("xr", "r"),
    params={"m": 0.1244, "g": 9.81, "c": 0.05, "h0": 1.0},
    lagrangian=_lagrangian,
    constraints=_constraints,
    forces=_forces,
    description="planar crane: payload (xm, ym) hanging from robot xr at height h0 on a string of length r",
)
