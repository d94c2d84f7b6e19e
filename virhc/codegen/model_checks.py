"""Checks of a model description that need its numbers, made before its C is generated.

:class:`virhc.codegen.model.MechanicalModel` checks what its fields say on their own (names,
sizes, ranges). What only shows once the model is evaluated is checked here, so that a model
that cannot work is refused at generation, naming the culprit, and not after it was built and
run ("Singular matrix" from the plant, a START refused for a reason that names no field):

* the holonomic constraints' Jacobian with respect to the dynamic configurations, and the
  output's and the constraints' Jacobians together, have full row rank at the reference
  map's guess and at its solution, for the rest output and for the built-in reference's start
  (a redundant constraint is refused, naming it, as is an output the constraints fix);
* the reference map has a solution at both outputs;
* both outputs lie within ``output_range`` (where the model gives one) and their
  configurations within the kinematic inputs' ``limits``;
* a warning for each input without a range or a speed limit (unlimited is allowed).

:func:`check_model` raises :class:`ModelCheckError` (a ValueError) and returns the warnings.
"""
from __future__ import annotations

import math

import casadi as ca
import numpy as np

from .model import MechanicalModel

#: Relative size of a singular value, against the largest, below which a Jacobian's rows count
#: as dependent.
RANK_TOL = 1e-9


class ModelCheckError(ValueError):
    """A model that cannot work; the message names the constraint, the input or the field."""


def _fmt(values) -> str:
    return "[" + ", ".join(f"{float(v):.6g}" for v in values) + "]"


def _first_dependent_row(jac: np.ndarray) -> int | None:
    """The first row of ``jac`` that depends on the rows before it (None: full row rank)."""
    kept: list[np.ndarray] = []
    scale = max(float(np.abs(jac).max(initial=0.0)), 1.0)
    for i, row in enumerate(jac):
        trial = np.array(kept + [row])
        s = np.linalg.svd(trial, compute_uv=False)
        if s.size < trial.shape[0] or s[-1] <= RANK_TOL * scale:
            return i
        kept.append(row)
    return None


class _Evaluator:
    """The model's constraint and output Jacobians and its reference map, at its defaults."""

    def __init__(self, model: MechanicalModel):
        from .api import REFERENCE_MAX_ITER, REFERENCE_TOL
        from .vi import Dims, _reference_functions

        self.model = model
        prm, p = model.symbolic_params()
        self.nc = model.n_constraints()
        dims = Dims(nd=model.nd, nk=model.nk, nc=self.nc, nprm=prm.numel(), ny=model.ny,
                    nr=len(model.reference_defaults), nf=model.nf)
        q = ca.SX.sym("q", model.nq)
        h = model.constraints_expr(q, p)
        self._h_jac = ca.Function("h_jac", [q, prm], [ca.densify(ca.jacobian(h, q))])
        (self._output, self._output_jac, self._guess, _, self._newton, self._rest,
         self._builtin) = _reference_functions(model, dims, prm, p, lambda qz: model.constraints_expr(qz, p))
        rate = model.tuning.get("rate_hz", (10.0,))[0] or 10.0
        self.prm = np.array([1.0 / rate] + [float(v) for v in model.params.values()])
        self.nref = dims.nref
        self.tol, self.max_iter = REFERENCE_TOL, REFERENCE_MAX_ITER

    def rest_output(self) -> np.ndarray:
        return np.asarray(self._rest(self.prm), float).reshape(-1)

    def reference_start(self) -> np.ndarray:
        r = [v.default for v in self.model.reference_defaults.values()]
        return np.asarray(self._builtin(0.0, r, self.prm), float).reshape(-1)

    def guess(self, y: np.ndarray) -> np.ndarray:
        return np.asarray(self._guess(y, self.prm), float).reshape(-1)[:self.model.nq]

    def constraint_jacobian(self, q: np.ndarray) -> np.ndarray:
        return np.asarray(self._h_jac(q, self.prm), float).reshape(self.nc, self.model.nq)

    def output_jacobian(self, q: np.ndarray) -> np.ndarray:
        return np.asarray(self._output_jac(q, self.prm), float).reshape(self.model.ny, self.model.nq)

    def reference_configuration(self, y: np.ndarray) -> np.ndarray | None:
        """The reference map's configuration at ``y`` by the runtime's Newton loop (None: none)."""
        z = np.asarray(self._guess(y, self.prm), float).reshape(-1)
        for _ in range(self.max_iter):
            z_next, res = self._newton(y, z, self.prm)
            res = float(res)
            z_next = np.asarray(z_next, float).reshape(-1)
            if not (math.isfinite(res) and np.all(np.isfinite(z_next))):
                return None
            if res <= self.tol:
                return z[:self.model.nq]
            z = z_next
        return None


def _check_ranks(ev: _Evaluator, q: np.ndarray, where: str, dynamic: bool) -> None:
    """Full row rank of the constraints' Jacobian (in the dynamic configurations when
    ``dynamic``: what the integrator's step needs where the system is; in all of them: what
    the reference map's Newton needs from its guess), then of it and the output's together."""
    model = ev.model
    if ev.nc:
        jac = ev.constraint_jacobian(q)
        if not np.all(np.isfinite(jac)):
            raise ModelCheckError(f"model {model.name!r}: the constraints' Jacobian is not finite at {where}, "
                                  f"q = {_fmt(q)}")
        in_what = f"the dynamic configurations {list(model.dynamic)}" if dynamic else "the configurations"
        bad = _first_dependent_row(jac[:, :model.nd] if dynamic else jac)
        if bad is not None:
            raise ModelCheckError(
                f"model {model.name!r}: constraint {bad} (entry {bad} of constraints(q, p), counted from 0) "
                f"is redundant: at {where}, q = {_fmt(q)}, its gradient in {in_what} depends on the "
                f"constraints before it, so the {'integrator' if dynamic else 'reference map'}'s equations "
                f"are singular; leave it out (or state the constraints independently)")
    jac = np.vstack([ev.constraint_jacobian(q), ev.output_jacobian(q)]) if ev.nc else ev.output_jacobian(q)
    bad = _first_dependent_row(jac)
    if bad is not None and bad >= ev.nc:
        name = model.outputs[bad - ev.nc]
        raise ModelCheckError(
            f"model {model.name!r}: output {name!r} cannot move independently at {where}, q = {_fmt(q)}: "
            f"its gradient depends on the constraints' and the outputs' before it, so the reference "
            f"map's equations are singular; track other outputs, or give a reference_guess away "
            f"from this singular configuration")


def _check_point(ev: _Evaluator, y: np.ndarray, what: str) -> None:
    """The output ``y`` (``what``: where it comes from) within ``output_range``, its reference
    map solvable with full-rank Jacobians, and its configuration within the inputs' limits."""
    model = ev.model
    if not np.all(np.isfinite(y)):
        raise ModelCheckError(f"model {model.name!r}: {what} y = {_fmt(y)} is not finite")
    for n, v in zip(model.outputs, y):
        if n in model.output_range:
            lo, hi = model.output_range[n]
            if not lo <= v <= hi:
                raise ModelCheckError(f"model {model.name!r}: {what} puts output {n!r} at {v:.6g}"
                                      f"{_unit(model, n)}, outside its output_range [{lo:g}, {hi:g}]")
    guess = ev.guess(y)
    _check_ranks(ev, guess, f"the reference guess of {what} y = {_fmt(y)}", dynamic=False)
    q = ev.reference_configuration(y)
    if q is None:
        raise ModelCheckError(f"model {model.name!r}: the reference map finds no configuration for {what} "
                              f"y = {_fmt(y)} from reference_guess q = {_fmt(guess)}: give a reference_guess "
                              f"nearer the solution, or an output the constraints allow")
    _check_ranks(ev, q, f"the reference configuration of {what} y = {_fmt(y)}", dynamic=True)
    for i, n in enumerate(model.kinematic):
        lim = model.limit(n)
        v = float(q[model.nd + i])
        if not lim.min <= v <= lim.max:
            raise ModelCheckError(f"model {model.name!r}: {what} y = {_fmt(y)} needs input {n!r} at {v:.6g}"
                                  f"{_unit(model, n)}, outside its limits [{lim.min:g}, {lim.max:g}]")


def _unit(model: MechanicalModel, name: str) -> str:
    unit = model.units.get(name, "")
    return f" {unit}" if unit else ""


def missing_limit_warnings(model: MechanicalModel) -> list[str]:
    """One warning per input without a range or a speed limit (the acceleration limit is
    planning data only, so its absence goes unsaid)."""
    out = []
    for n in model.inputs:
        kind = "force range" if n in model.force_inputs else "position range"
        if n not in model.limits:
            out.append(f"model {model.name!r}: input {n!r} has no limits: its {kind} and speed are unlimited "
                       f"(limits={{{n!r}: KinematicLimits(min, max, speed)}})")
            continue
        lim = model.limits[n]
        missing = ([kind] if math.isinf(lim.min) or math.isinf(lim.max) else []) + \
                  (["speed limit"] if math.isinf(lim.speed) else [])
        if missing:
            out.append(f"model {model.name!r}: input {n!r} has no {' and no '.join(missing)}: unlimited")
    return out


def check_model(model: MechanicalModel) -> list[str]:
    """Refuse a model that cannot work (:class:`ModelCheckError`, naming the culprit); return
    the warnings about what it leaves unlimited."""
    ev = _Evaluator(model)
    _check_point(ev, ev.rest_output(), "the rest output (rest_output)")
    _check_point(ev, ev.reference_start(), "the built-in reference's start (builtin_reference at t = 0)")
    return missing_limit_warnings(model)
