"""A pendulum on a cart written without ``constraints`` (and without ``forces``): "no
constraint" needs no ``ca.SX(0, 1)``. Generation goes through."""
import casadi as ca

from virhc.codegen.model import KinematicLimits, MechanicalModel


def _lagrangian(q, qdot, p):
    th, xc = q[0], q[1]
    thd, xcd = qdot[0], qdot[1]
    vx = xcd + p["l"] * ca.cos(th) * thd
    vy = p["l"] * ca.sin(th) * thd
    return 0.5 * p["m"] * (vx ** 2 + vy ** 2) + p["m"] * p["g"] * p["l"] * ca.cos(th)


MODEL = MechanicalModel(
    name="pend_plain",
    dynamic=("theta",),
    kinematic=("xc",),
    params={"m": 0.2, "l": 0.5, "g": 9.81},
    lagrangian=_lagrangian,
    limits={"xc": KinematicLimits(min=-1.0, max=1.0, speed=2.0)},
)
