"""Readable Python reference of the firmware's trajectory optimizer.

trep's discrete projection-based optimal control (``discopt.DOptimizer``) on the
``codegen`` Python API, written for clarity: it is the test oracle of the C++
solver (``runtime/core/optimizer.*``: same algorithm, same branch decisions) and the
"paper-style Python implementation" baseline of the benchmarks.

One iteration from a feasible trajectory ``(X, U)`` (the README's firmware section describes the same steps):
linearize; projection gains by time-varying LQR (``Qproj = I``, ``Rproj = I``);
a descent direction from a time-varying LQ with the steepest, quasi-Newton or
Newton model; ``dcost = DJ . (dX, dU)`` with fallback Newton -> quasi -> steepest
while ``dcost > 0`` or the LQ is not strictly convex; converged when
``|dcost| < tol``; else an Armijo search over projected trials.

Optional box bounds on the inputs and the model's path constraints ``c(x, u) <= 0``
(:class:`InputBarrier`, the twin of ``runtime/core/input_barrier.hpp`` and ``path_barrier.hpp``):
relaxed log barriers added to the running cost with their exact gradient and Hessian, and a
continuation that lowers their weight ``eps`` each time the iteration converges, down to
``eps_final`` (docs/constraints.md).

Optional output costs ``1/2 |y(x, u) - y_ref|_W^2`` on the model's cost output (:class:`OutputCost`,
the twin of ``runtime/core/output_cost.hpp``): their gradient everywhere, their Gauss-Newton
Hessian in the quasi-Newton and Newton models, and the output's own curvature in Newton's.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from virhc.codegen import DiscreteModel, VIStepError

METHODS = ("steepest", "quasi", "newton")
ARMIJO_BETA = 0.7
ARMIJO_ALPHA = 1e-5
ARMIJO_MAX_TRIALS = 30


@dataclass
class OutputCost:
    """``sum_k 1/2|y(x_k, u_k) - y(xref_k, uref_k)|_W^2 + 1/2|y(x_N, u*) - y(xref_N, u*)|_{W_N}^2``.

    ``y`` is the model's cost output (:meth:`virhc.codegen.DiscreteModel.cost_output`), ``W`` and
    ``W_N`` the diagonals (CONFIGURE ``y_weight``, ``y_weight_terminal``); the terminal term takes
    the last reference input ``u* = uref_{N-1}``. A weight vector of zeros is no term at all.
    """

    model: object  # a DiscreteModel
    W: np.ndarray
    W_N: np.ndarray

    def stage(self, w, x, u, xr, ur, exact: bool):
        """``(f, gx, gu, hxx, hxu, huu)`` of one term with weights ``w``: Gauss-Newton Hessian, plus
        the output's curvature ``sum_i (W e)_i Hess y_i`` when ``exact``."""
        m = self.model
        e = m.cost_output(x, u) - m.cost_output(xr, ur)
        we = w * e
        yx, yu = m.cost_jacobian(x, u)
        hxx, hxu, huu = yx.T @ (w[:, None] * yx), yx.T @ (w[:, None] * yu), yu.T @ (w[:, None] * yu)
        if exact:
            cxx, cxu, cuu = m.cost_hessian_w(x, u, we)
            hxx, hxu, huu = hxx + cxx, hxu + cxu, huu + cuu
        return 0.5 * float(e @ we), yx.T @ we, yu.T @ we, hxx, hxu, huu

    def running_on(self) -> bool:
        return bool(np.any(self.W != 0))

    def terminal_on(self) -> bool:
        return bool(np.any(self.W_N != 0))


@dataclass
class QuadraticCost:
    """``J = sum_k 1/2|x_k - xref_k|_Q^2 + 1/2|u_k - uref_k|_R^2 + 1/2|x_N - xref_N|_P^2``, plus the
    output cost when ``output`` is given."""

    Q: np.ndarray
    R: np.ndarray
    P: np.ndarray
    xref: np.ndarray  # (N+1, nx)
    uref: np.ndarray  # (N, nu)
    output: OutputCost | None = None

    @property
    def horizon(self) -> int:
        return len(self.uref)

    def _output_terms(self, X, U, exact: bool):
        """Per stage k < N the output cost's terms, then the terminal's (None where off)."""
        o, N = self.output, len(U)
        if o is None:
            return [None] * (N + 1)
        run = [o.stage(o.W, X[k], U[k], self.xref[k], self.uref[k], exact) if o.running_on() else None
               for k in range(N)]
        last = self.uref[N - 1]
        term = o.stage(o.W_N, X[N], last, self.xref[N], last, exact) if o.terminal_on() else None
        return run + [term]

    def total(self, X: np.ndarray, U: np.ndarray) -> float:
        dx, du = X - self.xref, U - self.uref
        running = np.einsum("ki,ij,kj->", dx[:-1], self.Q, dx[:-1]) + np.einsum("ki,ij,kj->", du, self.R, du)
        j = 0.5 * float(running + dx[-1] @ self.P @ dx[-1])
        return j + sum(t[0] for t in self._output_terms(X, U, False) if t is not None)

    def gradients(self, X, U) -> tuple[np.ndarray, np.ndarray]:
        """``(q, r)``: ``q_k = l_x`` for k < N and ``q_N = m_x``; ``r_k = l_u``."""
        dx = X - self.xref
        q = dx @ self.Q.T
        q[-1] = self.P @ dx[-1]
        r = (U - self.uref) @ self.R.T
        for k, t in enumerate(self._output_terms(X, U, False)):
            if t is not None:
                q[k] += t[1]
                if k < len(U):
                    r[k] += t[2]
        return q, r

    def output_hessians(self, X, U, exact: bool):
        """Per stage ``(hxx, hxu, huu)`` of the output cost and the terminal ``hxx`` (zeros where off)."""
        nx, nu = X.shape[1], U.shape[1]
        zero = (np.zeros((nx, nx)), np.zeros((nx, nu)), np.zeros((nu, nu)))
        terms = self._output_terms(X, U, exact)
        stages = [zero if t is None else t[3:] for t in terms[:-1]]
        return stages, (zero[0] if terms[-1] is None else terms[-1][3])


def relaxed_log(z: float, delta: float) -> tuple[float, float, float]:
    """``beta_delta(z)`` and its first two derivatives: ``-log z`` above ``delta``, below it the
    quadratic with the same value, slope and curvature at ``delta`` (C2, finite everywhere)."""
    if z > delta:
        return -np.log(z), -1.0 / z, 1.0 / (z * z)
    t = (z - 2.0 * delta) / delta
    return 0.5 * (t * t - 1.0) - np.log(delta), t / delta, 1.0 / (delta * delta)


@dataclass
class InputBarrier:
    """Bounds of the kinematic inputs as ``eps * beta_delta(z - margin)`` per bound and stage.

    Every bound is affine in ``(x_k, u_k)``: the state holds the kinematic configuration
    ``q_k`` (the previous input) and velocity ``v_k``. Per kinematic input ``i``, slack ``z``
    normalized by the bound's scale: position ``min <= u <= max`` (scale half the range),
    speed ``|(u - q)/dt| <= speed``, acceleration ``g |(u - q)/dt - v| / dt <= accel`` (``g``
    = ``accel_gain``: 1 for ideal actuators, ``dt / tau`` for velocity servos, whose
    acceleration starts at ``(vc - v) / tau``, :mod:`virhc.codegen.servo_lag`); a bound that is not
    finite or not > 0 is absent. Inputs from ``nk`` on (None: none) are force inputs, with their
    range alone: a force's rate is not affine in ``(x_k, u_k)`` (the previous force is not in the
    state). ``delta = delta_per_eps * eps``.

    ``path``: a :class:`virhc.codegen.DiscreteModel` whose path constraints ``c(x, u) <= 0`` are
    barriers too, on the slack ``z = -c / scale`` (None: none). ``c`` may be nonlinear: its
    Hessian is ``beta'' g g'`` plus the constraints' curvature weighted by ``beta' dz/dc``.
    """

    umin: np.ndarray
    umax: np.ndarray
    speed: np.ndarray
    accel: np.ndarray
    dt: float
    nd: int  # state = [q (nd dynamic, then nk kinematic), nd momenta, nk kinematic velocities]
    nq: int
    eps_start: float = 1e-2
    eps_final: float = 1e-4
    eps_factor: float = 0.1
    delta_per_eps: float = 1.0
    margin: float = 0.02
    accel_gain: np.ndarray | None = None  # per kinematic input; None: ones
    nk: int | None = None  # kinematic inputs (the first ones); None: every input
    path: object | None = None  # a DiscreteModel with path constraints, or None

    def bounds(self, x, u):
        """Each bound as ``(z, i, cu, cq, cv)``: slack and its derivatives by ``u_i``, ``q_i``, ``v_i``."""
        out = []
        nk = len(self.umin) if self.nk is None else self.nk
        for i in range(len(self.umin)):
            lo, hi, sp, ac = self.umin[i], self.umax[i], self.speed[i], self.accel[i]
            if np.isfinite(lo) and np.isfinite(hi) and hi > lo:
                h = 0.5 * (hi - lo)
                out += [((hi - u[i]) / h, i, -1.0 / h, 0.0, 0.0), ((u[i] - lo) / h, i, 1.0 / h, 0.0, 0.0)]
            if i >= nk:
                continue  # a force input: its range alone
            uq = u[i] - x[self.nd + i]
            if np.isfinite(sp) and sp > 0:
                c = 1.0 / (sp * self.dt)
                out += [(1.0 - uq * c, i, -c, c, 0.0), (1.0 + uq * c, i, c, -c, 0.0)]
            if np.isfinite(ac) and ac > 0:
                g = 1.0 if self.accel_gain is None else self.accel_gain[i]
                c, cv = g / (ac * self.dt**2), g / (ac * self.dt)
                a = uq * c - x[self.nq + self.nd + i] * cv
                out += [(1.0 - a, i, -c, c, cv), (1.0 + a, i, c, -c, -cv)]
        return out

    def stage(self, eps, x, u):
        """``(f, gx, gu, hxx, hxu, huu)`` of one stage's barriers."""
        nx, nu = len(x), len(u)
        gx, gu = np.zeros(nx), np.zeros(nu)
        hxx, hxu, huu = np.zeros((nx, nx)), np.zeros((nx, nu)), np.zeros((nu, nu))
        f = 0.0
        nk = len(self.umin) if self.nk is None else self.nk
        terms = list(self._box_terms(x, u, nk))
        if self.path is not None:
            c = self.path.path_constraint(x, u)
            cx, cu = self.path.path_jacobian(x, u)
            dz = -1.0 / self.path.path_scales()
            terms += [(c[j] * dz[j], cx[j] * dz[j], cu[j] * dz[j]) for j in range(len(c))]
        weights = []
        for z, gxi, gui in terms:
            b, d1, d2 = relaxed_log(z - self.margin, self.delta_per_eps * eps)
            f += eps * b
            gx += eps * d1 * gxi
            gu += eps * d1 * gui
            hxx += eps * d2 * np.outer(gxi, gxi)
            hxu += eps * d2 * np.outer(gxi, gui)
            huu += eps * d2 * np.outer(gui, gui)
            weights.append(eps * d1)
        if self.path is not None:
            # The constraints' own curvature, weighted by eps beta'(z) dz/dc.
            npc = len(dz)
            wc = np.array(weights[len(weights) - npc:]) * dz
            cxx, cxu, cuu = self.path.path_hessian_w(x, u, wc)
            hxx, hxu, huu = hxx + cxx, hxu + cxu, huu + cuu
        return f, gx, gu, hxx, hxu, huu

    def _box_terms(self, x, u, nk):
        """Each input bound as ``(z, dz/dx, dz/du)``."""
        nx, nu = len(x), len(u)
        for z, i, cu, cq, cv in self.bounds(x, u):
            gxi = np.zeros(nx)
            if i < nk:
                gxi[self.nd + i], gxi[self.nq + self.nd + i] = cq, cv
            gui = np.zeros(nu)
            gui[i] = cu
            yield z, gxi, gui

    def stage_value(self, eps, x, u) -> float:
        """The value of :meth:`stage` alone (what a line-search trial needs)."""
        zs = [z for z, *_ in self.bounds(x, u)]
        if self.path is not None:
            zs += list(-self.path.path_constraint(x, u) / self.path.path_scales())
        return float(sum(eps * relaxed_log(z - self.margin, self.delta_per_eps * eps)[0] for z in zs))

    def total(self, eps, X, U) -> float:
        return float(sum(self.stage_value(eps, X[k], U[k]) for k in range(len(U))))

    def lowered(self, eps) -> float | None:
        """The next eps of the continuation, or None at ``eps_final``."""
        if not eps > self.eps_final:
            return None
        nxt = eps * self.eps_factor
        return self.eps_final if nxt < self.eps_final * (1 + 1e-9) else nxt

    def violation(self, X, U) -> float:
        """The largest violation in normalized slack without the margin (<= 0: every bound holds)."""
        worst = max((-z for k in range(len(U)) for z, *_ in self.bounds(X[k], U[k])), default=-np.inf)
        if self.path is not None:
            worst = max(worst, self.path_violation(X, U))
        return worst

    def path_violation(self, X, U) -> float:
        """The largest ``c / scale`` of the path constraints over the stages (<= 0: they hold)."""
        scales = self.path.path_scales()
        return max(float(np.max(self.path.path_constraint(X[k], U[k]) / scales)) for k in range(len(U)))


@dataclass
class Trajectory:
    """A dynamically feasible trajectory and the step solutions that produced it."""

    X: np.ndarray  # (N+1, nx)
    U: np.ndarray  # (N, nu)
    W: np.ndarray  # (N, nw)


@dataclass
class IterationReport:
    method: str  # the model finally used for the direction
    cost: float  # cost after the iteration
    dcost: float  # directional derivative along the direction found
    converged: bool
    trials: int = 0  # Armijo trials (0 when converged)
    line_search_failed: bool = False
    barrier_lowered: bool = False  # |dcost| < tol above eps_final: eps lowered instead of stopping
    eps: float = 0.0  # the barrier weight after the iteration (0 without barriers)


def rollout(model: DiscreteModel, x0, U) -> Trajectory:
    """Simulate ``U`` from ``x0``; raises VIStepError when a step has no solution."""
    return project(model, x0, np.zeros((len(U) + 1, model.nx)), np.asarray(U, float), None)


def project(model: DiscreteModel, x0, bX, bU, K) -> Trajectory:
    """Projection ``P``: ``U_k = bU_k - K_k (X_k - bX_k)``, ``X_{k+1} = f(X_k, U_k)``."""
    N = len(bU)
    X = np.zeros((N + 1, model.nx))
    U = np.zeros((N, model.nu))
    W = np.zeros((N, model.nw))
    X[0] = x0
    for k in range(N):
        U[k] = bU[k] if K is None else bU[k] - K[k] @ (X[k] - bX[k])
        W[k], _ = model.solve(X[k], U[k])
        X[k + 1] = model.state(X[k], U[k], W[k])
    return Trajectory(X, U, W)


def tv_lqr(A, B, Q, R, P_final) -> np.ndarray:
    """Gains ``K_k`` of the time-varying LQR ``u = -K x`` (the projection's feedback)."""
    N = len(A)
    K = np.zeros((N, B.shape[2], A.shape[1]))
    P = P_final
    for k in reversed(range(N)):
        G = R + B[k].T @ P @ B[k]
        K[k] = np.linalg.solve(G, B[k].T @ P @ A[k])
        P = Q + A[k].T @ P @ (A[k] - B[k] @ K[k])
        P = 0.5 * (P + P.T)
    return K


def tv_lq(A, B, q, r, Qs, Ss, Rs, Q_final):
    """Time-varying LQ with linear terms: ``dU_k = -K_k dX_k - C_k``.

    Minimizes ``sum q.dx + r.du + 1/2 dx'Q dx + dx'S du + 1/2 du'R du`` plus the
    terminal ``q_N.dx + 1/2 dx'Q_N dx``. Returns None when a stage Hessian
    ``G = R + B'PB`` is not positive definite (the model has no minimizer).
    """
    N = len(A)
    nu, nx = B.shape[2], A.shape[1]
    K = np.zeros((N, nu, nx))
    C = np.zeros((N, nu))
    P, b = Q_final, q[-1]
    for k in reversed(range(N)):
        G = Rs[k] + B[k].T @ P @ B[k]
        H = Ss[k].T + B[k].T @ P @ A[k]
        g = r[k] + B[k].T @ b
        try:
            L = np.linalg.cholesky(0.5 * (G + G.T))
        except np.linalg.LinAlgError:
            return None
        K[k] = np.linalg.solve(L.T, np.linalg.solve(L, H))
        C[k] = np.linalg.solve(L.T, np.linalg.solve(L, g))
        P = Qs[k] + A[k].T @ P @ A[k] - K[k].T @ G @ K[k]
        P = 0.5 * (P + P.T)
        b = q[k] + A[k].T @ b - K[k].T @ g
    return K, C


@dataclass
class ProjectionOptimizer:
    """The optimizer state for one problem: model, cost, and the current iterate."""

    model: DiscreteModel
    cost: QuadraticCost
    traj: Trajectory
    tolerance: float = 1e-6
    history: list = field(default_factory=list)
    barrier: InputBarrier | None = None
    eps: float = 0.0  # current barrier weight; starts at barrier.eps_start

    def __post_init__(self):
        if self.barrier is not None:
            self.eps = self.barrier.eps_start

    @classmethod
    def from_guess(cls, model, cost, x0, U0, tolerance=1e-6, barrier=None) -> "ProjectionOptimizer":
        return cls(model, cost, rollout(model, x0, U0), tolerance, barrier=barrier)

    def objective(self, traj: Trajectory) -> float:
        """The tracking cost plus, with bounds, the barriers at the current eps."""
        j = self.cost.total(traj.X, traj.U)
        return j if self.barrier is None else j + self.barrier.total(self.eps, traj.X, traj.U)

    @property
    def J(self) -> float:
        return self.objective(self.traj)

    def _gradients(self):
        t = self.traj
        q, r = self.cost.gradients(t.X, t.U)
        if self.barrier is not None:
            for k in range(len(t.U)):
                _, gx, gu, *_ = self.barrier.stage(self.eps, t.X[k], t.U[k])
                q[k] += gx
                r[k] += gu
        return q, r

    def _barrier_hessians(self):
        """Per stage ``(hxx, hxu, huu)`` of the barriers (zeros without bounds)."""
        t, nx, nu = self.traj, self.model.nx, self.model.nu
        if self.barrier is None:
            return [(np.zeros((nx, nx)), np.zeros((nx, nu)), np.zeros((nu, nu)))] * len(t.U)
        return [self.barrier.stage(self.eps, t.X[k], t.U[k])[3:] for k in range(len(t.U))]

    def _linearize(self):
        t, m = self.traj, self.model
        AB = [m.linearize(t.X[k], t.U[k], t.W[k]) for k in range(len(t.U))]
        return np.array([a for a, _ in AB]), np.array([b for _, b in AB])

    def _model_terms(self, method, A, B, Kp, q, r):
        nx, nu, N = self.model.nx, self.model.nu, len(A)
        c = self.cost
        if method == "steepest":
            return [np.eye(nx)] * N, [np.zeros((nx, nu))] * N, [np.eye(nu)] * N, np.eye(nx)
        bh = self._barrier_hessians()  # exact and positive semidefinite: added to both models
        # The output cost's Gauss-Newton Hessian in both; Newton's with the output's curvature.
        oh, oh_n = c.output_hessians(self.traj.X, self.traj.U, exact=method == "newton")
        if method == "quasi":
            return ([c.Q + o[0] + h[0] for o, h in zip(oh, bh)], [o[1] + h[1] for o, h in zip(oh, bh)],
                    [c.R + o[2] + h[2] for o, h in zip(oh, bh)], c.P + oh_n)
        # Newton: the adjoint of the projected cost, then the VI's second derivatives.
        t = self.traj
        z = np.zeros((N + 1, nx))
        z[N] = q[N]
        for k in reversed(range(N)):
            z[k] = q[k] - Kp[k].T @ r[k] + (A[k] - B[k] @ Kp[k]).T @ z[k + 1]
        Qs, Ss, Rs = [], [], []
        for k in range(N):
            hxx, hxu, huu = self.model.hessian_z(t.X[k], t.U[k], z[k + 1], t.W[k])
            Qs.append(c.Q + hxx + oh[k][0] + bh[k][0])
            Ss.append(hxu + oh[k][1] + bh[k][1])
            Rs.append(c.R + huu + oh[k][2] + bh[k][2])
        return Qs, Ss, Rs, c.P + oh_n

    def direction(self, method, A, B, Kp, q, r):
        """``(method_used, dX, dU, dcost)`` after the Newton -> quasi -> steepest fallback."""
        N = len(A)
        for m in METHODS[METHODS.index(method)::-1]:
            sol = tv_lq(A, B, q, r, *self._model_terms(m, A, B, Kp, q, r))
            if sol is None:
                continue
            K, C = sol
            dX = np.zeros((N + 1, self.model.nx))
            dU = np.zeros((N, self.model.nu))
            for k in range(N):
                dU[k] = -K[k] @ dX[k] - C[k]
                dX[k + 1] = A[k] @ dX[k] + B[k] @ dU[k]
            dcost = float(np.sum(q * dX) + np.sum(r * dU))
            if dcost <= 0 or m == "steepest":
                return m, dX, dU, dcost
        raise AssertionError("steepest descent always has a direction")

    def iterate(self, method: str = "newton") -> IterationReport:
        """One iteration; the iterate stays feasible whatever happens."""
        t = self.traj
        A, B = self._linearize()
        nx, nu = self.model.nx, self.model.nu
        Kp = tv_lqr(A, B, np.eye(nx), np.eye(nu), np.eye(nx))
        q, r = self._gradients()
        used, dX, dU, dcost = self.direction(method, A, B, Kp, q, r)
        J0 = self.J
        if abs(dcost) < self.tolerance:
            # Converged for this eps: lower it and go on, or stop at eps_final.
            nxt = None if self.barrier is None else self.barrier.lowered(self.eps)
            if nxt is not None:
                self.eps = nxt
                rep = IterationReport(used, self.J, dcost, False, barrier_lowered=True, eps=self.eps)
            else:
                rep = IterationReport(used, J0, dcost, True, eps=self.eps)
            self.history.append(rep)
            return rep
        for trial in range(ARMIJO_MAX_TRIALS):
            lam = ARMIJO_BETA**trial
            try:
                cand = project(self.model, t.X[0], t.X + lam * dX, t.U + lam * dU, Kp)
            except VIStepError:
                continue  # a trial without a VI solution is a failed trial
            J = self.objective(cand)
            if J < J0 + ARMIJO_ALPHA * lam * dcost:
                self.traj = cand
                rep = IterationReport(used, J, dcost, False, trial + 1, eps=self.eps)
                self.history.append(rep)
                return rep
        rep = IterationReport(used, J0, dcost, False, ARMIJO_MAX_TRIALS, line_search_failed=True, eps=self.eps)
        self.history.append(rep)
        return rep

    def optimize(self, max_iterations=100, first_method="quasi", first_iterations=2,
                 second_method="newton") -> bool:
        """trep's schedule: ``first_method`` for the first iterations, then ``second_method``."""
        for i in range(max_iterations):
            rep = self.iterate(first_method if i < first_iterations else second_method)
            if rep.converged:
                return True
            if rep.line_search_failed:
                return False
        return False
