"""One model's compiled generated C, through the binding (virhc/host/core_binding.py, virhc_vi_<model>).

The names the tests call (``numbers("linearize", ...)``) are the generated functions'; matrices
come back column-major flattened, the order CasADi's own evaluation is compared in.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from virhc.host.core_binding import load_vi


class VIDriverError(RuntimeError):
    pass


def _f(a) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=float)


def _flat(*parts) -> np.ndarray:
    """Concatenated, each matrix column-major (as the generated code writes it)."""
    return np.concatenate([np.ravel(p, order="F") if np.ndim(p) == 2 else np.ravel(p) for p in parts])


class VIDriver:
    """The generated VI of ``model`` as built in ``build`` (or a module given directly)."""

    def __init__(self, build: Path | None, model: str, module=None):
        self.vi = module if module is not None else load_vi(model, build)

    def close(self) -> None:
        pass  # nothing to stop: the module lives in this process

    def numbers(self, fn: str, *arrays) -> np.ndarray:
        out = getattr(self.vi, fn)(*map(_f, arrays))
        return _flat(*out) if isinstance(out, tuple) else _flat(out)

    def step(self, x, u, prm) -> np.ndarray:
        return self.step_iterations(x, u, prm)[1]

    def step_iterations(self, x, u, prm) -> tuple[int, np.ndarray]:
        outcome, iterations, x_next, residual = self.vi.step(_f(x), _f(u), _f(prm))
        if outcome != "ok":
            raise VIDriverError(f"error {outcome} {iterations} {residual!r}")
        return iterations, x_next

    def reference_solve(self, y, prm) -> tuple[int, np.ndarray]:
        outcome, iterations, z, residual = self.vi.reference_solve(_f(y), _f(prm))
        if outcome != "ok":
            raise VIDriverError(f"error {outcome} {iterations} {residual!r}")
        return iterations, z

    def rollout(self, x0, prm, us, nx: int) -> np.ndarray:
        us = _f(us).reshape(-1, self.vi.nu)
        outcome, done, xs = self.vi.rollout(_f(x0), _f(prm), us)
        if outcome != "ok":
            raise VIDriverError(f"error {outcome} {done}")
        return xs.reshape(len(us), nx)

    def facts(self) -> dict:
        return self.vi.facts()
