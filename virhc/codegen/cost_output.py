"""A model's cost output ``y(x, u, prm)`` and its derivatives as CasADi functions.

The optimizer's output cost ``1/2 |y(x, u) - y_ref|_W^2`` (W diagonal: CONFIGURE ``y_weight``,
``y_weight_terminal``; runtime/core/cost.hpp) needs the output, its Jacobians for the gradient and
the Gauss-Newton Hessian ``Y' W Y``, and the output's own curvature contracted with the weighted
residual, ``sum_i (W (y - y_ref))_i Hess y_i``, the exact second-order rest a Newton direction adds
(as ``hessian_z`` contracts the step's with the adjoint). Every model has them: the default cost
output is the tracked output ``output(q)`` (``MechanicalModel.cost_output_expr``). Emitted after
every other function of ``<name>_vi.c``, so nothing generated before them changes:

* ``<name>_vi_cost_output(x, u, prm) -> y`` (nyc),
* ``<name>_vi_cost_jacobian(x, u, prm) -> (Yx, Yu)`` (nyc x nx, nyc x nu),
* ``<name>_vi_cost_hessian_w(x, u, wy, prm) -> (Hxx, Hxu, Huu)``: the second derivatives of
  ``wy' y(x, u)``.

The functions do not depend on the discretization: every discrete map has the same state.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from .model import MechanicalModel


@dataclass(frozen=True)
class CostFunctions:
    """The emitted cost-output functions of one model (see module docstring)."""

    output: ca.Function
    jacobian: ca.Function
    hessian_w: ca.Function

    def emitted(self) -> list[ca.Function]:
        return [self.output, self.jacobian, self.hessian_w]


def cost_functions(model: MechanicalModel) -> CostFunctions:
    """The cost output's functions (the tracked output's when the model declares none)."""
    nx, nu = model.nx, model.nu
    prm, p = model.symbolic_params()
    x = ca.SX.sym("x", nx)
    u = ca.SX.sym("u", nu)
    y = model.cost_output_expr(x, u, p)
    wy = ca.SX.sym("wy", model.ny_cost)
    hess = ca.hessian(ca.dot(wy, y), ca.vertcat(x, u))[0]
    dense, name = ca.densify, model.name
    output = ca.Function(f"{name}_vi_cost_output", [x, u, prm], [dense(y)], ["x", "u", "prm"], ["y"])
    jacobian = ca.Function(f"{name}_vi_cost_jacobian", [x, u, prm],
                           [dense(ca.jacobian(y, x)), dense(ca.jacobian(y, u))], ["x", "u", "prm"], ["Yx", "Yu"])
    hessian_w = ca.Function(f"{name}_vi_cost_hessian_w", [x, u, wy, prm],
                            [dense(hess[:nx, :nx]), dense(hess[:nx, nx:]), dense(hess[nx:, nx:])],
                            ["x", "u", "wy", "prm"], ["Hxx", "Hxu", "Huu"])
    return CostFunctions(output, jacobian, hessian_w)
