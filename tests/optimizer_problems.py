"""Optimization problems shared by the optimizer tests, and the C++ optimizer through the binding."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from virhc import codegen
from virhc.codegen.servo_lag import ServoLagModel
from virhc.codegen.substeps import SubstepModel
from virhc.host import core_binding
from virhc.host.reference import Superellipse
from virhc.host.reference_optimizer import InputBarrier, OutputCost, QuadraticCost
from virhc.host.settings import Q_DIAG, R_DIAG

WEIGHTS_Q = np.array(Q_DIAG)
WEIGHTS_R = np.array(R_DIAG)


@dataclass
class Bounds:
    """Kinematic input bounds and barrier settings (inf / 0: a bound absent); see InputBarrier."""

    umin: tuple = (-np.inf, -np.inf)
    umax: tuple = (np.inf, np.inf)
    speed: tuple = (0.0, 0.0)
    accel: tuple = (0.0, 0.0)
    eps_start: float = 1e-2
    eps_final: float = 1e-4
    eps_factor: float = 0.1
    delta_per_eps: float = 1.0
    margin: float = 0.02

    def barrier(self, dt: float, accel_gain=None) -> InputBarrier:
        return InputBarrier(np.array(self.umin, float), np.array(self.umax, float), np.array(self.speed, float),
                            np.array(self.accel, float), dt, nd=2, nq=4, eps_start=self.eps_start,
                            eps_final=self.eps_final, eps_factor=self.eps_factor, delta_per_eps=self.delta_per_eps,
                            margin=self.margin, accel_gain=accel_gain)

    def settings(self) -> dict:
        """The binding's ``bounds`` argument (virhc/host/core_binding.py, optimize)."""
        return {"umin": np.array(self.umin, float), "umax": np.array(self.umax, float),
                "speed": np.array(self.speed, float), "accel": np.array(self.accel, float),
                "eps_start": self.eps_start, "eps_final": self.eps_final, "eps_factor": self.eps_factor,
                "delta_per_eps": self.delta_per_eps, "margin": self.margin}


@dataclass
class Problem:
    rate: float
    x0: np.ndarray
    xref: np.ndarray
    uref: np.ndarray
    guess: np.ndarray
    q: np.ndarray = field(default_factory=lambda: WEIGHTS_Q.copy())
    r: np.ndarray = field(default_factory=lambda: WEIGHTS_R.copy())
    p: np.ndarray = field(default_factory=lambda: WEIGHTS_Q.copy())  # the diagonal, or the whole matrix
    bounds: Bounds | None = None
    servo_tau: tuple | None = None  # the inputs act through velocity servos (virhc.codegen.servo_lag)
    y_weight: tuple | None = None  # W and W_N of the output cost (None: none)
    y_weight_terminal: tuple | None = None
    substeps: int = 1  # VI steps per interval (virhc.codegen.substeps)

    @property
    def dt(self) -> float:
        return 1.0 / self.rate

    @property
    def horizon(self) -> int:
        return len(self.uref)

    def model(self):
        if self.substeps > 1:
            return SubstepModel(codegen.load_model("crane", dt=self.dt / self.substeps), self.substeps)
        mdl = codegen.load_model("crane", dt=self.dt)
        return mdl if self.servo_tau is None else ServoLagModel(mdl, self.servo_tau)

    def cost(self) -> QuadraticCost:
        p = np.diag(self.p) if np.ndim(self.p) == 1 else np.asarray(self.p, float)
        out = None
        if self.y_weight is not None or self.y_weight_terminal is not None:
            zero = np.zeros(2)
            out = OutputCost(self.model(), np.array(self.y_weight if self.y_weight is not None else zero, float),
                             np.array(self.y_weight_terminal if self.y_weight_terminal is not None else zero, float))
        return QuadraticCost(np.diag(self.q), np.diag(self.r), p, self.xref, self.uref, out)

    def barrier(self) -> InputBarrier | None:
        if self.bounds is None:
            return None
        gain = None if self.servo_tau is None else self.model().accel_gain()
        return self.bounds.barrier(self.dt, gain)


def reference_window(rate: float, start: int, n: int, x0=None, ref=Superellipse()) -> Problem:
    """The window of ``n`` steps starting at tick ``start`` of the superellipse run."""
    dt = 1.0 / rate
    t = (start + np.arange(n + 1)) * dt
    qr = ref.configs(t)
    xref = np.zeros((n + 1, 8))
    xref[:, :4] = qr
    uref = qr[1:, 2:].copy()
    mdl = codegen.load_model("crane", dt=dt)
    if x0 is None:
        x0 = mdl.rest_state(qr[0])
    return Problem(rate, np.asarray(x0, float), xref, uref, uref.copy())


def full_horizon(rate: float, duration: float = 10.0) -> Problem:
    return reference_window(rate, 0, int(round(duration * rate)))


# Servos of the realistic plant (virhc/host/plant.py): 1.5 m/s on both axes.
SERVO_SPEED = (1.5, 1.5)


def bounded_problems() -> dict[str, Problem]:
    """Windows whose unconstrained optimum violates a bound (tests/test_constraints.py checks that),
    and one warm start that violates its bound from the first stage."""
    cases = {}
    pb = reference_window(30, 0, 15)  # the start asks 3.8 m/s of the robot
    pb.bounds = Bounds(speed=SERVO_SPEED)
    cases["speed 30 Hz N=15 at t=0"] = pb
    pb = reference_window(10, 0, 15)  # the robot goes to -0.38 m
    pb.bounds = Bounds(umin=(-0.25, 0.3), umax=(1.0, 1.5), speed=SERVO_SPEED)
    cases["position and speed 10 Hz N=15 at t=0"] = pb
    pb = reference_window(10, 20, 15)  # 3.3 m/s^2 asked of the robot
    pb.bounds = Bounds(accel=(2.0, 2.0))
    cases["acceleration 10 Hz N=15 at t=2 s"] = pb
    pb = reference_window(10, 20, 15)
    pb.bounds = Bounds(speed=SERVO_SPEED)
    pb.guess = pb.guess.copy()
    pb.guess[0, 0] += 0.3  # 3 m/s in the first step: twice the bound
    cases["infeasible warm start 10 Hz"] = pb
    return cases


def lqr_cost_to_go(pb: Problem) -> np.ndarray:
    """The LQR's cost-to-go about rest where ``pb``'s reference starts (SciPy's DARE of its
    weights): the terminal matrix of CONFIGURE terminal_lqr."""
    import scipy.linalg

    mdl = codegen.load_model("crane", dt=pb.dt)
    q_eq = pb.xref[0, :4]
    A, B = mdl.linearize(mdl.rest_state(q_eq), q_eq[2:])
    return scipy.linalg.solve_discrete_are(A, B, np.diag(pb.q), np.diag(pb.r))


def with_lqr_terminal(pb: Problem) -> Problem:
    pb.p = lqr_cost_to_go(pb)
    return pb


class OptimizerDriver:
    """The C++ optimizer of the build's core module (runtime/python/optimizer_binding.cpp)."""

    def __init__(self, build: Path):
        self.core = core_binding.load("crane", build)

    def optimize(self, pb: Problem, tol: float, schedule=(1, 2, 2), max_iterations: int = 50):
        first, first_iters, second = schedule
        f = lambda a: np.ascontiguousarray(a, dtype=float)
        out = self.core.optimize(pb.dt, f(pb.x0), f(pb.q), f(pb.r), f(pb.p), f(pb.xref), f(pb.uref), f(pb.guess),
                                  tol, first, first_iters, second, max_iterations,
                                  None if pb.bounds is None else pb.bounds.settings(),
                                  None if pb.servo_tau is None else f(pb.servo_tau),
                                  None if pb.y_weight is None else f(pb.y_weight),
                                  None if pb.y_weight_terminal is None else f(pb.y_weight_terminal), pb.substeps)
        out.setdefault("iterations", [])  # a failed start ran none
        out.setdefault("start", None)
        return out
