"""The IPOPT peer's NLP when the firmware's prediction has servos or an acceleration bound.

The same multiple-shooting NLP as :class:`virhc.host.ipopt_baseline.IpoptWindowSolver` (VI
states, inputs and step unknowns as variables, the firmware's cost), with the VI wrapped as the
firmware wraps it (runtime/core/servo_lag.hpp, Python twin virhc/codegen/servo_lag.py): the VI
steps with the configuration the servo reaches, ``(1 - c) u + c q + c dt v``, and the state's
kinematic velocity is the servo's, ``(1 - a) vc + a v`` (``vc = (u - q) / dt``). The bounds are
the firmware's (runtime/core/input_barrier.hpp) as hard constraints: positions as variable
bounds on ``U`` (the commanded configuration), and one linear row per input and stage for the
commanded speed ``|vc| <= speed`` and, with ``accel_bound``, ``|vc - v| <= b``. With tau = 0 the
wrapper is the VI itself and ``vc - v`` the second difference times dt.

``terminal_matrix`` (CONFIGURE terminal_lqr: the firmware's LQR cost-to-go, terminal_cost.py)
replaces ``diag(p_diag)`` as the terminal weight.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from virhc.codegen.servo_lag import ServoLagModel

INF = 1e20  # IPOPT's "no bound"


class ServoWindowSolver:
    """One NLP per horizon, built once; each window changes only its parameters.

    ``lbx``/``ubx``/``lbg``/``ubg`` are the bounds to pass at every solve; ``lagged`` is the
    wrapped model (for the warm start's rollout).
    """

    def __init__(self, model, horizon: int, q_diag, r_diag, p_diag, tau, limits, accel_bound=None,
                 tol: float = 1e-8, terminal_matrix=None):
        nx, nu, nw, n, dt = model.nx, model.nu, model.nw, horizon, model.dt
        self.lagged = lag = ServoLagModel(model, tau)
        if lag.nk != nu:
            raise ValueError(f"the IPOPT servo window needs every input kinematic, got {lag.nk} of {nu}")
        fn, prm = model.fn, model.prm
        qr, vr = [int(i) for i in lag.q_rows], [int(i) for i in lag.v_rows]
        a, c = ca.DM(lag.decay), ca.DM(lag.lag)
        X, U, W = ca.SX.sym("X", nx, n + 1), ca.SX.sym("U", nu, n), ca.SX.sym("W", nw, n)
        x0, XR, UR = ca.SX.sym("x0", nx), ca.SX.sym("XR", nx, n + 1), ca.SX.sym("UR", nu, n)
        Q, R, P = (ca.DM(np.diag(d)) for d in (q_diag, r_diag, p_diag))
        if terminal_matrix is not None:
            P = ca.DM(np.asarray(terminal_matrix, float))
        eq, ineq, lo, hi, cost = [X[:, 0] - x0], [], [], [], 0
        speed = np.asarray(limits[4:6], float)
        for k in range(n):
            x, u = X[:, k], U[:, k]
            q, v = x[qr], x[vr]
            reached = (1 - c) * u + c * q + c * dt * v
            vc = (u - q) / dt
            nxt = fn.state(x, reached, W[:, k], prm)
            v_next = (1 - a) * vc + a * v
            nxt = ca.vertcat(*[v_next[vr.index(i)] if i in vr else nxt[i] for i in range(nx)])
            eq.append(fn.residual(x, reached, W[:, k], prm))
            eq.append(X[:, k + 1] - nxt)
            rows = [(vc, speed)] + ([] if accel_bound is None else [(vc - v, np.asarray(accel_bound, float))])
            for expr, bound in rows:
                ineq.append(expr)
                lo.append(-bound)
                hi.append(bound)
            dx, du = x - XR[:, k], u - UR[:, k]
            cost += 0.5 * (ca.bilin(Q, dx, dx) + ca.bilin(R, du, du))
        dx = X[:, n] - XR[:, n]
        cost += 0.5 * ca.bilin(P, dx, dx)
        g_eq, g_in = ca.vertcat(*eq), ca.vertcat(*ineq)
        nlp = {"x": ca.vertcat(ca.vec(X), ca.vec(U), ca.vec(W)), "p": ca.vertcat(x0, ca.vec(XR), ca.vec(UR)),
               "f": cost, "g": ca.vertcat(g_eq, g_in)}
        opts = {"ipopt.tol": tol, "ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False}
        self.solver = ca.nlpsol("servo_window", "ipopt", nlp, opts)
        n_eq = int(g_eq.numel())
        self.lbg = np.r_[np.zeros(n_eq), np.concatenate(lo)]
        self.ubg = np.r_[np.zeros(n_eq), np.concatenate(hi)]
        xr_min, xr_max, r_min, r_max = limits[:4]
        lu, uu = np.tile([xr_min, r_min], (n, 1)), np.tile([xr_max, r_max], (n, 1))
        free_x, free_w = np.full(nx * (n + 1), INF), np.full(nw * n, INF)
        # The NLP's variables are [vec(X), vec(U), vec(W)], each column by column (time-major).
        self.lbx = np.r_[-free_x, lu.ravel(), -free_w]
        self.ubx = np.r_[free_x, uu.ravel(), free_w]
