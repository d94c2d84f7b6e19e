"""The bench's handle on an acados peer process (SQP-RTI or converged SQP), in the project's venv."""
from __future__ import annotations

import numpy as np

from . import acados_env
from . import continuous_crane as cc
from . import peer_actuation, terminal_cost
from .peer_protocol import PeerProcess

BUILD_ROOT = acados_env.ROOT / "build-acados"  # generated code; build-*/ is never committed
LABELS = {"rti": "acados SQP-RTI (one Gauss-Newton SQP iteration per tick)",
          "sqp": "acados SQP (Gauss-Newton, to convergence)"}


class AcadosPeer:
    state_kind = "continuous"  # takes [xr, r, th, vt, v_xr, v_r] (continuous_crane.py; servos' v used with servos)

    def __init__(self, settings, nlp: str = "sqp", integrator: str = "ERK", tol: float = 1e-6,
                 max_iter: int = 100, globalization: str = "MERIT_BACKTRACKING", build_root=BUILD_ROOT):
        if nlp not in LABELS:
            raise ValueError(f"nlp must be one of {', '.join(LABELS)}, got {nlp!r}")
        self.name, self.label = f"acados-{nlp}", LABELS[nlp] + f", {integrator}"
        # Converged SQP needs the line search: with full Gauss-Newton steps it cycles to the
        # iteration limit in 70 of 300 windows on `realistic` at 30 Hz and the loop diverges
        # (47 cm RMS; 2.2 cm with MERIT_BACKTRACKING). RTI takes one full step by design.
        globalization = globalization if nlp == "sqp" else "FIXED_STEP"
        self.n, self.dt = settings.horizon, settings.dt
        self.params = settings.model_params
        self.actuation = act = peer_actuation.of(settings)
        if act.accel_bound is not None and not act.servo:
            raise ValueError("the acados peer bounds the acceleration through its servo states only: "
                             f"accel_max {act.accel_max} with input_bounds needs servo_tau > 0, got {act.servo_tau}")
        self.nx = cc.NX_SERVO if act.servo else cc.NX
        # RK4 / Gauss steps of at most 50 ms: 2 per period at 10 Hz, 1 at 30 Hz; with servos at
        # most tau / 2 as well (RK4 meets exp(-h / tau) to 4e-4 per step there, 2 % at h = tau).
        h_max = min(0.05, 0.5 * min(act.servo_tau)) if act.servo else 0.05
        steps = max(1, int(np.ceil(self.dt / h_max - 1e-9)))
        # CONFIGURE terminal_lqr: the LQR cost-to-go of this peer's own discretization, in its
        # own state (terminal_cost.py); the terminal reference is then a state, rest on the path.
        self.terminal = (terminal_cost.continuous_cost_to_go(settings, act.servo_tau, steps, integrator)
                         if terminal_cost.wanted(settings) else None)
        terminal = {} if self.terminal is None else {"terminal_weight": self.terminal.tolist()}
        argv, env = acados_env.peer_command()
        self.proc = PeerProcess(argv, env=env)
        try:
            self.info = self.proc.request({
                "op": "configure", "rate_hz": settings.rate_hz, "horizon": self.n,
                "q_diag": list(settings.q_diag), "r_diag": list(settings.r_diag), "p_diag": list(settings.p_diag),
                **act.as_message(), "params": self.params, "nlp": nlp, "integrator": integrator,
                "tol": tol, "max_iter": max_iter, "steps_per_period": steps, "globalization": globalization,
                "build_root": str(build_root), **terminal})
        except Exception:
            self.proc.close()
            raise

    def step(self, x0, q_window) -> dict:
        n = self.n
        yref = [cc.stage_reference(q_window[i].tolist(), q_window[i + 1].tolist()) for i in range(n)]
        yref_e = (q_window[n].tolist() if self.terminal is None
                  else terminal_cost.continuous_rest_state(q_window[n], self.nx))
        reply = self.proc.request({"op": "step", "x": [float(v) for v in np.asarray(x0)[: self.nx]], "yref": yref,
                                   "yref_e": yref_e})
        reply["u"] = np.asarray(reply["u"], float)
        return reply

    def close(self) -> None:
        self.proc.close()
