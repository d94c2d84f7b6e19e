"""acados NMPC for the crane, as a peer process of the bench (runs in .venv-acados only).

    .venv-acados/bin/python virhc/host/peers/acados_peer.py     # speaks virhc/host/peers/peer_protocol.py

started by :mod:`virhc.host.peers.acados_env`, which sets ACADOS_SOURCE_DIR, LD_LIBRARY_PATH and
the import path. Imports numpy, acados_template and acados's own vendored CasADi (this venv's
``casadi``, never the project's), and its two sibling files by path: the model
(continuous_crane.py) and the protocol.

The OCP: the continuous crane (state xr, r, th, vt; velocity inputs), multiple shooting with
an explicit (ERK, RK4) or implicit (IRK, Gauss-Legendre) integrator over each control period,
a nonlinear least-squares cost with the firmware's weights (Gauss-Newton Hessian), the
configured speed limits as input bounds and the position limits as state bounds on xr, r
(stages 1..N), HPIPM on the partially condensed QP. ``nlp: "rti"`` is one SQP iteration per
tick (real-time iteration), ``nlp: "sqp"`` iterates to convergence. Each tick warm-starts
from the previous solution shifted by one stage.

With ``servo_tau`` (the firmware's CONFIGURE field, see peer_actuation.py) the model has the
first-order velocity servos as two more states (continuous_crane.rhs_servo), its input is the
commanded velocity, and the bounds are the firmware's (runtime/core/input_barrier.hpp) as hard
linear constraints ``lg <= C x + D u <= ug`` on every stage 0..N-1: the commanded configuration
``(xr, r) + dt vc`` within the position limits and, with ``accel_bound``, ``|vc - v|`` within it
(the servo's initial acceleration ``(vc - v) / tau`` within accel_max); the speed limits stay
input bounds. Without servos the OCP is the one above, unchanged.

With ``terminal_weight`` (CONFIGURE terminal_lqr: the LQR cost-to-go of this model's own
discretization, computed by the bench, virhc/host/peers/terminal_cost.py) the terminal cost is
``1/2 (x_N - x_ref)' P (x_N - x_ref)`` on the whole state, a LINEAR_LS cost with ``Vx_e = I``
and ``W_e = P`` (the stages keep their NONLINEAR_LS); the bench sends ``yref_e`` as the state at
rest on the path. Without it the terminal cost is the one above.

Generated code and the solver library go to ``build_root/<name>/``, named by a hash of every
setting that enters the code, and are reused when present (a second run does not rebuild).
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))  # the siblings, by path: this venv has no `host` package

import continuous_crane as cc  # noqa: E402
import peer_protocol  # noqa: E402

# Keys of the configure message that change the generated code (the rest are per run).
CODE_KEYS = ("rate_hz", "horizon", "q_diag", "r_diag", "p_diag", "limits", "params", "nlp", "integrator",
             "max_iter", "tol", "steps_per_period", "globalization", "servo_tau", "accel_bound", "terminal_weight")
# Of those, keys hashed only when set: a solver built before they existed keeps its name (and cache).
LATER_CODE_KEYS = ("terminal_weight",)


def solver_name(config: dict) -> str:
    blob = json.dumps({k: config.get(k) for k in CODE_KEYS
                       if k not in LATER_CODE_KEYS or config.get(k) is not None}, sort_keys=True)
    return f"crane_{config['nlp']}_" + hashlib.sha1(blob.encode()).hexdigest()[:10]


def build_ocp(config: dict, name: str, export_dir: Path):
    import casadi as ca  # acados's vendored CasADi, in this venv
    import numpy as np
    from acados_template import AcadosModel, AcadosOcp

    prm = config["params"]
    dt, n = 1.0 / config["rate_hz"], int(config["horizon"])
    xr_min, xr_max, r_min, r_max, vx_max, vr_max = config["limits"]

    servo = config.get("servo_tau")
    nx = cc.NX_SERVO if servo else cc.NX
    x, u, xdot = ca.SX.sym("x", nx), ca.SX.sym("u", cc.NU), ca.SX.sym("xdot", nx)
    f = cc.rhs_servo(ca, x, u, prm, servo) if servo else cc.rhs(ca, x, u, prm)
    model = AcadosModel()
    model.name, model.x, model.u, model.xdot = name, x, u, xdot
    model.f_expl_expr = f
    model.f_impl_expr = xdot - f
    model.cost_y_expr = cc.cost_y_servo(ca, x, u, prm, dt) if servo else cc.cost_y(ca, x, u, prm, dt)

    ocp = AcadosOcp()
    ocp.model = model
    ocp.dims.N = n
    w, w_e = cc.weights(config["q_diag"], config["r_diag"], config["p_diag"])
    ocp.cost.cost_type, ocp.cost.W, ocp.cost.yref = "NONLINEAR_LS", np.diag(w), np.zeros(cc.NY)
    if config.get("terminal_weight") is not None:
        _lqr_terminal_cost(ocp.cost, np, nx, config["terminal_weight"])
    else:
        model.cost_y_expr_e = cc.cost_y_e(ca, x, prm)
        ocp.cost.cost_type_e, ocp.cost.W_e, ocp.cost.yref_e = "NONLINEAR_LS", np.diag(w_e), np.zeros(cc.NY_E)

    c = ocp.constraints
    c.x0 = np.r_[0.0, 1.0, 0.0, 0.0, np.zeros(nx - cc.NX)]
    c.idxbu, c.lbu, c.ubu = np.array([0, 1]), np.array([-vx_max, -vr_max]), np.array([vx_max, vr_max])
    if servo:
        _servo_bounds(c, np, nx, dt, config["limits"], config.get("accel_bound"))
    else:  # ideal servos: the next state's (xr, r) is the commanded configuration
        c.idxbx, c.lbx, c.ubx = np.array([0, 1]), np.array([xr_min, r_min]), np.array([xr_max, r_max])
        c.idxbx_e, c.lbx_e, c.ubx_e = np.array([0, 1]), np.array([xr_min, r_min]), np.array([xr_max, r_max])

    o = ocp.solver_options
    o.tf = n * dt
    o.qp_solver = "PARTIAL_CONDENSING_HPIPM"
    o.hessian_approx = "GAUSS_NEWTON"
    o.integrator_type = config["integrator"]
    o.sim_method_num_stages = 4 if config["integrator"] == "ERK" else 2  # RK4 / 4th-order Gauss
    o.sim_method_num_steps = int(config["steps_per_period"])
    o.nlp_solver_type = "SQP_RTI" if config["nlp"] == "rti" else "SQP"
    if config["nlp"] == "sqp":
        o.nlp_solver_max_iter = int(config["max_iter"])
        o.nlp_solver_tol_stat = o.nlp_solver_tol_eq = o.nlp_solver_tol_ineq = o.nlp_solver_tol_comp = config["tol"]
        o.globalization = config.get("globalization") or "FIXED_STEP"
    o.qp_solver_warm_start = 1
    o.print_level = 0
    ocp.code_export_directory = str(export_dir / "c_generated_code")
    return ocp


def _lqr_terminal_cost(cost, np, nx: int, weight) -> None:
    """The terminal cost ``1/2 |x_N - yref_e|^2_P`` on the whole state: linear least squares
    (``Vx_e = I``) takes a full weight as it is, where NONLINEAR_LS would only repeat it."""
    p = np.asarray(weight, float)
    if p.shape != (nx, nx) or not np.allclose(p, p.T) or np.min(np.linalg.eigvalsh(p)) < -1e-12 * np.max(np.abs(p)):
        raise ValueError(f"terminal_weight must be a symmetric positive semidefinite {nx} x {nx} matrix")
    cost.cost_type_e, cost.Vx_e, cost.W_e, cost.yref_e = "LINEAR_LS", np.eye(nx), p, np.zeros(nx)


def _servo_bounds(c, np, nx: int, dt: float, limits, accel_bound) -> None:
    """The firmware's bounds with servos, as rows of ``lg <= C x + D u <= ug`` (stages 0..N-1):
    position of the commanded configuration ``(xr, r) + dt vc`` and, with ``accel_bound``,
    ``-b <= vc - v <= b`` per input (v: the servo's velocity, x[4:6])."""
    xr_min, xr_max, r_min, r_max = limits[:4]
    rows = []  # (C row, D row, lower, upper)

    def row(x_index, x_coef, u_index, u_coef, lower, upper):
        cx, du = np.zeros(nx), np.zeros(cc.NU)
        cx[x_index], du[u_index] = x_coef, u_coef
        rows.append((cx, du, lower, upper))

    row(0, 1.0, 0, dt, xr_min, xr_max)
    row(1, 1.0, 1, dt, r_min, r_max)
    for i, b in enumerate(accel_bound or ()):
        if not b > 0:
            raise ValueError(f"accel_bound[{i}] must be > 0 (m/s), got {b!r}")
        row(cc.NX + i, -1.0, i, 1.0, -b, b)
    c.C, c.D = np.array([r[0] for r in rows]), np.array([r[1] for r in rows])
    c.lg, c.ug = np.array([r[2] for r in rows]), np.array([r[3] for r in rows])


class AcadosCrane:
    """One acados solver; ``step`` takes the state and the window's cost references."""

    def __init__(self, config: dict):
        import numpy as np
        from acados_template import AcadosOcpSolver

        self.np = np
        name = solver_name(config)
        export = Path(config["build_root"]).resolve() / name
        export.mkdir(parents=True, exist_ok=True)
        json_file = export / "acados_ocp.json"
        t0 = time.perf_counter()
        ocp = build_ocp(config, name, export)
        lib = export / "c_generated_code" / f"libacados_ocp_solver_{name}.so"
        cached = lib.is_file() and json_file.is_file()
        cwd = os.getcwd()
        os.chdir(export)  # acados writes a few helper files into the working directory
        try:
            self.solver = AcadosOcpSolver(ocp, json_file=str(json_file), build=not cached, generate=not cached,
                                          verbose=False)
        finally:
            os.chdir(cwd)
        self.n = int(config["horizon"])
        self.started = False
        self.info = {"build_s": time.perf_counter() - t0, "cached": cached, "name": name, "dir": str(export)}

    def step(self, msg: dict) -> dict:
        np, s, n = self.np, self.solver, self.n
        t0 = time.perf_counter()
        x0 = np.asarray(msg["x"], float)
        if not self.started:  # first window: the state held, inputs zero
            for i in range(n + 1):
                s.set(i, "x", x0)
            for i in range(n):
                s.set(i, "u", x0[cc.NX:] if x0.size > cc.NX else np.zeros(cc.NU))  # servos: hold their velocity
            self.started = True
        s.set(0, "lbx", x0)
        s.set(0, "ubx", x0)
        for i, yref in enumerate(msg["yref"]):
            s.set(i, "yref", np.asarray(yref, float))
        s.set(n, "yref", np.asarray(msg["yref_e"], float))
        status = s.solve()
        u0 = s.get(0, "u")
        solve_us = float(np.ravel(s.get_stats("time_tot"))[0]) * 1e6  # acados's own clock
        iterations = int(np.ravel(s.get_stats("sqp_iter"))[0])
        # Warm start of the next window: this solution, one stage on.
        for i in range(n - 1):
            s.set(i, "x", s.get(i + 1, "x"))
            s.set(i, "u", s.get(i + 1, "u"))
        s.set(n - 1, "x", s.get(n, "x"))
        step_us = (time.perf_counter() - t0) * 1e6
        if not all(math.isfinite(v) for v in u0):
            raise RuntimeError(f"acados returned a non-finite input (status {status})")
        return {"u": [float(v) for v in u0], "solve_us": solve_us, "step_us": step_us, "iterations": iterations,
                "status": int(status)}


if __name__ == "__main__":
    if sys.argv[1:]:
        print(__doc__, file=sys.stderr)
        sys.exit(2)
    sys.exit(peer_protocol.serve(AcadosCrane))
