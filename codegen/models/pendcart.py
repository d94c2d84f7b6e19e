"""A second, deliberately different model: a pendulum on a kinematic cart.

One angle ``theta`` (dynamic, measured from hanging straight down) and the cart
position ``xc`` (kinematic), no holonomic constraint, viscous damping on the
joint. It exists to prove the VI, its derivatives and the emitter are generic.
"""
import casadi as ca

from ..model import MechanicalModel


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


PENDCART = MechanicalModel(
    name="pendcart",
    dynamic=("theta",),
    kinematic=("xc",),
    params={"m": 0.3, "l": 0.5, "g": 9.81, "c": 0.01},
    lagrangian=_lagrangian,
    constraints=_constraints,
    forces=_forces,
    description="pendulum of length l on a cart whose position xc is prescribed",
)
