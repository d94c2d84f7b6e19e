"""Description of a mechanical system for the midpoint variational integrator.

A model names its configuration variables (dynamic ones are integrated, kinematic
ones are prescribed inputs), its parameters with default values, and gives three
symbolic callables built from CasADi expressions:

* ``lagrangian(q, qdot, prm)``: scalar L = T - V over all configurations,
* ``constraints(q, prm)``: holonomic constraints h(q) = 0 (may be empty),
* ``forces(q, qdot, prm)``: generalized forces on the dynamic configurations.

``prm`` is a dict from parameter name to a CasADi symbol, so the same
description yields code where parameters are run-time inputs.
Nothing here is specific to one system: the VI in :mod:`codegen.vi` is built
from any ``MechanicalModel``.
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from typing import Callable, Dict, Sequence

import casadi as ca

Expr = ca.SX
ParamDict = Dict[str, ca.SX]


@dataclass(frozen=True)
class MechanicalModel:
    """An immutable description of a mechanical system (see module docstring)."""

    name: str
    dynamic: Sequence[str]
    kinematic: Sequence[str]
    params: Dict[str, float]
    lagrangian: Callable[[Expr, Expr, ParamDict], Expr]
    constraints: Callable[[Expr, ParamDict], Expr]
    forces: Callable[[Expr, Expr, ParamDict], Expr]
    description: str = ""
    # Reasonable ranges for random test points near operating conditions.
    notes: Dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not self.name.isidentifier() or not self.name.islower():
            raise ValueError(f"model name {self.name!r} must be a lower-case C identifier")
        names = list(self.dynamic) + list(self.kinematic) + list(self.params)
        if len(set(names)) != len(names):
            raise ValueError(f"model {self.name!r}: configuration and parameter names must be unique")
        if "dt" in self.params:
            raise ValueError(f"model {self.name!r}: 'dt' is reserved for the time step")
        if not self.dynamic:
            raise ValueError(f"model {self.name!r} needs at least one dynamic configuration")

    @property
    def configs(self) -> list[str]:
        """All configuration names, dynamic first, as they appear in q."""
        return list(self.dynamic) + list(self.kinematic)

    @property
    def nd(self) -> int:
        return len(self.dynamic)

    @property
    def nk(self) -> int:
        return len(self.kinematic)

    @property
    def nq(self) -> int:
        return self.nd + self.nk

    @property
    def param_names(self) -> list[str]:
        """Names of the run-time parameter vector ``prm``: ``dt`` first, then the model's."""
        return ["dt"] + list(self.params)

    def symbolic_params(self) -> tuple[ca.SX, ParamDict]:
        """The parameter vector symbol and the name -> element dict the callables take."""
        prm = ca.SX.sym("prm", len(self.param_names))
        return prm, {n: prm[i] for i, n in enumerate(self.param_names)}

    def n_constraints(self) -> int:
        q = ca.SX.sym("q", self.nq)
        _, p = self.symbolic_params()
        return int(ca.vec(self.constraints(q, p)).numel())

    def fingerprint(self) -> str:
        """A hash of the model's symbolic content, names and default parameters.

        CasADi prints expressions deterministically, so the hash changes exactly
        when the physics, the layout or a default changes.
        """
        q = ca.SX.sym("q", self.nq)
        qd = ca.SX.sym("qd", self.nq)
        _, p = self.symbolic_params()
        text = "\n".join([
            self.name,
            ",".join(self.dynamic), ",".join(self.kinematic),
            ",".join(f"{k}={v!r}" for k, v in self.params.items()),
            str(self.lagrangian(q, qd, p)),
            str(self.constraints(q, p)),
            str(self.forces(q, qd, p)),
        ])
        return hashlib.sha256(text.encode()).hexdigest()[:16]
