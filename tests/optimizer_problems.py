"""Optimization problems shared by the optimizer tests, and the C++ driver wrapper."""
from __future__ import annotations

import subprocess
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import codegen
from host.reference import Superellipse
from host.reference_optimizer import QuadraticCost
from host.settings import Q_DIAG, R_DIAG

WEIGHTS_Q = np.array(Q_DIAG)
WEIGHTS_R = np.array(R_DIAG)


@dataclass
class Problem:
    rate: float
    x0: np.ndarray
    xref: np.ndarray
    uref: np.ndarray
    guess: np.ndarray
    q: np.ndarray = field(default_factory=lambda: WEIGHTS_Q.copy())
    r: np.ndarray = field(default_factory=lambda: WEIGHTS_R.copy())
    p: np.ndarray = field(default_factory=lambda: WEIGHTS_Q.copy())

    @property
    def dt(self) -> float:
        return 1.0 / self.rate

    @property
    def horizon(self) -> int:
        return len(self.uref)

    def model(self):
        return codegen.load_model("crane", dt=self.dt)

    def cost(self) -> QuadraticCost:
        return QuadraticCost(np.diag(self.q), np.diag(self.r), np.diag(self.p), self.xref, self.uref)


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


class OptimizerDriver:
    """The C++ optimizer through tests/cpp/optimizer_driver.cpp."""

    def __init__(self, build: Path):
        self.exe = build / "bin" / "optimizer_driver"

    def run(self, request: str) -> list[list[str]]:
        out = subprocess.run([str(self.exe)], input=request + "\n", capture_output=True, text=True, check=True)
        return [line.split() for line in out.stdout.splitlines()]

    def optimize(self, pb: Problem, tol: float, schedule=(1, 2, 2), max_iterations: int = 50):
        first, first_iters, second = schedule
        nums = np.concatenate([pb.x0, pb.q, pb.r, pb.p, pb.xref.ravel(), pb.uref.ravel(), pb.guess.ravel()])
        head = f"optimize {pb.dt!r} {pb.horizon} {tol!r} {first} {first_iters} {second} {max_iterations}"
        rows = self.run(head + " " + " ".join(repr(float(v)) for v in nums))
        result = {"iterations": [], "start": None}
        for row in rows:
            if row[0] == "start":
                result["start"] = float(row[1])
            elif row[0] == "iter":
                result["iterations"].append(dict(method=int(row[2]), cost=float(row[3]), dcost=float(row[4]),
                                                 trials=int(row[5]), converged=bool(int(row[6])),
                                                 status=int(row[7])))
            elif row[0] == "X":
                result["X"] = np.array(row[1:], float).reshape(pb.horizon + 1, 8)
            elif row[0] == "U":
                result["U"] = np.array(row[1:], float).reshape(pb.horizon, 2)
            elif row[0] == "done":
                result["done"] = " ".join(row[1:])
        return result
