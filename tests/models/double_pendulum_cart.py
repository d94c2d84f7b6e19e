"""A model in one file, outside the package: a double pendulum on a kinematic cart.

Two links hang from a cart at ``xc`` (kinematic, the input): a massless rod of length ``l1``
to a point mass ``m1``, and from there a massless rod of length ``l2`` to a point mass ``m2``
(the tip). The angles ``th1`` and ``th2`` (dynamic) are measured from hanging straight down,
each against the vertical (absolute angles). Viscous damping ``c`` acts in both joints, on the
relative rates: ``th1'`` in the cart's joint, ``th2' - th1'`` in the elbow. No holonomic
constraint.

Controller facts: the tracked output is the horizontal position of the tip,
``x_tip = xc + l1 sin(th1) + l2 sin(th2)``; a reference maps to the configuration of least
potential-energy shape ``(1 - cos th1) + (1 - cos th2)`` with the tip there, i.e. both links
hanging straight down under the target at ``xc = x_tip`` (unique: on the tangent space of the
output constraint the cost's Hessian is ``dth1^2 + dth2^2``). At rest the tip is at x = 0
(default rest output). The task: the tip follows a slow target moving to and fro,
``x_tip = a sin(2 pi t / T)``, a = 0.2 m, T = 6 s.

With the defaults (m1 = m2 = 0.2 kg, l1 = l2 = 0.3 m) the linearized modes about hanging down
have periods 2 pi / sqrt((g / l)(2 -+ sqrt 2)) = 1.43 s and 0.59 s: the target's 6 s period is
well below both, so following it needs little swing.

This file is loaded by path (``python -m virhc codegen --model tests/models/double_pendulum_cart.py``)
and imports only :mod:`virhc.codegen.model`, casadi and math.
"""
import math

import casadi as ca

from virhc.codegen.model import KinematicLimits, MechanicalModel, ReferenceParam


def _positions(q, p):
    th1, th2, xc = q[0], q[1], q[2]
    x1 = xc + p["l1"] * ca.sin(th1)
    y1 = -p["l1"] * ca.cos(th1)
    return x1, y1, x1 + p["l2"] * ca.sin(th2), y1 - p["l2"] * ca.cos(th2)


def _lagrangian(q, qdot, p):
    th1, th2 = q[0], q[1]
    th1_d, th2_d, xc_d = qdot[0], qdot[1], qdot[2]
    # Velocities of the two masses (d/dt of _positions).
    vx1 = xc_d + p["l1"] * ca.cos(th1) * th1_d
    vy1 = p["l1"] * ca.sin(th1) * th1_d
    vx2 = vx1 + p["l2"] * ca.cos(th2) * th2_d
    vy2 = vy1 + p["l2"] * ca.sin(th2) * th2_d
    _, y1, _, y2 = _positions(q, p)
    kinetic = 0.5 * p["m1"] * (vx1**2 + vy1**2) + 0.5 * p["m2"] * (vx2**2 + vy2**2)
    potential = p["g"] * (p["m1"] * y1 + p["m2"] * y2)
    return kinetic - potential


def _constraints(q, p):
    return ca.SX(0, 1)


def _forces(q, qdot, p):
    # Joint torques -c th1' (cart joint) and -c (th2' - th1') (elbow, equal and opposite on
    # the two links), as generalized forces on the absolute angles.
    w1, w2 = qdot[0], qdot[1] - qdot[0]
    return ca.vertcat(-p["c"] * w1 + p["c"] * w2, -p["c"] * w2)


def _output(q, p):
    return _positions(q, p)[2]


def _reference_cost(q, p):
    # The potential energy's shape (equal weights): both links hanging straight down.
    return (1.0 - ca.cos(q[0])) + (1.0 - ca.cos(q[1]))


def _moving_target(t, r, p):
    return r["a"] * ca.sin(2.0 * math.pi * t / r["T"])


MODEL = MechanicalModel(
    name="double_pendcart",  # <= 16 characters: INFO.model_name holds 16 (see the test)
    dynamic=("th1", "th2"),
    kinematic=("xc",),
    params={"m1": 0.2, "m2": 0.2, "l1": 0.3, "l2": 0.3, "g": 9.81, "c": 0.005},
    lagrangian=_lagrangian,
    constraints=_constraints,
    forces=_forces,
    description="double pendulum (point masses m1, m2 on links l1, l2) on a cart whose position xc is prescribed",
    limits={"xc": KinematicLimits(min=-1.0, max=1.0, speed=2.0, accel=10.0)},
    # Joint encoders to 2 mrad, the cart's encoder to 0.5 mm.
    measured={"th1": 0.002, "th2": 0.002, "xc": 0.0005},
    output=_output,
    output_names=("x_tip",),
    reference_cost=_reference_cost,
    builtin_reference=_moving_target,
    reference_params={"a": ReferenceParam(0.2, 0.0, 1.0, "m", "amplitude of the target's motion"),
                      "T": ReferenceParam(6.0, 0.5, 3600.0, "s", "period of the target's motion")},
    # Angles: a full turn either way is plausible; the rail widened by 0.25 m.
    workspace={"th1": (-2 * math.pi, 2 * math.pi), "th2": (-2 * math.pi, 2 * math.pi), "xc": (-1.25, 1.25)},
    units={"th1": "rad", "th2": "rad", "xc": "m", "m1": "kg", "m2": "kg", "l1": "m", "l2": "m",
           "g": "m/s^2", "c": "N m s/rad"},
    meanings={"th1": "upper link angle from hanging straight down",
              "th2": "lower link angle from hanging straight down",
              "xc": "cart position", "m1": "mass at the elbow", "m2": "mass at the tip",
              "l1": "upper link length", "l2": "lower link length",
              "g": "gravitational acceleration", "c": "viscous damping of each joint"},
    # State [th1, th2, xc, p_th1, p_th2, v_xc]. As pendcart: the cart position (under the
    # target in the reference) weighs most, the angles less (the links swing while the target
    # moves), the momenta and the cart velocity, whose zero reference a moving target cannot
    # meet, little.
    tuning={"q_diag": (10.0, 10.0, 100.0, 0.01, 0.01, 0.01),
            "p_diag": (10.0, 10.0, 100.0, 0.01, 0.01, 0.01),
            "r_diag": (0.1,)},
)
