"""trep's midpoint variational integrator, its exact derivatives, as CasADi functions.

Discrete state ``x = [q (nq), p (nd dynamic momenta), v (nk kinematic velocities)]``,
input ``u = [rho_{k+1}, f_k]`` (the kinematic configurations at the next step, then the
force inputs held over the step, which enter ``f^-``), parameter
vector ``prm = [dt, model parameters...]``. One step solves for
``w = (q2_dyn, lambda)``:

    p1 + D1 Ld(q1, q2) + f^-(q1, q2) - Dh(q1)^T lambda = 0   (dynamic rows)
    h(q2) = 0

with ``Ld(q1, q2) = dt L((q1+q2)/2, (q2-q1)/dt)``, ``f^- = dt f``, ``f^+ = 0`` (what force
inputs add: ``f^- = f^+ = dt/2 f_in``, and ``p2`` gets ``f^+``) and
``q2 = [q2_dyn, u]``; then ``p2 = D2 Ld(q1, q2)`` (dynamic rows) and
``v2 = (u - rho1) / dt``.

The step is implicit, so no rootfinder is generated: the emitted functions take
the converged ``w`` as an input and the runtime runs the Newton loop itself
(CasADi's code-generatable rootfinder reports success when it did not converge).
Derivatives follow from the implicit function theorem at that ``w``:
``dw/dy = -R_w^{-1} R_y`` with ``y = (x, u)``; the second derivatives of
``z^T f(x, u)`` use the adjoint ``mu`` solving ``S_w^T z + R_w^T mu = 0`` and
``d2/dy2 = T^T Hess_{(y,w)}(z^T S + mu^T R) T`` with ``T = [I; dw/dy]``.

The model's tracked output ``y = h(q, prm)`` and its reference map are emitted
alongside. The reference map turns an output reference ``y_ref`` into the
configuration minimizing ``J(q)`` (``reference_cost``) subject to
``h(q) = y_ref`` and the holonomic constraints ``g(q) = 0``. Its unknowns are
``z = [q (nq), nu (ny), lambda (nc)]`` and its KKT residual is

    grad J(q) + h_q(q)^T nu + g_q(q)^T lambda = 0
    h(q) - y_ref = 0
    g(q) = 0

Like the step, it is implicit: the emitted ``reference_newton`` is one Newton
correction and the runtime iterates it from ``reference_guess``.
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from .model import MechanicalModel
from .cost_output import CostFunctions, cost_functions
from .path_constraints import PathFunctions, path_functions


@dataclass(frozen=True)
class Dims:
    """Sizes of one model's discrete system."""

    nd: int  # dynamic configurations
    nk: int  # kinematic configurations (the first inputs)
    nc: int  # holonomic constraints
    nprm: int  # run-time parameters, dt first
    ny: int = 0  # tracked outputs
    nr: int = 0  # parameters of the built-in reference
    nf: int = 0  # force inputs (after the kinematic ones)

    @property
    def nref(self) -> int:
        """Unknowns of the reference map ``z = [q, nu, lambda]``."""
        return self.nq + self.ny + self.nc

    @property
    def nq(self) -> int:
        return self.nd + self.nk

    @property
    def nx(self) -> int:
        return self.nq + self.nd + self.nk

    @property
    def nu(self) -> int:
        return self.nk + self.nf

    @property
    def nw(self) -> int:
        return self.nd + self.nc


@dataclass(frozen=True)
class VIFunctions:
    """The CasADi functions that are emitted to C and evaluated from Python."""

    dims: Dims
    guess: ca.Function  # (x, u, prm) -> w0
    newton: ca.Function  # (x, u, w, prm) -> (w_next, res): one correction, 2-norm residual at w
    state: ca.Function  # (x, u, w, prm) -> x_next
    linearize: ca.Function  # (x, u, w, prm) -> (A, B)
    hessian_z: ca.Function  # (x, u, w, z, prm) -> (Hxx, Hxu, Huu)
    rest_state: ca.Function  # (q, prm) -> x: at configuration q after a step of standing still
    energy: ca.Function  # (q, qdot, prm) -> E  (Python-side checks only)
    constraint: ca.Function  # (q, prm) -> h    (Python-side checks only)
    momentum: ca.Function  # (q, qdot, prm) -> dL/dqdot_dyn (continuous momentum, Python side)
    residual: ca.Function  # (x, u, w, prm) -> R: the step equations (multiple shooting baselines)
    # The tracked output and the reference map (emitted after the VI functions, so
    # the VI functions' generated bodies do not depend on them).
    output: ca.Function  # (q, prm) -> y
    output_jacobian: ca.Function  # (q, prm) -> dy/dq (ny x nq)
    reference_guess: ca.Function  # (y, prm) -> z0 = [q0, 0, 0]
    reference_kkt: ca.Function  # (y, z, prm) -> R: the KKT residual of the reference map
    reference_newton: ca.Function  # (y, z, prm) -> (z_next, res): one correction, 2-norm of R at z
    rest_output: ca.Function  # (prm) -> y_rest: the output at rest
    builtin_reference: ca.Function  # (t, r, prm) -> y_ref: the model's built-in output reference
    # The path constraints' functions (virhc/codegen/path_constraints.py), None without; emitted
    # last, so nothing generated before them changes.
    path: PathFunctions | None = None
    # The cost output's functions (virhc/codegen/cost_output.py), every model's; emitted after the
    # path constraints', so nothing generated before them changes.
    cost: CostFunctions | None = None

    def emitted(self) -> list[ca.Function]:
        """The functions that go into generated C, in file order."""
        return [self.guess, self.newton, self.state, self.linearize, self.hessian_z,
                self.rest_state, self.output, self.output_jacobian, self.reference_guess,
                self.reference_kkt, self.reference_newton, self.rest_output, self.builtin_reference
                ] + ([] if self.path is None else self.path.emitted()) + (
                    [] if self.cost is None else self.cost.emitted())


def _sym(name: str, n: int) -> ca.SX:
    return ca.SX.sym(name, n)


def build_vi(model: MechanicalModel, force_split: str = "symmetric") -> VIFunctions:
    """Build the midpoint VI of ``model`` and its derivatives (see module docstring).

    ``force_split="left"`` puts the force inputs' impulse on the left end too (trep's
    ``f^- = dt f``, ``f^+ = 0`` for every force: the ``vi-left`` discretization of
    virhc/codegen/discretizations.py); the default is the symmetric split described above.
    """
    if force_split not in ("symmetric", "left"):
        raise ValueError(f"force_split must be 'symmetric' or 'left', got {force_split!r}")
    nd, nk, nq, nf = model.nd, model.nk, model.nq, model.nf
    prm, p = model.symbolic_params()
    dt = p["dt"]

    q1 = _sym("q1", nq)
    p1 = _sym("p1", nd)
    v1 = _sym("v1", nk)
    x = ca.vertcat(q1, p1, v1)
    u = _sym("u", nk + nf)
    rho2 = u[:nk] if nk else ca.SX(0, 1)  # the kinematic configurations at the next step
    f_in = u[nk:]  # the force inputs, held over the step (f^- carries them, as all forces)

    def constraints(q):
        return model.constraints_expr(q, p)

    nc = int(constraints(q1).numel())
    dims = Dims(nd=nd, nk=nk, nc=nc, nprm=prm.numel(), ny=model.ny,
                nr=len(model.reference_defaults), nf=nf)
    w = _sym("w", dims.nw)
    q2 = ca.vertcat(w[:nd], rho2)
    lam = w[nd:] if nc else ca.SX(0, 1)

    # The discrete Lagrangian needs q1 and q2 as independent symbols to differentiate.
    qa, qb = _sym("qa", nq), _sym("qb", nq)
    qmid, qvel = (qa + qb) / 2, (qb - qa) / dt
    ld = dt * model.lagrangian(qmid, qvel, p)
    d2ld = ca.Function("d2ld", [qa, qb, prm], [ca.gradient(ld, qb)[:nd]])
    if nf:
        # The passive forces as trep (f^- = dt f, f^+ = 0); what the force inputs add is split
        # evenly between the ends of the step (f^- = f^+ = dt/2 f_in), second order in them:
        # an actuator's push over a step is the system's main input, not a small damping.
        fa = _sym("fa", nf)
        f_all = model.forces_expr(qmid, qvel, p, fa)
        f_passive = ca.substitute(f_all, fa, ca.DM.zeros(nf))
        fminus = dt * (f_passive + 0.5 * (f_all - f_passive))
        fplus = 0.5 * dt * (f_all - f_passive)
        if force_split == "left":
            fminus, fplus = dt * f_all, ca.SX.zeros(nd)
        d1ld = ca.Function("d1ld", [qa, qb, fa, prm], [ca.gradient(ld, qa)[:nd] + fminus])
        d1ld_step = d1ld(q1, q2, f_in, prm)
        p2 = ca.Function("p2", [qa, qb, fa, prm], [ca.gradient(ld, qb)[:nd] + fplus])(q1, q2, f_in, prm)
    else:
        fminus = dt * model.forces_expr(qmid, qvel, p)
        d1ld = ca.Function("d1ld", [qa, qb, prm], [ca.gradient(ld, qa)[:nd] + fminus])
        d1ld_step = d1ld(q1, q2, prm)
        p2 = d2ld(q1, q2, prm)

    dyn_rows = p1 + d1ld_step
    if nc:
        dyn_rows -= ca.jacobian(constraints(q1), q1)[:, :nd].T @ lam
    residual = ca.vertcat(dyn_rows, constraints(q2))
    r_w = ca.jacobian(residual, w)

    # Initial guess: invert the Legendre transform at q1 for the dynamic velocity,
    # exact for kinetic energies quadratic in the velocity.
    qd_dyn = _sym("qd_dyn", nd)
    v_next = (rho2 - q1[nd:]) / dt
    mom = ca.gradient(model.lagrangian(q1, ca.vertcat(qd_dyn, v_next), p), qd_dyn)
    qd0 = ca.solve(ca.jacobian(mom, qd_dyn), -ca.substitute(mom, qd_dyn, ca.DM.zeros(nd)) + p1)
    qd0 = ca.substitute(qd0, qd_dyn, ca.DM.zeros(nd))
    w0 = ca.vertcat(q1[:nd] + dt * qd0, ca.DM.zeros(nc))

    x_next = ca.vertcat(w[:nd], rho2, p2, v_next)

    y = ca.vertcat(x, u)
    w_y = -ca.solve(r_w, ca.jacobian(residual, y))
    s_y = ca.jacobian(x_next, y) + ca.jacobian(x_next, w) @ w_y
    nx = dims.nx
    a_mat, b_mat = s_y[:, :nx], s_y[:, nx:]

    z = _sym("z", nx)
    mu = _sym("mu", dims.nw)
    phi = ca.dot(z, x_next) + ca.dot(mu, residual)
    mu_value = -ca.solve(r_w.T, ca.jacobian(x_next, w).T @ z)
    yw = ca.vertcat(y, w)
    t_mat = ca.vertcat(ca.SX.eye(y.numel()), w_y)
    hess = t_mat.T @ ca.hessian(phi, yw)[0] @ t_mat
    hess = ca.substitute(hess, mu, mu_value)

    name = model.name
    dense = ca.densify
    in_xu = [x, u]
    guess = ca.Function(f"{name}_vi_guess", [x, u, prm], [dense(w0)],
                        ["x", "u", "prm"], ["w0"])
    newton = ca.Function(
        f"{name}_vi_newton", [x, u, w, prm],
        # The 2-norm (not fmax) so that a NaN residual can never look converged.
        [dense(w - ca.solve(r_w, residual)), ca.norm_2(residual)],
        ["x", "u", "w", "prm"], ["w_next", "res"])
    state = ca.Function(f"{name}_vi_state", in_xu + [w, prm], [dense(x_next)],
                        ["x", "u", "w", "prm"], ["x_next"])
    linearize = ca.Function(f"{name}_vi_linearize", in_xu + [w, prm],
                            [dense(a_mat), dense(b_mat)],
                            ["x", "u", "w", "prm"], ["A", "B"])
    hessian_z = ca.Function(
        f"{name}_vi_hessian_z", in_xu + [w, z, prm],
        [dense(hess[:nx, :nx]), dense(hess[:nx, nx:]), dense(hess[nx:, nx:])],
        ["x", "u", "w", "z", "prm"], ["Hxx", "Hxu", "Huu"])

    # p = D2 Ld(q, q) is the momentum of a system that stood still for a step; it is
    # not zero under gravity because p excludes the constraint impulse at the node.
    qs = _sym("q", nq)
    rest_state = ca.Function(f"{name}_vi_rest_state", [qs, prm],
                             [dense(ca.vertcat(qs, d2ld(qs, qs, prm), ca.DM.zeros(nk)))],
                             ["q", "prm"], ["x"])

    qds = _sym("qdot", nq)
    lag = model.lagrangian(qs, qds, p)
    energy = ca.Function(f"{name}_energy", [qs, qds, prm],
                         [ca.dot(qds, ca.gradient(lag, qds)) - lag], ["q", "qdot", "prm"], ["E"])
    constraint = ca.Function(f"{name}_constraint", [qs, prm], [dense(constraints(qs))],
                             ["q", "prm"], ["h"])
    momentum = ca.Function(f"{name}_momentum", [qs, qds, prm], [ca.gradient(lag, qds)[:nd]],
                           ["q", "qdot", "prm"], ["p"])
    residual_fn = ca.Function(f"{name}_vi_residual", [x, u, w, prm], [residual], ["x", "u", "w", "prm"], ["R"])
    ref = _reference_functions(model, dims, prm, p, constraints)
    return VIFunctions(dims, guess, newton, state, linearize, hessian_z, rest_state, energy,
                       constraint, momentum, residual_fn, *ref, path=path_functions(model),
                       cost=cost_functions(model))


def _reference_functions(model: MechanicalModel, dims: Dims, prm: ca.SX, p, constraints):
    """output, output_jacobian, reference_guess, reference_kkt, reference_newton, rest_output,
    builtin_reference."""
    name, nq, ny, nc = model.name, dims.nq, dims.ny, dims.nc
    dense = ca.densify
    q = _sym("q", nq)
    y_ref = _sym("y", ny)
    z = _sym("z", dims.nref)
    y_q = model.output_expr(q, p)
    output = ca.Function(f"{name}_vi_output", [q, prm], [dense(y_q)], ["q", "prm"], ["y"])
    output_jacobian = ca.Function(f"{name}_vi_output_jacobian", [q, prm],
                                  [dense(ca.jacobian(y_q, q))], ["q", "prm"], ["Jy"])

    qz, nu, lam = z[:nq], z[nq:nq + ny], z[nq + ny:]
    y_z = model.output_expr(qz, p)
    g_z = constraints(qz)
    lagr = model.reference_cost_expr(qz, p) + ca.dot(nu, y_z)
    if nc:
        lagr += ca.dot(lam, g_z)
    kkt = ca.vertcat(ca.gradient(lagr, qz), y_z - y_ref, g_z)
    kkt_z = ca.jacobian(kkt, z)
    z0 = ca.vertcat(model.reference_guess_expr(y_ref, p), ca.DM.zeros(ny + nc))
    reference_guess = ca.Function(f"{name}_vi_reference_guess", [y_ref, prm], [dense(z0)],
                                  ["y", "prm"], ["z0"])
    reference_kkt = ca.Function(f"{name}_vi_reference_kkt", [y_ref, z, prm], [dense(kkt)],
                                ["y", "z", "prm"], ["R"])
    reference_newton = ca.Function(
        f"{name}_vi_reference_newton", [y_ref, z, prm],
        [dense(z - ca.solve(kkt_z, kkt)), ca.norm_2(kkt)],
        ["y", "z", "prm"], ["z_next", "res"])
    rest_output = ca.Function(f"{name}_vi_rest_output", [prm], [dense(model.rest_output_expr(p))],
                              ["prm"], ["y"])
    t = _sym("t", 1)
    r, r_named = model.symbolic_reference_params()
    builtin = ca.Function(f"{name}_vi_builtin_reference", [t, r, prm],
                          [dense(model.builtin_reference_expr(t, r_named, p))], ["t", "r", "prm"], ["y"])
    return output, output_jacobian, reference_guess, reference_kkt, reference_newton, rest_output, builtin
