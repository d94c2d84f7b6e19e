"""CasADi + IPOPT as a closed-loop peer: the firmware's own VI window, with the input bounds.

It reuses :class:`virhc.host.ipopt_baseline.IpoptWindowSolver` (the benchmark's IPOPT baseline:
multiple shooting over the midpoint VI, the same cost as the firmware) unchanged and adds the
configured limits as *variable bounds* at solve time, which the NLP needs no new rows for:
the VI state ``x = [q, p, v]`` holds ``v_k = (q_k - q_{k-1}) / dt``, so the speed limits are
bounds on ``X[v, 1..N]`` and the position limits bounds on ``U`` (= the next kinematic
configuration). Each tick warm-starts from the previous solution shifted by one step (the
rollout the baseline builds its primal guess from), as the firmware's RHC does.

The command sent to the plant is the firmware's: ``(u_0 - q_kin) / dt``, i.e. ``X[v, 1]``.

Where the firmware's prediction has servos or an acceleration bound (``realistic``, ``limited``:
peer_actuation.py) the NLP is ipopt_servo_window.py's instead: the VI wrapped with the servos
as the firmware wraps it, the speed and acceleration bounds as constraint rows. ``nominal``
keeps the baseline's NLP above, unchanged.

Where the run asks the firmware for ``terminal_lqr`` (``limited``, or the setting) the terminal
weight is the firmware's own ``P`` (terminal_cost.vi_cost_to_go: the same DARE on the same VI),
through ipopt_servo_window.py's NLP, which takes a full matrix (with tau 0 it is the VI itself).
"""
from __future__ import annotations

import time

import numpy as np

from virhc import codegen

from ..ipopt_baseline import IpoptWindowSolver
from ..reference_optimizer import rollout
from . import peer_actuation, terminal_cost

INF = 1e20  # IPOPT's "no bound"


class IpoptPeer:
    name = "ipopt"
    label = "CasADi + IPOPT (VI window, multiple shooting, bounds)"
    state_kind = "discrete"  # takes the VI state [q, p, v]

    def __init__(self, settings, tol: float = 1e-8):
        self.settings = settings
        self.dt, self.n = settings.dt, settings.horizon
        self.model = codegen.load_model("crane", dt=self.dt, **settings.model_params)
        act = peer_actuation.of(settings)
        self.terminal = terminal_cost.vi_cost_to_go(settings, act.servo_tau) if terminal_cost.wanted(settings) else None
        if act.servo or act.accel_bound is not None or self.terminal is not None:
            from .ipopt_servo_window import ServoWindowSolver

            self.window = ServoWindowSolver(self.model, self.n, settings.q_diag, settings.r_diag, settings.p_diag,
                                            act.servo_tau, act.limits, act.accel_bound, tol,
                                            terminal_matrix=self.terminal)
            self.model = self.window.lagged  # the warm start rolls out the servo-wrapped VI
            self.lbx, self.ubx, self.lbg, self.ubg = self.window.lbx, self.window.ubx, self.window.lbg, self.window.ubg
        else:
            self.window = IpoptWindowSolver(self.model, self.n, settings.q_diag, settings.r_diag, settings.p_diag, tol)
            self.lbx, self.ubx = self._bounds(act.limits)
            self.lbg = self.ubg = 0
        self.previous = None  # the last window's inputs, for the warm start
        self.previous_z = None  # and its whole primal solution

    def _primal_guess(self, x0, guess, uref):
        """The rollout of the shifted inputs, as the baseline; where the VI cannot step through
        it (a diverging run), the reference inputs; where neither, the last solution shifted."""
        for U in (guess, uref):
            try:
                traj = rollout(self.model, x0, U)
                return np.concatenate([traj.X.ravel(), traj.U.ravel(), traj.W.ravel()])
            except Exception:  # noqa: BLE001 - codegen.VIStepError and friends: try the next guess
                continue
        if self.previous_z is None:
            raise RuntimeError("ipopt peer: no VI rollout from the first state")
        nx, nu, nw, n = self.model.nx, self.model.nu, self.model.nw, self.n
        z = self.previous_z
        X = z[: nx * (n + 1)].reshape(n + 1, nx)
        U = z[nx * (n + 1): nx * (n + 1) + nu * n].reshape(n, nu)
        W = z[nx * (n + 1) + nu * n:].reshape(n, nw)
        X = np.vstack([x0, X[2:], X[-1:]])
        return np.concatenate([X.ravel(), np.vstack([U[1:], U[-1:]]).ravel(), np.vstack([W[1:], W[-1:]]).ravel()])

    def _bounds(self, limits):
        nx, nw, n = self.model.nx, self.model.nw, self.n
        xr_min, xr_max, r_min, r_max, vx_max, vr_max = limits
        lx, ux = np.full((n + 1, nx), -INF), np.full((n + 1, nx), INF)
        lx[1:, 2:4], ux[1:, 2:4] = (xr_min, r_min), (xr_max, r_max)  # X_0 is the estimate: free
        lx[1:, 6:8], ux[1:, 6:8] = (-vx_max, -vr_max), (vx_max, vr_max)
        lu, uu = np.tile([xr_min, r_min], (n, 1)), np.tile([xr_max, r_max], (n, 1))
        lw, uw = np.full(n * nw, -INF), np.full(n * nw, INF)
        # The NLP's variables are [vec(X), vec(U), vec(W)], each column by column (time-major).
        return np.r_[lx.ravel(), lu.ravel(), lw], np.r_[ux.ravel(), uu.ravel(), uw]

    def step(self, x0, q_window) -> dict:
        """``x0`` the VI state now, ``q_window`` (N + 2, 4) reference configurations from now."""
        t0 = time.perf_counter()
        n, nx, nu = self.n, self.model.nx, self.model.nu
        xref = np.zeros((n + 1, nx))
        xref[:, :4] = q_window[: n + 1]
        uref = q_window[1: n + 1, 2:]
        guess = uref if self.previous is None else np.vstack([self.previous[1:], self.previous[-1:]])
        z0 = self._primal_guess(x0, guess, uref)
        p = np.concatenate([x0, xref.ravel(), uref.ravel()])
        ts = time.perf_counter()
        sol = self.window.solver(x0=z0, p=p, lbg=self.lbg, ubg=self.ubg, lbx=self.lbx, ubx=self.ubx)
        solve_us = (time.perf_counter() - ts) * 1e6
        stats = self.window.solver.stats()
        z = np.asarray(sol["x"]).ravel()
        U = z[nx * (n + 1): nx * (n + 1) + nu * n].reshape(n, nu)
        self.previous, self.previous_z = U, z
        velocity = (U[0] - np.asarray(x0)[2:4]) / self.dt
        return {"u": velocity, "solve_us": solve_us, "step_us": (time.perf_counter() - t0) * 1e6,
                "iterations": int(stats.get("iter_count", -1)), "status": 0 if stats.get("success") else 1}

    def close(self) -> None:
        pass
