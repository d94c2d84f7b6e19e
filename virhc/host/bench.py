"""``python -m virhc bench``: the C++ solver against the paper's Python style and CasADi/IPOPT.

For each rate and horizon N, one closed-loop RHC run on the host firmware gives
the windows met along the reference (and the firmware's own per-tick timing);
the same windows, from the same initial guesses (a rollout of the previous
window's solution, shifted), are then solved by the C++ solver alone (timed in
process, the core module's solve_windows), the Python reference optimizer, and IPOPT. The
emulated board runs the same closed loop and reports instructions per step.
All figures of one report come from one run on one machine.
"""
from __future__ import annotations

import json
import os
import platform
import time
from pathlib import Path

import numpy as np

from virhc import codegen

from .experiment import run_one
from . import protocol as proto
from .metrics import stats
from .reference import Superellipse
from .settings import RunSettings

TOLERANCE = 1e-6
RATES = (10.0, 30.0)
HORIZONS = (5, 10, 15, 20, 30, 40)


def machine() -> dict:
    cpu = ""
    try:
        cpu = next(line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                   if line.startswith("model name"))
    except (OSError, StopIteration):
        cpu = platform.processor()
    return {"cpu": cpu or platform.machine(), "cores": os.cpu_count(), "system": platform.platform(),
            "python": platform.python_version()}


def windows_from_run(res: dict, settings: RunSettings) -> list[tuple[float, np.ndarray]]:
    """(t_start, x_start) of every window the firmware optimized: the prediction from its estimate."""
    mdl = codegen.load_model("crane", dt=settings.dt)
    out = []
    for k, (cmd, tel) in enumerate(zip(res["trace"].commands, res["trace"].telemetry)):
        if cmd is None or tel is None:
            continue
        x_start = mdl.step(np.array(tel.estimate), np.array(cmd.target))
        out.append(((k + 1) * settings.dt, x_start))
    return out


def reference_window(settings: RunSettings, t_start: float, n: int):
    ref = Superellipse(*settings.superellipse, h0=settings.h0)
    t = t_start + np.arange(n + 1) * settings.dt
    q = ref.configs(t)
    xref = np.zeros((n + 1, 8))
    xref[:, :4] = q
    return xref, q[1:, 2:].copy()


def solver_bench(settings: RunSettings, n: int, windows, guesses) -> list[dict]:
    """The C++ solver alone on ``windows``, timed in process (the core module of make build's tree)."""
    from .core_binding import load

    f = lambda a: np.ascontiguousarray(a, dtype=float)
    core = load("crane")
    return core.solve_windows(settings.rate_hz, n, TOLERANCE, f(settings.q_diag), f(settings.r_diag),
                              f(settings.p_diag), f([t for t, _ in windows]), f([x for _, x in windows]),
                              f(np.array(guesses, float).reshape(len(windows), n, -1)))


def python_bench(settings, n, windows, guesses) -> list[dict]:
    from .reference_optimizer import ProjectionOptimizer, QuadraticCost

    mdl = codegen.load_model("crane", dt=settings.dt)
    Q, R, P = settings.weights()
    rows = []
    for (t, x0), g in zip(windows, guesses):
        xref, uref = reference_window(settings, t, n)
        t0 = time.perf_counter()
        opt = ProjectionOptimizer.from_guess(mdl, QuadraticCost(Q, R, P, xref, uref), x0, g, tolerance=TOLERANCE)
        it, rep = 0, None
        while it < 100:
            rep = opt.iterate("newton")  # warm guesses: Newton from the start, as the firmware
            it += 1
            if rep.converged or rep.line_search_failed:
                break
        rows.append({"us": (time.perf_counter() - t0) * 1e6, "iterations": it, "cost": opt.J, "dcost": rep.dcost})
    return rows


def ipopt_bench(settings, n, windows, guesses) -> list[dict]:
    from .ipopt_baseline import IpoptWindowSolver

    mdl = codegen.load_model("crane", dt=settings.dt)
    solver = IpoptWindowSolver(mdl, n, settings.q_diag, settings.r_diag, settings.p_diag)
    rows = []
    for (t, x0), g in zip(windows, guesses):
        xref, uref = reference_window(settings, t, n)
        U, cost, iterations, seconds, ok = solver.solve(x0, xref, uref, g)
        rows.append({"us": seconds * 1e6, "iterations": iterations, "cost": cost, "success": ok})
    return rows


def _row(solver, rate, n, samples, costs=None, iterations=None, instructions=None, extra=None) -> dict:
    s = stats(samples)
    row = {"solver": solver, "rate_hz": rate, "horizon": n, "windows": len(samples),
           "solve_us_median": s["median"], "solve_us_p99": s["p99"], "solve_us_max": s["max"],
           "solve_us_mean": s["mean"], "instructions_median": None, "instructions_max": None,
           "iterations_median": float(np.median(iterations)) if iterations else None,
           "iterations_max": int(max(iterations)) if iterations else None,
           "cost": float(np.mean(costs)) if costs else None}
    if instructions:
        row["instructions_median"] = int(np.median(instructions))
        row["instructions_max"] = int(max(instructions))
    row.update(extra or {})
    return row


def bench_point(rate, n, duration, subset, board: bool, progress) -> list[dict]:
    settings = RunSettings(controller="rhc", rate_hz=rate, horizon=n, duration_s=duration)
    run, _ = run_one(settings, "host", None, progress=False)
    tels = [t for t in run["trace"].telemetry if t is not None]
    rows = [_row("host-firmware", rate, n, [t.compute_us for t in tels], iterations=[t.iterations for t in tels])]
    windows = windows_from_run(run, settings)
    # Guesses: the previous window's solution shifted by one step, as a warm start does.
    _, uref0 = reference_window(settings, windows[0][0], n)
    cold = solver_bench(settings, n, windows, [reference_window(settings, t, n)[1] for t, _ in windows])
    guesses = [uref0] + [np.vstack([c["U"][1:], c["U"][-1:]]) for c in cold[:-1]]
    pick = np.unique(np.linspace(0, len(windows) - 1, min(subset, len(windows))).astype(int))
    win = [windows[i] for i in pick]
    gs = [guesses[i] for i in pick]
    cpp = solver_bench(settings, n, win, gs)
    rows.append(_row("host", rate, n, [r["us"] for r in cpp], [r["cost"] for r in cpp], [r["iterations"] for r in cpp],
                     extra={"converged": sum(r["status"] == proto.SolverStatus.CONVERGED for r in cpp)}))
    py = python_bench(settings, n, win, gs)
    rows.append(_row("python", rate, n, [r["us"] for r in py], [r["cost"] for r in py], [r["iterations"] for r in py]))
    ip = ipopt_bench(settings, n, win, gs)
    rows.append(_row("ipopt", rate, n, [r["us"] for r in ip], [r["cost"] for r in ip], [r["iterations"] for r in ip],
                     extra={"converged": sum(r["success"] for r in ip)}))
    if board:
        rows += board_rows(settings)
    base = next(r for r in rows if r["solver"] == "host")["solve_us_median"]
    for r in rows:
        r["ratio_to_host"] = r["solve_us_median"] / base if base else None
    return rows


def board_rows(settings: RunSettings) -> list[dict]:
    """The closed loop on each emulated board whose crane firmware is built: ``board`` (the
    Cortex-M7, double) and ``board-m4f`` (the Cortex-M4F, in its build's precision), each with
    its board, precision and footprint (RAM = data + bss with the stack, text) as keys."""
    from .board_figures import elf_sizes
    from .qemu import BOARD_ENV, firmware_precision, instructions_from_us
    from .targets import board_elf_path

    rows = []
    for name, solver in (("m7", "board"), ("m4f", "board-m4f")):
        elf = board_elf_path(name)
        if not elf.is_file():
            continue
        saved = os.environ.get(BOARD_ENV)
        os.environ[BOARD_ENV] = name
        try:
            brd, _ = run_one(settings, "qemu", None, progress=False)
        finally:
            if saved is None:
                os.environ.pop(BOARD_ENV)
            else:
                os.environ[BOARD_ENV] = saved
        btel = [t for t in brd["trace"].telemetry if t is not None]
        sizes = elf_sizes(elf) or {}
        rows.append(_row(solver, settings.rate_hz, settings.horizon, [t.compute_us for t in btel],
                         iterations=[t.iterations for t in btel],
                         instructions=[instructions_from_us(t.compute_us) for t in btel],
                         extra={"deadline_misses": brd["summary"]["deadline_misses"], "board": name,
                                "precision": firmware_precision(elf), "ram_bytes": sizes.get("ram_bytes"),
                                "text_bytes": sizes.get("text")}))
    return rows


def board_available() -> bool:
    from .targets import board_elf_path
    import shutil

    return shutil.which("qemu-system-arm") is not None and board_elf_path().is_file()


def model_bench_point(spec: str, rate: float, n: int, duration: float, board: bool) -> list[dict]:
    """Another model's figures: the firmware's own per-tick solve time on the host and (with
    ``board``) the emulated board's instructions per step, from closed-loop RHC runs on the
    model's built-in reference. (The solver-alone, Python and IPOPT rows replay the crane's
    windows through its own drivers: crane only so far.)"""
    from .model_loop import ModelLoopSettings
    from .model_run import run_model
    from .qemu import instructions_from_us

    rows = []
    for target in ("host", "qemu") if board else ("host",):
        settings = ModelLoopSettings(controller="rhc", rate_hz=rate, horizon=n, duration_s=duration)
        res = run_model(spec, target, None, settings, "nominal", progress=False)["result"]
        ok = res.measurement_status >= 0
        us, its = res.compute_us[ok].tolist(), res.iterations[ok].tolist()
        rows.append(_row("host-firmware" if target == "host" else "board", rate, n, us, iterations=its,
                         instructions=[instructions_from_us(u) for u in us] if target == "qemu" else None,
                         extra={"model": res.info.model_name, "deadline_misses": int(res.deadline_missed[ok].sum()),
                                "converged": res.status_counts()["converged"]}))
    base = rows[0]["solve_us_median"]
    for r in rows:
        r["ratio_to_host"] = r["solve_us_median"] / base if base else None
    return rows


def run_bench(out: Path, quick: bool = False, board: bool = True, progress: bool = True, model: str = "crane",
              peers: bool = False) -> int:
    """Every (rate, N) of the benchmark; ``model`` other than the crane: the firmware rows only
    (:func:`model_bench_point`), at the model's own rate and 1/2x, 1x, 2x its horizon.
    ``peers``: also the closed-loop peers (virhc/host/peers/bench_peers.py), crane only."""
    from .bench_report import write_report

    if peers and model != "crane":
        raise ValueError("--peers runs the crane's peers only (their model is virhc/host/peers/continuous_crane.py)")
    out.mkdir(parents=True, exist_ok=True)
    if model != "crane":
        import shutil

        from virhc.models import get_model

        m = get_model(model)
        rate, horizon = float(m.tuning.get("rate_hz", (10.0,))[0]), int(m.tuning.get("horizon", (15,))[0])
        board = board and shutil.which("qemu-system-arm") is not None and shutil.which("arm-none-eabi-gcc") is not None
        horizons = (horizon,) if quick else sorted({max(1, horizon // 2), horizon, 2 * horizon})
        duration = 2.0 if quick else 10.0
        it = horizons
        if progress:
            from tqdm import tqdm
            it = tqdm(horizons, unit="config", desc=f"bench {m.name}")
        rows = [r for n in it for r in model_bench_point(model, rate, n, duration, board)]
        report = {"machine": machine(), "model": m.name, "tolerance": TOLERANCE, "quick": quick, "board": board,
                  "rows": rows}
        (out / "bench.json").write_text(json.dumps(report, indent=2) + "\n")
        write_report(report, out)
        print((out / "bench.md").read_text())
        return 0
    board = board and board_available()
    rates, horizons, duration, subset = ((10.0,), (5, 10), 2.0, 3) if quick else (RATES, HORIZONS, 10.0, 20)
    points = [(r, n) for r in rates for n in horizons]
    it = points
    if progress:
        from tqdm import tqdm
        it = tqdm(points, unit="config", desc="bench")
    rows = []
    for rate, n in it:
        rows += bench_point(rate, n, duration, subset, board, progress)
    report = {"machine": machine(), "tolerance": TOLERANCE, "quick": quick, "board": board, "rows": rows}
    if peers:
        from .peers.bench_peers import run_peer_bench

        report["peers"] = run_peer_bench(out, quick=quick, progress=progress)
    (out / "bench.json").write_text(json.dumps(report, indent=2) + "\n")
    write_report(report, out)
    print((out / "bench.md").read_text())
    return 0
