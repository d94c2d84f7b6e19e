"""The stable Python API: evaluate the same CasADi functions that are emitted to C.

    >>> import codegen
    >>> crane = codegen.load_model("crane", dt=0.1)
    >>> x1 = crane.step(x0, u0)              # same Newton loop as the C runtime
    >>> A, B = crane.linearize(x0, u0)
    >>> Hxx, Hxu, Huu = crane.hessian_z(x0, u0, z)

    >>> q = crane.reference_configuration([0.2, 0.1])   # the reference map, same Newton as C
    >>> x_rest = crane.rest_state(crane.rest_configuration())

NumPy in, NumPy out. A step with no solution raises :class:`VIStepError`; a
reference the map cannot reach raises :class:`ReferenceMapError`.
"""
from __future__ import annotations


import numpy as np

from .model import MechanicalModel
from ..models import get_model
from .vi import VIFunctions, build_vi

#: Newton loop settings shared with the C runtime (also written to the dims header).
NEWTON_TOL = 1e-12
NEWTON_MAX_ITER = 20
#: Newton settings of the reference map (2-norm of its KKT residual; also in the dims header).
REFERENCE_TOL = 1e-12
REFERENCE_MAX_ITER = 30


class VIStepError(RuntimeError):
    """The implicit VI step has no (real) solution or Newton did not converge."""

    def __init__(self, reason: str, x, u, iterations: int, residual: float):
        self.reason = reason
        self.iterations = iterations
        self.residual = residual
        super().__init__(
            f"VI step failed ({reason}) after {iterations} Newton iterations, "
            f"residual {residual:.3g}, at x={np.array2string(np.asarray(x), precision=4)}, "
            f"u={np.array2string(np.asarray(u), precision=4)}")


class ReferenceMapError(RuntimeError):
    """Newton on the reference map's KKT system did not converge (or left the reals)."""

    def __init__(self, reason: str, y, iterations: int, residual: float):
        self.reason = reason
        self.iterations = iterations
        self.residual = residual
        super().__init__(
            f"reference map failed ({reason}) after {iterations} Newton iterations, "
            f"residual {residual:.3g}, at y_ref={np.array2string(np.asarray(y), precision=4)}")


_BUILT: dict[str, VIFunctions] = {}


def _functions(model: MechanicalModel | str) -> VIFunctions:
    """The model's CasADi functions, built once per model content (its fingerprint), so a
    model file edited and loaded again gets new ones."""
    model = get_model(model) if isinstance(model, str) else model
    key = model.fingerprint()
    if key not in _BUILT:
        _BUILT[key] = build_vi(model)
    return _BUILT[key]


def _vec(value, n: int, what: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.size != n:
        raise ValueError(f"{what} must have {n} entries, got {arr.size}")
    return arr


class DiscreteModel:
    """One model's discrete system ``x_{k+1} = f(x_k, u_k)`` at a fixed ``dt``."""

    def __init__(self, model: MechanicalModel, dt: float, **params: float):
        if not (np.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a positive finite number, got {dt!r}")
        unknown = set(params) - set(model.params)
        if unknown:
            raise ValueError(f"unknown parameter(s) {sorted(unknown)} for model {model.name!r}; "
                             f"known: {list(model.params)}")
        self.model = model
        self.fn = _functions(model)
        self.dt = float(dt)
        values = {**model.params, **params}
        self.params = {"dt": self.dt, **{k: float(values[k]) for k in model.params}}
        self.prm = np.array([self.params[k] for k in model.param_names])
        d = self.fn.dims
        self.dims = d
        self.nx, self.nu, self.nq, self.nw = d.nx, d.nu, d.nq, d.nw
        self.ny, self.nref = d.ny, d.nref
        self.config_names = model.configs
        self.output_names = model.outputs
        self.input_names = list(model.kinematic)
        self.state_names = model.state_names

    def __repr__(self) -> str:
        return f"DiscreteModel({self.model.name!r}, dt={self.dt}, nx={self.nx}, nu={self.nu})"

    # -- the step ---------------------------------------------------------------
    def solve(self, x, u) -> tuple[np.ndarray, int]:
        """Converged ``w = (q2_dyn, lambda)`` and the Newton iterations it took."""
        x = _vec(x, self.nx, "x")
        u = _vec(u, self.nu, "u")
        w = np.asarray(self.fn.guess(x, u, self.prm)).reshape(-1)
        res = np.inf
        for it in range(1, NEWTON_MAX_ITER + 1):
            w_next, res = self.fn.newton(x, u, w, self.prm)
            res = float(res)
            w_next = np.asarray(w_next).reshape(-1)
            if not (np.isfinite(res) and np.all(np.isfinite(w_next))):
                raise VIStepError("non-finite Newton iterate", x, u, it, res)
            if res <= NEWTON_TOL:
                return w, it
            w = w_next
        raise VIStepError("Newton did not converge", x, u, NEWTON_MAX_ITER, res)

    def state(self, x, u, w) -> np.ndarray:
        """``x_{k+1}`` from ``x_k``, ``u_k`` and the step's converged ``w``."""
        return np.asarray(self.fn.state(x, u, w, self.prm)).reshape(-1)

    def step(self, x, u) -> np.ndarray:
        """``x_{k+1}`` from ``x_k`` and ``u_k = rho_{k+1}``; raises VIStepError."""
        w, _ = self.solve(x, u)
        return self.state(x, u, w)

    def _w(self, x, u, w):
        return self.solve(x, u)[0] if w is None else _vec(w, self.nw, "w")

    def linearize(self, x, u, w=None) -> tuple[np.ndarray, np.ndarray]:
        """``(A, B) = (df/dx, df/du)``; pass the converged ``w`` to skip the solve."""
        x, u = _vec(x, self.nx, "x"), _vec(u, self.nu, "u")
        a, b = self.fn.linearize(x, u, self._w(x, u, w), self.prm)
        return np.asarray(a), np.asarray(b)

    def hessian_z(self, x, u, z, w=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Second derivatives of ``z^T f(x, u)``: ``(Hxx, Hxu, Huu)``."""
        x, u = _vec(x, self.nx, "x"), _vec(u, self.nu, "u")
        z = _vec(z, self.nx, "z")
        out = self.fn.hessian_z(x, u, self._w(x, u, w), z, self.prm)
        return tuple(np.asarray(h) for h in out)

    def rest_state(self, q) -> np.ndarray:
        """The discrete state at configuration ``q`` after a step of standing still."""
        return np.asarray(self.fn.rest_state(_vec(q, self.nq, "q"), self.prm)).reshape(-1)

    # -- the tracked output and the reference map ---------------------------------
    def output(self, q) -> np.ndarray:
        """The tracked output ``y = h(q)``."""
        return np.asarray(self.fn.output(_vec(q, self.nq, "q"), self.prm)).reshape(-1)

    def output_jacobian(self, q) -> np.ndarray:
        """``dy/dq`` (ny x nq)."""
        return np.asarray(self.fn.output_jacobian(_vec(q, self.nq, "q"), self.prm)).reshape(
            self.ny, self.nq)

    def reference_kkt(self, y_ref, z) -> np.ndarray:
        """The reference map's KKT residual at ``z = [q, nu, lambda]``."""
        return np.asarray(self.fn.reference_kkt(_vec(y_ref, self.ny, "y_ref"), _vec(z, self.nref, "z"),
                                                self.prm)).reshape(-1)

    def reference_solve(self, y_ref, z0=None) -> tuple[np.ndarray, int]:
        """Converged ``z = [q, nu, lambda]`` of the reference map and its Newton iterations.

        The same loop as the runtime will run: from ``reference_guess`` (or ``z0``),
        apply ``reference_newton`` until the KKT residual's 2-norm at the current
        iterate is at most ``REFERENCE_TOL``.
        """
        y_ref = _vec(y_ref, self.ny, "y_ref")
        z = (np.asarray(self.fn.reference_guess(y_ref, self.prm)).reshape(-1) if z0 is None
             else _vec(z0, self.nref, "z0"))
        res = np.inf
        for it in range(1, REFERENCE_MAX_ITER + 1):
            z_next, res = self.fn.reference_newton(y_ref, z, self.prm)
            res = float(res)
            z_next = np.asarray(z_next).reshape(-1)
            if not (np.isfinite(res) and np.all(np.isfinite(z_next))):
                raise ReferenceMapError("non-finite Newton iterate", y_ref, it, res)
            if res <= REFERENCE_TOL:
                return z, it
            z = z_next
        raise ReferenceMapError("Newton did not converge", y_ref, REFERENCE_MAX_ITER, res)

    def reference_configuration(self, y_ref, q0=None) -> np.ndarray:
        """The configuration the reference map gives for output ``y_ref`` (optionally from ``q0``)."""
        z0 = None if q0 is None else np.r_[_vec(q0, self.nq, "q0"), np.zeros(self.nref - self.nq)]
        return self.reference_solve(y_ref, z0)[0][:self.nq]

    def rest_output(self) -> np.ndarray:
        """The output at rest (for LQR) at these parameters."""
        return np.asarray(self.fn.rest_output(self.prm)).reshape(-1)

    def builtin_reference(self, t, r=None) -> np.ndarray:
        """The model's built-in output reference at time(s) ``t`` (rows), with reference
        parameters ``r`` (default: the model's)."""
        rd = self.model.reference_defaults
        r = np.array([v.default for v in rd.values()]) if r is None else _vec(r, len(rd), "r")
        ts = np.atleast_1d(np.asarray(t, dtype=float))
        fn = self.fn.builtin_reference.map(ts.size)
        ys = np.asarray(fn(ts.reshape(1, -1), r, self.prm)).T.reshape(ts.size, self.ny)
        return ys[0] if np.ndim(t) == 0 else ys

    def rest_configuration(self) -> np.ndarray:
        """The rest configuration for LQR: the reference map at :meth:`rest_output`."""
        return self.reference_configuration(self.rest_output())

    # -- helpers for checks and plants -------------------------------------------
    def energy(self, q, qdot) -> float:
        """Total energy ``qdot . dL/dqdot - L`` of the continuous system."""
        return float(self.fn.energy(_vec(q, self.nq, "q"), _vec(qdot, self.nq, "qdot"), self.prm))

    def momentum(self, q, qdot) -> np.ndarray:
        """Continuous momentum ``dL/dqdot`` of the dynamic configurations."""
        return np.asarray(self.fn.momentum(_vec(q, self.nq, "q"), _vec(qdot, self.nq, "qdot"),
                                           self.prm)).reshape(-1)

    def state_from_continuous(self, q, qdot) -> np.ndarray:
        """A discrete state ``[q, p, v]`` from configurations and their velocities."""
        q, qdot = _vec(q, self.nq, "q"), _vec(qdot, self.nq, "qdot")
        return np.r_[q, self.momentum(q, qdot), qdot[self.model.nd:]]

    def constraint(self, q) -> np.ndarray:
        """Holonomic constraint values ``h(q)`` (empty for unconstrained models)."""
        return np.asarray(self.fn.constraint(_vec(q, self.nq, "q"), self.prm)).reshape(-1)

    # --- path constraints c(x, u) <= 0 (virhc/codegen/path_constraints.py) ---------------
    @property
    def npc(self) -> int:
        """Number of the model's path constraints (0 without)."""
        return self.model.npc

    def _path(self):
        if self.fn.path is None:
            raise ValueError(f"model {self.model.name!r} has no path constraints")
        return self.fn.path

    def path_scales(self) -> np.ndarray:
        """Each path constraint's scale (the barrier's slack is ``-c / scale``)."""
        return np.array(self.model.path_scales, float)

    def path_constraint(self, x, u) -> np.ndarray:
        """``c(x, u)`` (npc): the path constraints at one stage, <= 0 where they hold."""
        out = self._path().constraint(_vec(x, self.nx, "x"), _vec(u, self.nu, "u"), self.prm)
        return np.asarray(out).reshape(-1)

    def path_jacobian(self, x, u) -> tuple[np.ndarray, np.ndarray]:
        """``(dc/dx, dc/du)``: (npc x nx, npc x nu)."""
        cx, cu = self._path().jacobian(_vec(x, self.nx, "x"), _vec(u, self.nu, "u"), self.prm)
        return np.asarray(cx).reshape(self.npc, self.nx), np.asarray(cu).reshape(self.npc, self.nu)

    def path_hessian_w(self, x, u, wc) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Second derivatives ``(Hxx, Hxu, Huu)`` of ``wc' c(x, u)``."""
        out = self._path().hessian_w(_vec(x, self.nx, "x"), _vec(u, self.nu, "u"), _vec(wc, self.npc, "wc"),
                                     self.prm)
        return tuple(np.asarray(h) for h in out)

    # --- the cost output y(x, u) (virhc/codegen/cost_output.py) -------------------------------
    @property
    def nyc(self) -> int:
        """Entries of the cost output (default: the tracked outputs)."""
        return self.model.ny_cost

    def cost_output(self, x, u) -> np.ndarray:
        """``y(x, u)`` (nyc): the output the output cost weighs."""
        out = self.fn.cost.output(_vec(x, self.nx, "x"), _vec(u, self.nu, "u"), self.prm)
        return np.asarray(out).reshape(-1)

    def cost_jacobian(self, x, u) -> tuple[np.ndarray, np.ndarray]:
        """``(dy/dx, dy/du)``: (nyc x nx, nyc x nu)."""
        yx, yu = self.fn.cost.jacobian(_vec(x, self.nx, "x"), _vec(u, self.nu, "u"), self.prm)
        return np.asarray(yx).reshape(self.nyc, self.nx), np.asarray(yu).reshape(self.nyc, self.nu)

    def cost_hessian_w(self, x, u, wy) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Second derivatives ``(Hxx, Hxu, Huu)`` of ``wy' y(x, u)``."""
        out = self.fn.cost.hessian_w(_vec(x, self.nx, "x"), _vec(u, self.nu, "u"), _vec(wy, self.nyc, "wy"),
                                     self.prm)
        return tuple(np.asarray(h) for h in out)


def load_model(name: str, dt: float = 0.1, **params: float) -> DiscreteModel:
    """The shipped model ``name`` at step ``dt``; keyword arguments override parameters."""
    return DiscreteModel(get_model(name), dt, **params)
