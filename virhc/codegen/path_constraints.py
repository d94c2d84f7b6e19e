"""A model's path constraints ``c(x, u, prm) <= 0`` (its own and its state bounds) and their derivatives.

Emitted after the VI's and the reference map's functions in ``<name>_vi.c``, before the cost
output's (so nothing generated before them changes), and only for a model that declares path
constraints (``MechanicalModel.path_constraints``, ``state_bounds``); the dims header carries
``<NAME>_PATH_CONSTRAINTS`` (0 without). The
arguments are the optimizer's stage variables, the state ``x`` (its head is ``q``) and the
input ``u``, so the runtime needs no unpacking:

* ``<name>_vi_path_constraint(x, u, prm) -> c`` (npc),
* ``<name>_vi_path_jacobian(x, u, prm) -> (Cx, Cu)`` (npc x nx, npc x nu),
* ``<name>_vi_path_hessian_w(x, u, wc, prm) -> (Hxx, Hxu, Huu)``: the second derivatives of
  ``wc' c(x, u)``, the constraints' curvature contracted with a weight per constraint (as
  ``hessian_z`` contracts the step's with the adjoint).

The functions do not depend on the discretization: every discrete map has the same state.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from .model import MechanicalModel


@dataclass(frozen=True)
class PathFunctions:
    """The emitted path-constraint functions of one model (see module docstring)."""

    constraint: ca.Function
    jacobian: ca.Function
    hessian_w: ca.Function

    def emitted(self) -> list[ca.Function]:
        return [self.constraint, self.jacobian, self.hessian_w]


def path_functions(model: MechanicalModel) -> PathFunctions | None:
    """The path constraints' functions, or None for a model without path constraints."""
    if model.npc == 0:
        return None
    nq, nd, nk, nu = model.nq, model.nd, model.nk, model.nu
    prm, p = model.symbolic_params()
    x = ca.SX.sym("x", nq + nd + nk)
    u = ca.SX.sym("u", nu)
    c = model.path_constraint_expr(x, u, p)
    wc = ca.SX.sym("wc", model.npc)
    y = ca.vertcat(x, u)
    nx = x.numel()
    hess = ca.hessian(ca.dot(wc, c), y)[0]
    dense, name = ca.densify, model.name
    constraint = ca.Function(f"{name}_vi_path_constraint", [x, u, prm], [dense(c)], ["x", "u", "prm"], ["c"])
    jacobian = ca.Function(f"{name}_vi_path_jacobian", [x, u, prm],
                           [dense(ca.jacobian(c, x)), dense(ca.jacobian(c, u))], ["x", "u", "prm"], ["Cx", "Cu"])
    hessian_w = ca.Function(f"{name}_vi_path_hessian_w", [x, u, wc, prm],
                            [dense(hess[:nx, :nx]), dense(hess[:nx, nx:]), dense(hess[nx:, nx:])],
                            ["x", "u", "wc", "prm"], ["Hxx", "Hxu", "Huu"])
    return PathFunctions(constraint, jacobian, hessian_w)
