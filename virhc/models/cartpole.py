"""A cart-pole pushed by a force: balanced upright while its tip follows a moving target.

Configurations ``q = [xc, theta]``, both dynamic: the cart on its rail and the pole's angle
from upright (a point mass mp at length l on a cart of mass mc). The input is a force input,
``F`` on the cart (a motor's push), not a prescribed configuration: the step's input is the
force held over the step, and the generalized forces are ``(F - b xc', -c theta')``.

Controller facts: the motor pushes at most 20 N either way and changes its force by at most
400 N/s; cart and angle are measured (encoder, 1 mm; 2 mrad); the tracked output is the pole
tip's horizontal position ``x_tip = xc + l sin(theta)``, and a reference maps to the pole
upright under the tip (cost ``1 - cos(theta)``), i.e. ``theta = 0, xc = x_tip``, where
standing still is an (unstable) equilibrium with no force. The task: balance upright and
follow a target moving to and fro, ``x_tip = a sin(2 pi t / T)``. Open loop (the reference
force, zero) the pole falls; LQR and RHC hold it.

Path constraint: the cart stays on its rail, ``|xc| <= 1.8 m`` (the rail's 2 m ends less the
cart's half-width), kept by RHC's barriers when its constraints are on (CONFIGURE flags
input_bounds); the nominal target (0.25 m to and fro) never comes near it.
"""
import math

import casadi as ca

from ..codegen.model import KinematicLimits, MechanicalModel, PathConstraints, ReferenceParam


def _lagrangian(q, qdot, p):
    th, xd, thd = q[1], qdot[0], qdot[1]
    kinetic = (0.5 * (p["mc"] + p["mp"]) * xd**2 + p["mp"] * p["l"] * ca.cos(th) * xd * thd
               + 0.5 * p["mp"] * p["l"] ** 2 * thd**2)
    return kinetic - p["mp"] * p["g"] * p["l"] * ca.cos(th)


def _constraints(q, p):
    return ca.SX(0, 1)


def _forces(q, qdot, p, f):
    # The motor's push and viscous friction on the cart; damping in the pole's joint.
    return ca.vertcat(f["F"] - p["b"] * qdot[0], -p["c"] * qdot[1])


def _output(q, p):
    return q[0] + p["l"] * ca.sin(q[1])


def _reference_cost(q, p):
    # Upright (theta = 0) is the least of 1 - cos(theta).
    return 1.0 - ca.cos(q[1])


def _reference_guess(y, p):
    return ca.vertcat(y[0], 0.0)


RAIL_HALF_LENGTH = 1.8  # m: where the cart's travel ends, 0.2 m inside the workspace bound


def _rail(q, u, p):
    # c <= 0 at both ends of the rail; affine in q, so the barrier's curvature is beta'' g g' alone.
    return ca.vertcat(q[0] - RAIL_HALF_LENGTH, -RAIL_HALF_LENGTH - q[0])


def _moving_target(t, r, p):
    return r["a"] * ca.sin(2.0 * math.pi * t / r["T"])


CARTPOLE = MechanicalModel(
    name="cartpole",
    dynamic=("xc", "theta"),
    kinematic=(),
    force_inputs=("F",),
    params={"mc": 1.0, "mp": 0.1, "l": 0.5, "g": 9.81, "b": 0.1, "c": 0.001},
    lagrangian=_lagrangian,
    constraints=_constraints,
    forces=_forces,
    description="cart-pole: a pole of length l upright on a cart pushed by a force F",
    limits={"F": KinematicLimits(min=-20.0, max=20.0, speed=400.0)},
    measured={"xc": 0.001, "theta": 0.002},
    output=_output,
    output_names=("x_tip",),
    reference_cost=_reference_cost,
    reference_guess=_reference_guess,
    builtin_reference=_moving_target,
    reference_params={"a": ReferenceParam(0.25, 0.0, 1.0, "m", "amplitude of the target's motion"),
                      "T": ReferenceParam(8.0, 1.0, 3600.0, "s", "period of the target's motion")},
    # The rail is 4 m long; a pole more than 90 degrees from upright has fallen.
    workspace={"xc": (-2.0, 2.0), "theta": (-0.5 * math.pi, 0.5 * math.pi)},
    # Scale: the rail's half-length, as an input bound's is half its range.
    path_constraints=PathConstraints(_rail, names=("rail_max", "rail_min"),
                                     scales=(RAIL_HALF_LENGTH, RAIL_HALF_LENGTH)),
    units={"xc": "m", "theta": "rad", "x_tip": "m", "F": "N",
           "mc": "kg", "mp": "kg", "l": "m", "g": "m/s^2", "b": "N s/m", "c": "N m s/rad"},
    meanings={"xc": "cart position", "theta": "pole angle from upright", "x_tip": "pole tip x",
              "F": "force on the cart", "mc": "cart mass", "mp": "pole (tip) mass", "l": "pole length",
              "g": "gravitational acceleration", "b": "cart friction", "c": "pole joint damping"},
    # Cart and angle weigh most, momenta little; the force is cheap next to the tracking.
    tuning={"q_diag": (100.0, 10.0, 0.1, 0.1), "p_diag": (100.0, 10.0, 0.1, 0.1), "r_diag": (0.01,),
            "meas_std": (2e-3, 3e-3), "proc_std": (1e-3, 1e-3, 1e-2, 1e-2),
            # The upright pole doubles its tilt in 0.15 s: 10 Hz is too slow to hold it, and an
            # RHC window shorter than about 1 s lets it lean away (measured: 15 steps fall).
            "rate_hz": (30.0,), "horizon": (30.0,)},
)
