"""The terminal cost of CONFIGURE ``terminal_lqr``, for each peer in its own coordinates.

With the flag the firmware's RHC ends its window with ``1/2 e' P e``, ``P`` the LQR's
cost-to-go: the DARE of ``diag(q_diag)``, ``diag(r_diag)`` on the linearization of the model it
predicts with (the VI, servos folded in when CONFIGURE has ``servo_tau``) about rest where the
reference starts (runtime/core/control_core.cpp ``compute_lqr_gain``). A peer keeps "the same
weights" by getting the cost-to-go of the *same stage cost* under *its own* prediction model:

- IPOPT predicts with the firmware's VI window: ``vi_cost_to_go`` is the firmware's ``P``.
- acados predicts with the continuous crane and RK4 (or Gauss-Legendre) over each period, in
  the state ``[xr, r, th, vt(, v_xr, v_r)]``: ``continuous_cost_to_go`` is the DARE of that
  discretization at the same rest point, with the stage cost its Gauss-Newton least squares
  weighs there (``Q``, ``R`` on the VI's quantities, as functions of the continuous state and
  input; a cross term ``S`` appears because the VI's velocities are the stage's input here).

Nothing here maps one ``P`` into the other's coordinates: the VI's state has payload momenta
and the previous period's velocities where the continuous one has an angle and a tangential
velocity, and each DARE is solved where its model lives. docs/peers.md says how they compare.
"""
from __future__ import annotations

import numpy as np

from ..reference import Superellipse
from ..settings import RunSettings
from . import continuous_crane as cc


def wanted(settings: RunSettings) -> bool:
    """Whether the run's settings ask the firmware for the LQR terminal cost (CONFIGURE flag)."""
    from .. import protocol as proto

    return bool(settings.prediction_flags() & proto.CFG_TERMINAL_LQR)


def reference_start(settings: RunSettings) -> np.ndarray:
    """The configurations where the reference starts (the firmware's ``ref_.configs(0.0)``)."""
    ref = Superellipse(*settings.superellipse, h0=settings.h0)
    return np.asarray(ref.configs(np.zeros(1))[0], float)


def vi_cost_to_go(settings: RunSettings, servo_tau) -> np.ndarray:
    """The firmware's ``P``: the DARE on the VI at rest at the reference's start, with the
    servos folded in as the firmware's ``ModelVi::linearize`` folds them (tau 0: the VI alone)."""
    import scipy.linalg

    from virhc import codegen
    from virhc.codegen.servo_lag import ServoLagModel

    model = codegen.load_model("crane", dt=settings.dt, **settings.model_params)
    if any(t > 0 for t in servo_tau):
        model = ServoLagModel(model, servo_tau)
    q_eq = reference_start(settings)
    a, b = model.linearize(model.rest_state(q_eq), q_eq[2:])  # at rest the inputs hold (xr, r)
    p = scipy.linalg.solve_discrete_are(a, b, np.diag(settings.q_diag), np.diag(settings.r_diag))
    return _symmetric(p)


def continuous_rest_state(q, nx: int) -> list[float]:
    """The continuous model's state at rest at configurations ``q`` (xm, ym, xr, r): the
    reference map hangs the payload under the robot, so the angle and every velocity are 0."""
    return [float(q[2]), float(q[3]), *([0.0] * (nx - 2))]


def continuous_cost_to_go(settings: RunSettings, servo_tau, steps_per_period: int,
                          integrator: str = "ERK") -> np.ndarray:
    """The acados peer's ``P``: the DARE of its own discretization (``steps_per_period`` RK4
    steps for ERK, 2-stage Gauss-Legendre for IRK) about rest at the reference's start, with
    the Gauss-Newton Hessian of its stage cost there (``Q``, ``S``, ``R`` of ``cost_y``)."""
    import casadi as ca
    import scipy.linalg

    prm, dt = settings.model_params, settings.dt
    servo = tuple(servo_tau) if any(t > 0 for t in servo_tau) else None
    nx = cc.NX_SERVO if servo else cc.NX
    x, u = ca.SX.sym("x", nx), ca.SX.sym("u", cc.NU)
    f = cc.rhs_servo(ca, x, u, prm, servo) if servo else cc.rhs(ca, x, u, prm)
    y = cc.cost_y_servo(ca, x, u, prm, dt) if servo else cc.cost_y(ca, x, u, prm, dt)
    jacobians = ca.Function("rest_jacobians", [x, u],
                            [ca.jacobian(f, x), ca.jacobian(f, u), ca.jacobian(y, ca.vertcat(x, u))])
    x_eq, u_eq = continuous_rest_state(reference_start(settings), nx), np.zeros(cc.NU)
    fx, fu, jy = (np.asarray(m, float) for m in jacobians(x_eq, u_eq))
    a, b = discretize_at_rest(fx, fu, dt, steps_per_period, integrator)
    w, _ = cc.weights(settings.q_diag, settings.r_diag, settings.p_diag)
    h = jy.T @ np.diag(w) @ jy  # acados's Gauss-Newton Hessian of 1/2 |y - yref|_W^2
    p = scipy.linalg.solve_discrete_are(a, b, h[:nx, :nx], h[nx:, nx:], s=h[:nx, nx:])
    return _symmetric(p)


def discretize_at_rest(fx: np.ndarray, fu: np.ndarray, dt: float, steps: int, integrator: str = "ERK"):
    """(A, B) of ``steps`` integrator steps over ``dt`` with the input held, linearized at an
    equilibrium. There every stage of a Runge-Kutta step sits at the equilibrium, so the
    Jacobian of the step is the method applied to the linear system ``[x; u]' = M [x; u]``
    (``u' = 0``): its stability function of ``h M``, exactly (not an approximation of it)."""
    nx, nu = fu.shape
    m = np.zeros((nx + nu, nx + nu))
    m[:nx, :nx], m[:nx, nx:] = fx, fu
    z, eye = m * (dt / steps), np.eye(nx + nu)
    if integrator == "ERK":  # classical RK4: the Taylor polynomial of degree 4
        z2 = z @ z
        step = eye + z + z2 / 2 + z2 @ z / 6 + z2 @ z2 / 24
    elif integrator == "IRK":  # 2-stage Gauss-Legendre: the (2, 2) Pade approximant
        z2 = z @ z / 12
        step = np.linalg.solve(eye - z / 2 + z2, eye + z / 2 + z2)
    else:
        raise ValueError(f"integrator must be ERK or IRK, got {integrator!r}")
    phi = np.linalg.matrix_power(step, steps)
    return phi[:nx, :nx], phi[:nx, nx:]


def _symmetric(p: np.ndarray) -> np.ndarray:
    """The DARE's solution is symmetric up to rounding; the solvers take it as a weight."""
    return 0.5 * (p + p.T)
