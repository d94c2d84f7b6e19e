"""Cart-pole problems for the force bounds and the path constraints (tests/test_path_constraints.py),
and the cart-pole's C++ optimizer through its core module (build-cartpole/, VIRHC_MODEL=cartpole).

The cart-pole (virhc/models/cartpole.py) has one force input F (20 N either way) and a path
constraint, the rail |xc| <= 1.8 m. Each problem is one RHC window at 30 Hz, N = 30 (1 s, the
model's tuning), from rest, towards a cart position held constant over the window.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from virhc import codegen
from virhc.host import core_binding
from virhc.host.reference_optimizer import METHODS, InputBarrier, OutputCost, ProjectionOptimizer, QuadraticCost
from virhc.models.cartpole import CARTPOLE

RATE = 30.0
HORIZON = 30
FORCE_MAX = 20.0  # N: the model's limit of F
Q = np.array(CARTPOLE.tuning["q_diag"])
R = np.array(CARTPOLE.tuning["r_diag"])


@dataclass
class CartpoleProblem:
    x0_cart: float  # m, at rest with the pole upright
    target_cart: float  # m, the reference cart position over the window (pole upright)
    force_bounds: bool  # F within +-FORCE_MAX
    path: bool  # the rail
    y_weight: float = 0.0  # W = W_N on the pole tip's position x_tip (the tracked output): 0 none

    @property
    def dt(self) -> float:
        return 1.0 / RATE

    def model(self):
        return codegen.load_model("cartpole", dt=self.dt)

    def x0(self) -> np.ndarray:
        return self.model().rest_state(np.array([self.x0_cart, 0.0]))

    def xref(self) -> np.ndarray:
        xref = np.zeros((HORIZON + 1, 4))
        xref[:, 0] = self.target_cart
        return xref

    def uref(self) -> np.ndarray:
        return np.zeros((HORIZON, 1))

    def constrained(self) -> bool:
        return self.force_bounds or self.path

    def limits(self) -> tuple[np.ndarray, np.ndarray]:
        f = FORCE_MAX if self.force_bounds else np.inf
        return np.array([-f]), np.array([f])

    def barrier(self) -> InputBarrier | None:
        """The Python twin's barriers (None: unconstrained)."""
        if not self.constrained():
            return None
        lo, hi = self.limits()
        return InputBarrier(lo, hi, np.zeros(1), np.zeros(1), self.dt, nd=2, nq=2, nk=0,
                            path=self.model() if self.path else None)

    def checker(self) -> InputBarrier:
        """Every bound and the rail, to measure violations whatever the problem optimized."""
        return InputBarrier(np.array([-FORCE_MAX]), np.array([FORCE_MAX]), np.zeros(1), np.zeros(1), self.dt,
                            nd=2, nq=2, nk=0, path=self.model())

    def settings(self) -> dict | None:
        """The binding's ``bounds`` argument (None: unconstrained)."""
        if not self.constrained():
            return None
        lo, hi = self.limits()
        return {"umin": lo, "umax": hi, "path": 1.0 if self.path else 0.0}


PROBLEMS = {
    # The unconstrained plan runs the cart to 2.3 m, past the rail's end, with up to 81 N.
    "rail": CartpoleProblem(1.2, 2.3, force_bounds=False, path=True),
    # A 0.6 m step asks 46 N of the 20 N motor; the rail is far.
    "force": CartpoleProblem(0.0, 0.6, force_bounds=True, path=False),
    "rail and force": CartpoleProblem(1.2, 2.3, force_bounds=True, path=True),
    # An output cost on the pole tip, x_tip = xc + l sin(theta): nonlinear, so Newton's model has
    # the output's curvature too (alone, and with the rail and the motor's force).
    "tip output": CartpoleProblem(0.0, 0.6, force_bounds=False, path=False, y_weight=300.0),
    "tip output, rail and force": CartpoleProblem(1.2, 2.3, force_bounds=True, path=True, y_weight=300.0),
}


def python_optimize(pb: CartpoleProblem, tol=1e-6, max_iterations=80):
    """The Python twin with the schedule steepest once, then Newton."""
    w = np.array([pb.y_weight])
    output = OutputCost(pb.model(), w, w) if pb.y_weight else None
    opt = ProjectionOptimizer.from_guess(pb.model(), QuadraticCost(np.diag(Q), np.diag(R), np.diag(Q), pb.xref(),
                                                                   pb.uref(), output),
                                         pb.x0(), pb.uref(), tolerance=tol, barrier=pb.barrier())
    reps = []
    for i in range(max_iterations):
        rep = opt.iterate(METHODS[0 if i == 0 else 2])
        reps.append(rep)
        if rep.converged or rep.line_search_failed:
            break
    return opt, reps


def cartpole_build_dir() -> Path:
    return Path(os.environ.get("VIRHC_CARTPOLE_BUILD_DIR", Path(__file__).resolve().parent.parent / "build-cartpole"))


class CartpoleDriver:
    """The cart-pole's C++ optimizer (runtime/python/optimizer_binding.cpp)."""

    def __init__(self, build: Path):
        self.core = core_binding.load("cartpole", build)

    def optimize(self, pb: CartpoleProblem, tol=1e-6, max_iterations=80) -> dict:
        f = lambda a: np.ascontiguousarray(a, dtype=float)
        w = f([pb.y_weight]) if pb.y_weight else None
        out = self.core.optimize(pb.dt, f(pb.x0()), f(Q), f(R), f(Q), f(pb.xref()), f(pb.uref()), f(pb.uref()), tol,
                                 0, 1, 2, max_iterations, pb.settings(), None, w, w)
        out.setdefault("iterations", [])
        return out
