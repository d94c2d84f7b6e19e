"""CasADi + IPOPT on the same optimal control problem: the VI step as equality
constraints in multiple shooting (states, inputs and the step unknowns w as
variables), the same cost, the same initial guess. A benchmark baseline.
"""
from __future__ import annotations

import time

import casadi as ca
import numpy as np

from virhc.codegen import DiscreteModel


class IpoptWindowSolver:
    """One NLP per horizon, built once; each window changes only its parameters."""

    def __init__(self, model: DiscreteModel, horizon: int, q_diag, r_diag, p_diag, tol: float = 1e-8):
        fn, prm = model.fn, model.prm
        nx, nu, nw, n = model.nx, model.nu, model.nw, horizon
        self.model, self.n = model, n
        X, U, W = ca.SX.sym("X", nx, n + 1), ca.SX.sym("U", nu, n), ca.SX.sym("W", nw, n)
        x0, XR, UR = ca.SX.sym("x0", nx), ca.SX.sym("XR", nx, n + 1), ca.SX.sym("UR", nu, n)
        Q, R, P = (ca.DM(np.diag(d)) for d in (q_diag, r_diag, p_diag))
        g, cost = [X[:, 0] - x0], 0
        for k in range(n):
            g.append(fn.residual(X[:, k], U[:, k], W[:, k], prm))
            g.append(X[:, k + 1] - fn.state(X[:, k], U[:, k], W[:, k], prm))
            dx, du = X[:, k] - XR[:, k], U[:, k] - UR[:, k]
            cost += 0.5 * (ca.bilin(Q, dx, dx) + ca.bilin(R, du, du))
        dx = X[:, n] - XR[:, n]
        cost += 0.5 * ca.bilin(P, dx, dx)
        nlp = {"x": ca.vertcat(ca.vec(X), ca.vec(U), ca.vec(W)), "p": ca.vertcat(x0, ca.vec(XR), ca.vec(UR)),
               "f": cost, "g": ca.vertcat(*g)}
        opts = {"ipopt.tol": tol, "ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False}
        self.solver = ca.nlpsol("window", "ipopt", nlp, opts)
        self.ng = int(nlp["g"].numel())

    def solve(self, x0, xref, uref, guess_inputs):
        """Solve from a rollout of ``guess_inputs``; (U, cost, iterations, seconds, success)."""
        from .reference_optimizer import rollout

        traj = rollout(self.model, x0, guess_inputs)  # the same guess our optimizer starts from
        z0 = np.concatenate([traj.X.T.ravel(order="F"), traj.U.T.ravel(order="F"), traj.W.T.ravel(order="F")])
        p = np.concatenate([x0, xref.T.ravel(order="F"), uref.T.ravel(order="F")])
        t0 = time.perf_counter()
        sol = self.solver(x0=z0, p=p, lbg=0, ubg=0)
        seconds = time.perf_counter() - t0
        stats = self.solver.stats()
        nx, nu, n = self.model.nx, self.model.nu, self.n
        z = np.asarray(sol["x"]).ravel()
        U = z[nx * (n + 1): nx * (n + 1) + nu * n].reshape(n, nu)
        return U, float(sol["f"]), int(stats.get("iter_count", -1)), seconds, bool(stats.get("success", False))
