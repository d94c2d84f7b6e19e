"""A second, deliberately different model: a pendulum on a kinematic cart.

One angle ``theta`` (dynamic, measured from hanging straight down) and the cart
position ``xc`` (kinematic), no holonomic constraint, viscous damping on the
joint. It exists to prove the VI, its derivatives and the emitter are generic.

Controller facts: the tracked output is the horizontal position of the bob,
``x_tip = xc + l sin(theta)``; a reference maps to the configuration of least
potential energy with the bob there (cost ``1 - cos(theta)``), i.e. hanging
straight down under the cart at ``xc = x_tip``; at rest the bob is at x = 0. The task:
the bob follows a target moving to and fro, ``x_tip = a sin(2 pi t / T)``.
"""
import math

import casadi as ca

from ..codegen.model import KinematicLimits, MechanicalModel, ReferenceParam


def _lagrangian(q, qdot, p):
    th, th_d, xc_d = q[0], qdot[0], qdot[1]
    # Bob velocity: (xc_d + l cos(th) th_d, l sin(th) th_d).
    vx = xc_d + p["l"] * ca.cos(th) * th_d
    vy = p["l"] * ca.sin(th) * th_d
    return 0.5 * p["m"] * (vx**2 + vy**2) + p["m"] * p["g"] * p["l"] * ca.cos(th)


def _constraints(q, p):
    return ca.SX(0, 1)


def _forces(q, qdot, p):
    return -p["c"] * qdot[0:1]


def _output(q, p):
    return q[1] + p["l"] * ca.sin(q[0])


def _reference_cost(q, p):
    # Potential energy over m g l, up to a constant.
    return 1.0 - ca.cos(q[0])


def _moving_target(t, r, p):
    # A target moving to and fro: the bob follows x = a sin(2 pi t / T).
    return r["a"] * ca.sin(2.0 * math.pi * t / r["T"])


PENDCART = MechanicalModel(
    name="pendcart",
    dynamic=("theta",),
    kinematic=("xc",),
    params={"m": 0.3, "l": 0.5, "g": 9.81, "c": 0.01},
    lagrangian=_lagrangian,
    constraints=_constraints,
    forces=_forces,
    description="pendulum of length l on a cart whose position xc is prescribed",
    limits={"xc": KinematicLimits(min=-1.0, max=1.0, speed=2.0, accel=10.0)},
    measured={"theta": 0.002, "xc": 0.0005},
    output=_output,
    output_names=("x_tip",),
    reference_cost=_reference_cost,
    builtin_reference=_moving_target,
    reference_params={"a": ReferenceParam(0.3, 0.0, 1.0, "m", "amplitude of the target's motion"),
                      "T": ReferenceParam(4.0, 0.5, 3600.0, "s", "period of the target's motion")},
    workspace={"theta": (-2 * math.pi, 2 * math.pi), "xc": (-1.25, 1.25)},
    units={"theta": "rad", "xc": "m", "x_tip": "m", "m": "kg", "l": "m", "g": "m/s^2", "c": "N m s/rad"},
    # The cart position (under the target in the reference) weighs most, the angle less (the
    # bob swings while the target moves), momentum and cart velocity, whose zero reference a
    # moving target cannot meet, little.
    tuning={"q_diag": (10.0, 100.0, 0.01, 0.01), "p_diag": (10.0, 100.0, 0.01, 0.01), "r_diag": (0.1,)},
    meanings={"theta": "pendulum angle from hanging straight down", "xc": "cart position",
              "x_tip": "horizontal position of the bob",
              "m": "bob mass", "l": "pendulum length", "g": "gravitational acceleration",
              "c": "viscous damping of the joint"},
)
