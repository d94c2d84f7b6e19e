"""The bench's handle on an acados peer process (SQP-RTI or converged SQP), in the project's venv."""
from __future__ import annotations

import numpy as np

from . import acados_env
from . import continuous_crane as cc
from .peer_protocol import PeerProcess

BUILD_ROOT = acados_env.ROOT / "build-acados"  # generated code; build-*/ is never committed
LABELS = {"rti": "acados SQP-RTI (one Gauss-Newton SQP iteration per tick)",
          "sqp": "acados SQP (Gauss-Newton, to convergence)"}


class AcadosPeer:
    state_kind = "continuous"  # takes [xr, r, th, vt] (continuous_crane.py)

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
        argv, env = acados_env.peer_command()
        self.proc = PeerProcess(argv, env=env)
        # RK4 / Gauss steps of at most 50 ms: 2 per period at 10 Hz, 1 at 30 Hz.
        steps = max(1, int(np.ceil(self.dt / 0.05 - 1e-9)))
        try:
            self.info = self.proc.request({
                "op": "configure", "rate_hz": settings.rate_hz, "horizon": self.n,
                "q_diag": list(settings.q_diag), "r_diag": list(settings.r_diag), "p_diag": list(settings.p_diag),
                "limits": list(settings.limits), "params": self.params, "nlp": nlp, "integrator": integrator,
                "tol": tol, "max_iter": max_iter, "steps_per_period": steps, "globalization": globalization,
                "build_root": str(build_root)})
        except Exception:
            self.proc.close()
            raise

    def step(self, x0, q_window) -> dict:
        n = self.n
        yref = [cc.stage_reference(q_window[i].tolist(), q_window[i + 1].tolist()) for i in range(n)]
        reply = self.proc.request({"op": "step", "x": [float(v) for v in x0], "yref": yref,
                                   "yref_e": q_window[n].tolist()})
        reply["u"] = np.asarray(reply["u"], float)
        return reply

    def close(self) -> None:
        self.proc.close()
