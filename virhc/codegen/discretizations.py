"""Discrete maps ``x_{k+1} = f(x_k, u_k)`` other than the VI, behind the VI's interface.

To learn which properties of the VI matter, the same firmware must be able to run another
discretization of the same model (``virhc ablation``). Every map here is built from the
same :class:`virhc.codegen.model.MechanicalModel` and returns a :class:`virhc.codegen.vi.VIFunctions`
with the same functions, names, arguments and state / input layout as the VI, so the
emitted C is a drop-in replacement (docs/discretizations.md has the numbers):

* ``vi``: the midpoint VI of virhc/codegen/vi.py, unchanged;
* ``vi-left``: the same VI with all forcing on the left end (trep's ``f^- = dt f``,
  ``f^+ = 0``, also for the force inputs, which ``vi`` splits evenly between the ends);
  it differs from ``vi`` only for models with force inputs;
* ``euler`` and ``rk4``: explicit Euler and the classical Runge-Kutta method on the
  continuous equations of the same constrained Lagrangian system.

The explicit maps, and why they are built this way:

State correspondence. ``x = [q, p, v]`` keeps the VI's layout. ``p`` is the continuous
momentum ``dL/dqdot_dyn`` at the node, as it arrives there (before the node's constraint
impulse, which is also what the VI's discrete momentum excludes); ``v`` is the kinematic
velocity of the step just taken. Over a step the kinematic configurations follow the
input linearly, ``q_kin(t) = q_kin,k + t (rho_{k+1} - q_kin,k) / dt``, the constant velocity
the VI's discrete kinematic state implies, and the force inputs are held.

At the start of a step the dynamic velocity follows from ``p`` by the Legendre transform
of the same Lagrangian (exact because the kinetic energy is quadratic in the velocity,
which is checked), at the step's kinematic velocity. Where the kinematic velocity jumps
at a node a rigid constraint answers with an impulse: the velocity is projected onto
``dh/dt = 0`` in the mass metric (the least-kinetic-energy impulse ``G^T mu``, the
physics of an inextensible string whose pivot changes speed). Without it the step
would start off the constraint's tangent space by the jump in the input velocity.

Constraint enforcement. Within the step the holonomic constraint is reduced to index 1
(``d2h/dt2 = 0`` beside the equations of motion, one KKT solve per stage), which keeps
``h`` and ``dh/dt`` invariant in exact arithmetic; the method's own error then drifts
off ``h = 0``, and after the step the dynamic configuration is projected back onto
``h(q) = 0`` by ``PROJECTION_ITERATIONS`` Gauss-Newton steps in the mass metric, unrolled
into the map. Projection rather than Baumgarte stabilization: it has no gains to tune,
adds no stiffness (Baumgarte gains scaled to the step are stiff at 2 Hz, fixed ones
unstable), keeps the method's order, and leaves ``|h|`` at round-off, so an ablation
compares the VI's structure (symplecticity, momentum) and not a constraint that the
explicit map lets go.

The implicit unknown. The runtime runs ``guess`` then ``newton`` until the residual at
the current iterate is small, then calls ``state``; ``state_through`` (the LQR
reference state) calls ``state`` with ``x = [q_prev, 0, 0]`` and ``w = [q_dyn, 0]``. So
for an explicit map ``w = [q2_dyn, dp]`` (``nw = 2 nd``) with ``dp`` the difference
between the map's momentum and the momentum through ``(q1, q2)``,
``p_through = dL/dqdot_dyn(q2, (q2 - q1)/dt)``; ``state`` returns
``[q2_dyn, rho2, p_through + dp, v]``. The residual is ``R = w - w_map(x, u)``; ``guess``
returns ``w_map`` itself, so the first ``newton`` call sees ``R = 0`` and the loop stops
at once, ``state`` then gives the map exactly, and ``state_through`` keeps its meaning
(``dp = 0``: the finite-difference momentum). ``linearize`` and ``hessian_z`` are the
map's own derivatives (``w`` is accepted and unused).
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from .model import MechanicalModel
from .vi import Dims, VIFunctions, _reference_functions, build_vi
from .cost_output import cost_functions
from .path_constraints import path_functions

DISCRETIZATIONS = ("vi", "vi-left", "euler", "rk4")
EXPLICIT = ("euler", "rk4")
# Gauss-Newton converges quadratically, so a few steps take one step's drift to round-off
# for any smooth constraint (for the crane's string, a distance under an isotropic mass,
# the first is already exact); the map stays explicit and smooth.
PROJECTION_ITERATIONS = 3

# What w holds, for the dims header's NW comment.
W_LAYOUT = {"vi": "step unknowns [q2_dyn, lambda]", "vi-left": "step unknowns [q2_dyn, lambda]",
            "euler": "step unknowns [q2_dyn, p2 - p_through(q1, q2)] (explicit: Newton stops at once)",
            "rk4": "step unknowns [q2_dyn, p2 - p_through(q1, q2)] (explicit: Newton stops at once)"}


@dataclass(frozen=True)
class ExplicitDims(Dims):
    """Sizes of an explicit map: ``w = [q2_dyn, dp]`` instead of ``[q2_dyn, lambda]``."""

    @property
    def nw(self) -> int:
        return 2 * self.nd


def check_discretization(name: str) -> str:
    if name not in DISCRETIZATIONS:
        raise ValueError(f"unknown discretization {name!r}; known: {', '.join(DISCRETIZATIONS)}")
    return name


def build(model: MechanicalModel, discretization: str = "vi") -> VIFunctions:
    """The functions the code generator emits for ``model`` under ``discretization``."""
    check_discretization(discretization)
    if discretization == "vi":
        return build_vi(model)
    if discretization == "vi-left":
        return build_vi(model, force_split="left")
    return build_explicit(model, discretization)


class _Mechanics:
    """The continuous equations of the model's constrained system, as CasADi expressions."""

    def __init__(self, model: MechanicalModel, prm, p):
        nd, nq, nf = model.nd, model.nq, model.nf
        self.nd = nd
        q, qd, fa = ca.SX.sym("q", nq), ca.SX.sym("qd", nq), ca.SX.sym("fa", nf)
        lag = model.lagrangian(q, qd, p)
        mom = ca.gradient(lag, qd)[:nd]
        mass = ca.jacobian(mom, qd[:nd])
        if ca.depends_on(mass, qd):
            # The Legendre transform is inverted by one linear solve (as the VI's guess).
            raise ValueError(f"model {model.name!r}: the explicit maps need a kinetic energy quadratic "
                             f"in the velocity")
        # Functions of the model's parameters too; the methods below bind them.
        self._momentum = ca.Function("momentum", [q, qd, prm], [mom])
        self._mass = ca.Function("mass", [q, prm], [mass])
        self._prm = prm
        h = model.constraints_expr(q, p)
        self.nc = int(h.numel())
        force = model.forces_expr(q, qd, p, fa) if nf else model.forces_expr(q, qd, p)
        # d/dt dL/dqdot_dyn = M qdd_dyn + (d mom/dq) qdot, the kinematic acceleration being zero
        # within a step.
        rhs = ca.gradient(lag, q)[:nd] - ca.jacobian(mom, q) @ qd + force
        if self.nc:
            h_q = ca.jacobian(h, q)
            g_dyn = h_q[:, :nd]
            # d2h/dt2 = G qdd_dyn + (d(h_q qdot)/dq) qdot = 0: the index-1 form.
            curvature = ca.jacobian(h_q @ qd, q) @ qd
            kkt = ca.blockcat([[mass, g_dyn.T], [g_dyn, ca.SX.zeros(self.nc, self.nc)]])
            qdd = ca.solve(kkt, ca.vertcat(rhs, -curvature))[:nd]
            self._constraint = ca.Function("h", [q, prm], [h])
            self._constraint_rate = ca.Function("hdot", [q, qd, prm], [h_q @ qd])
            self._constraint_jac = ca.Function("G", [q, prm], [g_dyn])
        else:
            qdd = ca.solve(mass, rhs)
        self._acceleration = ca.Function("qdd", [q, qd, fa, prm], [qdd])

    def momentum(self, q, qd):
        return self._momentum(q, qd, self._prm)

    def mass(self, q):
        return self._mass(q, self._prm)

    def acceleration(self, q, qd, f_in):
        """The dynamic acceleration (kinematic acceleration zero) with the force inputs f_in."""
        return self._acceleration(q, qd, f_in, self._prm)

    def _metric_correction(self, q, defect):
        """The smallest change ``dq_dyn`` (in the mass metric) with ``G dq_dyn = -defect``."""
        nd, nc = self.nd, self.nc
        g_dyn = self._constraint_jac(q, self._prm)
        kkt = ca.blockcat([[self.mass(q), g_dyn.T], [g_dyn, ca.SX.zeros(nc, nc)]])
        return ca.solve(kkt, ca.vertcat(ca.SX.zeros(nd), -defect))[:nd]

    def velocity_onto_constraint(self, q, qd_dyn, v_kin):
        """The node's constraint impulse: the dynamic velocity with ``dh/dt = 0``."""
        if not self.nc:
            return qd_dyn
        return qd_dyn + self._metric_correction(q, self._constraint_rate(q, ca.vertcat(qd_dyn, v_kin), self._prm))

    def position_onto_constraint(self, q_dyn, q_kin):
        """The dynamic configuration moved back onto ``h = 0`` (Gauss-Newton, mass metric)."""
        for _ in range(PROJECTION_ITERATIONS if self.nc else 0):
            q = ca.vertcat(q_dyn, q_kin)
            q_dyn = q_dyn + self._metric_correction(q, self._constraint(q, self._prm))
        return q_dyn


def _explicit_step(mech: _Mechanics, method: str, q1, p1, rho2, f_in, dt):
    """``(q2_dyn, p2, v)`` of one explicit step from ``(q1, p1)`` towards ``rho2``."""
    nd = mech.nd
    q1_dyn, q1_kin = q1[:nd], q1[nd:]
    v = (rho2 - q1_kin) / dt
    # Legendre transform at the step's kinematic velocity: mom is affine in qd_dyn.
    zero = ca.SX.zeros(nd)
    qd_dyn = ca.solve(mech.mass(q1), p1 - mech.momentum(q1, ca.vertcat(zero, v)))
    qd_dyn = mech.velocity_onto_constraint(q1, qd_dyn, v)

    def field(tau, q_dyn, qd):
        q = ca.vertcat(q_dyn, q1_kin + tau * v)
        return qd, mech.acceleration(q, ca.vertcat(qd, v), f_in)

    if method == "euler":
        dq, dqd = field(0.0, q1_dyn, qd_dyn)
        q2_dyn, qd2 = q1_dyn + dt * dq, qd_dyn + dt * dqd
    elif method == "rk4":
        k1 = field(0.0, q1_dyn, qd_dyn)
        k2 = field(dt / 2, q1_dyn + dt / 2 * k1[0], qd_dyn + dt / 2 * k1[1])
        k3 = field(dt / 2, q1_dyn + dt / 2 * k2[0], qd_dyn + dt / 2 * k2[1])
        k4 = field(dt, q1_dyn + dt * k3[0], qd_dyn + dt * k3[1])
        q2_dyn = q1_dyn + dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        qd2 = qd_dyn + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
    else:
        raise ValueError(f"{method!r} is not an explicit method ({', '.join(EXPLICIT)})")
    q2_dyn = mech.position_onto_constraint(q2_dyn, rho2)
    p2 = mech.momentum(ca.vertcat(q2_dyn, rho2), ca.vertcat(qd2, v))
    return q2_dyn, p2, v


def build_explicit(model: MechanicalModel, method: str) -> VIFunctions:
    """Explicit Euler or RK4 of ``model`` behind the VI's interface (see module docstring)."""
    nd, nk, nq, nf = model.nd, model.nk, model.nq, model.nf
    prm, p = model.symbolic_params()
    dt = p["dt"]
    mech = _Mechanics(model, prm, p)
    nc = mech.nc
    dims = ExplicitDims(nd=nd, nk=nk, nc=nc, nprm=prm.numel(), ny=model.ny,
                        nr=len(model.reference_defaults), nf=nf)

    q1, p1, v1 = ca.SX.sym("q1", nq), ca.SX.sym("p1", nd), ca.SX.sym("v1", nk)
    x = ca.vertcat(q1, p1, v1)
    u = ca.SX.sym("u", nk + nf)
    rho2 = u[:nk] if nk else ca.SX(0, 1)
    f_in = u[nk:]
    w = ca.SX.sym("w", dims.nw)

    def p_through(q_from, q_to):
        # The momentum of a motion through q_from and then q_to, at q_to: what state_through
        # gives the LQR reference (dp = 0).
        return mech.momentum(q_to, (q_to - q_from) / dt)

    q2_dyn, p2, v = _explicit_step(mech, method, q1, p1, rho2, f_in, dt)
    q2 = ca.vertcat(q2_dyn, rho2)
    x_next = ca.vertcat(q2, p2, v)
    w_map = ca.vertcat(q2_dyn, p2 - p_through(q1, q2))
    residual = w - w_map
    q2_w = ca.vertcat(w[:nd], rho2)
    state_expr = ca.vertcat(q2_w, p_through(q1, q2_w) + w[nd:], v)

    y = ca.vertcat(x, u)
    nx = dims.nx
    jac = ca.jacobian(x_next, y)
    z = ca.SX.sym("z", nx)
    hess = ca.hessian(ca.dot(z, x_next), y)[0]

    name = model.name
    dense = ca.densify
    args, names = [x, u, w, prm], ["x", "u", "w", "prm"]
    guess = ca.Function(f"{name}_vi_guess", [x, u, prm], [dense(w_map)], ["x", "u", "prm"], ["w0"])
    newton = ca.Function(f"{name}_vi_newton", args, [dense(w_map), ca.norm_2(residual)],
                         names, ["w_next", "res"])
    state = ca.Function(f"{name}_vi_state", args, [dense(state_expr)], names, ["x_next"])
    linearize = ca.Function(f"{name}_vi_linearize", args, [dense(jac[:, :nx]), dense(jac[:, nx:])],
                            names, ["A", "B"])
    hessian_z = ca.Function(
        f"{name}_vi_hessian_z", [x, u, w, z, prm],
        [dense(hess[:nx, :nx]), dense(hess[:nx, nx:]), dense(hess[nx:, nx:])],
        ["x", "u", "w", "z", "prm"], ["Hxx", "Hxu", "Huu"])

    # Standing still, the continuous momentum is that of zero velocity (0 for a natural system).
    qs, qds = ca.SX.sym("q", nq), ca.SX.sym("qdot", nq)
    rest_state = ca.Function(f"{name}_vi_rest_state", [qs, prm],
                             [dense(ca.vertcat(qs, mech.momentum(qs, ca.SX.zeros(nq)), ca.SX.zeros(nk)))],
                             ["q", "prm"], ["x"])
    lag = model.lagrangian(qs, qds, p)

    def constraints(q):
        return model.constraints_expr(q, p)

    energy = ca.Function(f"{name}_energy", [qs, qds, prm],
                         [ca.dot(qds, ca.gradient(lag, qds)) - lag], ["q", "qdot", "prm"], ["E"])
    constraint = ca.Function(f"{name}_constraint", [qs, prm], [dense(constraints(qs))], ["q", "prm"], ["h"])
    momentum = ca.Function(f"{name}_momentum", [qs, qds, prm], [ca.gradient(lag, qds)[:nd]],
                           ["q", "qdot", "prm"], ["p"])
    residual_fn = ca.Function(f"{name}_vi_residual", args, [residual], names, ["R"])
    ref = _reference_functions(model, dims, prm, p, constraints)
    return VIFunctions(dims, guess, newton, state, linearize, hessian_z, rest_state, energy,
                       constraint, momentum, residual_fn, *ref, path=path_functions(model),
                       cost=cost_functions(model))


def load(name_or_model, discretization: str = "vi", dt: float = 0.1, **params: float):
    """A :class:`virhc.codegen.api.DiscreteModel` stepping ``discretization`` instead of the VI (the
    same Newton loop as the runtime, so Python and the firmware agree)."""
    from .api import DiscreteModel
    from ..models import get_model

    model = get_model(name_or_model) if isinstance(name_or_model, str) else name_or_model
    mdl = DiscreteModel(model, dt, **params)
    if discretization != "vi":
        fn = _BUILT.get((model.fingerprint(), discretization))
        if fn is None:
            fn = _BUILT[(model.fingerprint(), discretization)] = build(model, discretization)
        mdl.fn, mdl.dims, mdl.nw = fn, fn.dims, fn.dims.nw
    mdl.discretization = discretization
    return mdl


_BUILT: dict = {}
