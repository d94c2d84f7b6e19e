"""``table1`` and ``fig1`` for any model (``--model NAME|FILE.py``): the paper's two studies on
another system's built-in reference.

* :func:`model_table1`: every controller at every rate (the crane's Table 1 / Fig. 2 shape);
  tracking RMS / max of the model's output, solver figures, and the output against its
  reference per rate (table1.png).
* :func:`model_fig1`: RHC against the horizon length at each rate, every window converged
  (as the crane's Fig. 1): tracking RMS and compute time per step (fig1.png).

The paper's normed cost is the crane's figure (:mod:`host.metrics`); another model's runs are
compared on the tracking error of its own output, in its own units. A run that fails (a
controller that cannot hold the system, a firmware that stops) is a row with its error, not
the end of the study.
"""
from __future__ import annotations

import json
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from codegen.models import get_model

from .link import LinkError
from .model_loop import ModelLoopSettings
from .model_run import ensure_board_firmware, ensure_host_firmware, run_model
from .settings import CONTROLLER_LABELS

TABLE_ORDER = ["ik", "lqr", "full-ff", "full-fb", "rhc"]
DURATION_S = 10.0


def _row(model_name: str, controller: str, rate: float, horizon: int, outcome) -> dict:
    base = {"model": model_name, "controller": controller, "rate_hz": rate, "horizon": horizon}
    if isinstance(outcome, str):
        return {**base, "error": outcome}
    s = outcome["summary"]
    row = {**base, "rms_error": s["rms_error"], "max_error": s["max_error"],
           "iterations_median": s["iterations_median"], "iterations_max": s["iterations_max"],
           "solve_us_median": s["compute_us_median"], "solve_us_max": s["compute_us_max"],
           "converged": s["solver_status"]["converged"], "lost_ticks": s["lost_ticks"],
           "deadline_misses": s["deadline_misses_firmware"]}
    if "board" in s:
        row["instructions_median"] = s["board"]["instructions_per_step"]["median"]
    return row


def _run(spec: str, target: str, controller: str, rate: float, horizon: int, scenario: str, seed: int,
         out: Path | None, configure=None):
    settings = ModelLoopSettings(controller=controller, rate_hz=rate, horizon=horizon, duration_s=DURATION_S,
                                 seed=seed, configure=configure or {})
    try:
        return run_model(spec, target, out, settings, scenario, progress=False)
    except (LinkError, RuntimeError) as err:  # the study goes on; the row says why
        return f"{type(err).__name__}: {err}"


def _prepare(spec: str, target: str) -> None:
    """Build the firmware once, before parallel runs would race to build it."""
    model = get_model(spec)
    (ensure_board_firmware if target == "qemu" else ensure_host_firmware)(model, spec)


def _progress(iterable, total: int, desc: str, on: bool):
    if not on:
        return iterable
    from tqdm import tqdm

    return tqdm(iterable, total=total, unit="run", desc=desc)


def model_table1(spec: str, out: Path, target: str = "host", scenario: str = "nominal", rates=(6.0, 10.0, 30.0),
                 seed: int = 0, progress: bool = True) -> list[dict]:
    """Every controller at every rate on ``spec``'s built-in reference; table1.{json,md,png}."""
    model = get_model(spec)
    horizon = int(model.tuning.get("horizon", (15,))[0])
    _prepare(spec, target)
    out.mkdir(parents=True, exist_ok=True)
    rows, runs = [], {}
    cases = [(c, r) for r in rates for c in TABLE_ORDER]
    for controller, rate in _progress(cases, len(cases), f"{model.name} table1", progress):
        outcome = _run(spec, target, controller, rate, horizon, scenario, seed, out / f"{controller}_{rate:g}hz")
        rows.append(_row(model.name, controller, rate, horizon, outcome))
        if not isinstance(outcome, str):
            runs[(controller, rate)] = outcome["result"]
    _table1_plot(model, runs, rates, out / "table1.png")
    (out / "table1.json").write_text(json.dumps({"model": model.name, "target": target, "scenario": scenario,
                                                 "duration_s": DURATION_S, "rows": rows}, indent=2) + "\n")
    (out / "table1.md").write_text(table1_markdown(model, rows, rates, target, scenario))
    print((out / "table1.md").read_text())
    return rows


def table1_markdown(model, rows, rates, target, scenario) -> str:
    unit = model.units.get(model.outputs[0], "")
    lines = [f"{model.name}: RMS tracking error of ({', '.join(model.outputs)}) [{unit or 'output units'}], "
             f"{scenario} plant, target {target}, {DURATION_S:g} s of the built-in reference", "",
             "| Controller | " + " | ".join(f"{r:g} Hz" for r in rates) + " |", "|---|" + "---|" * len(rates)]
    for c in TABLE_ORDER:
        cells = []
        for r in rates:
            row = next(x for x in rows if x["controller"] == c and x["rate_hz"] == r)
            cells.append("failed" if "error" in row else f"{row['rms_error']:.4g}")
        label = CONTROLLER_LABELS[c] + (f" (N = {rows[0]['horizon']})" if c == "rhc" else "")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    failed = [x for x in rows if "error" in x]
    if failed:
        lines += ["", "Failed runs:", ""] + [f"- {x['controller']} at {x['rate_hz']:g} Hz: {x['error']}"
                                             for x in failed]
    return "\n".join(lines) + "\n"


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _table1_plot(model, runs: dict, rates, path: Path) -> None:
    """The first tracked output over time of every (controller, rate) run, one panel per rate."""
    plt = _plt()
    fig, axes = plt.subplots(len(rates), 1, figsize=(10, 3 * len(rates)), sharex=True, squeeze=False)
    name = model.outputs[0]
    for ax, rate in zip(axes[:, 0], rates):
        drawn = False
        for (controller, r), res in runs.items():
            if r != rate:
                continue
            if not drawn:
                ax.plot(res.t, res.y_ref[:, 0], "k--", lw=1, label="reference")
                drawn = True
            ax.plot(res.t, res.y_true[:, 0], lw=1.2, label=CONTROLLER_LABELS[controller])
        unit = model.units.get(name, "")
        ax.set_ylabel(f"{name} [{unit}]" if unit else name)
        ax.set_title(f"{model.name}, {rate:g} Hz")
        ax.legend(fontsize=7, ncol=3)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _fig1_point(args) -> dict:
    spec, target, rate, steps, scenario = args
    # No iteration cap and the whole period as the budget (the most CONFIGURE allows; lockstep,
    # so the plant waits), so a window stops on the tolerance and its time is the converged step's.
    outcome = _run(spec, target, "rhc", rate, steps, scenario, 0, None,
                   configure={"max_iterations": 0, "budget_us": int(1e6 / rate)})
    row = _row(get_model(spec).name, "rhc", rate, steps, outcome)
    row["horizon_s"] = steps / rate
    if not isinstance(outcome, str):
        us = outcome["result"].compute_us[outcome["result"].measurement_status >= 0]
        row.update(solve_us_mean=float(np.mean(us)), solve_us_std=float(np.std(us)))
    return row


def model_fig1(spec: str, out: Path, target: str = "host", scenario: str = "nominal", rates=(10.0, 30.0),
               horizons=(0.2, 0.5, 1.0, 1.5, 2.0), jobs: int = 2, progress: bool = True) -> list[dict]:
    """RHC against the horizon length (seconds) at each rate on ``spec``; fig1.{json,png}."""
    model = get_model(spec)
    _prepare(spec, target)
    out.mkdir(parents=True, exist_ok=True)
    tasks = sorted({(rate, max(1, int(round(h * rate)))) for rate in rates for h in horizons})
    work = [(spec, target, rate, n, scenario) for rate, n in tasks]
    with ProcessPoolExecutor(max_workers=max(1, jobs)) as pool:
        rows = list(_progress(pool.map(_fig1_point, work), len(work), f"{model.name} fig1", progress))
    _fig1_plot(model, rows, out / "fig1.png")
    (out / "fig1.json").write_text(json.dumps({"model": model.name, "target": target, "scenario": scenario,
                                               "rows": rows}, indent=2) + "\n")
    for r in rows:
        what = r.get("error") or (f"RMS {r['rms_error']:.4g}  compute {r['solve_us_mean'] / 1e3:.3f} +- "
                                  f"{r['solve_us_std'] / 1e3:.3f} ms")
        print(f"{r['rate_hz']:5.0f} Hz  N={r['horizon']:3d} ({r['horizon_s']:.2f} s)  {what}")
    return rows


def _fig1_plot(model, rows: list[dict], path: Path) -> None:
    plt = _plt()
    rates = sorted({r["rate_hz"] for r in rows})
    fig, axes = plt.subplots(1, len(rates), figsize=(6 * len(rates), 4.2), squeeze=False)
    for ax, rate in zip(axes[0], rates):
        rr = sorted((r for r in rows if r["rate_hz"] == rate and "error" not in r), key=lambda r: r["horizon"])
        h = [r["horizon_s"] for r in rr]
        ax.plot(h, [r["rms_error"] for r in rr], "o-", color="tab:blue", label="RMS tracking error")
        ax.set_xlabel("horizon length [s]")
        ax.set_ylabel(f"RMS error [{model.units.get(model.outputs[0], 'output units')}]", color="tab:blue")
        ax2 = ax.twinx()
        mean = np.array([r["solve_us_mean"] for r in rr]) / 1e3
        std = np.array([r["solve_us_std"] for r in rr]) / 1e3
        ax2.plot(h, mean, "s-", color="tab:red", label="compute time per step")
        ax2.fill_between(h, np.maximum(mean - std, 1e-3), mean + std, color="tab:red", alpha=0.2)
        ax2.axhline(1e3 / rate, color="gray", ls="--", lw=1, label="dt")
        ax2.set_ylabel("compute time per step [ms]", color="tab:red")
        ax2.set_yscale("log")
        ax.set_title(f"{model.name}, {rate:g} Hz")
        lines = ax.get_lines()[:1] + ax2.get_lines()
        ax.legend(lines, [line.get_label() for line in lines], fontsize=8, loc="upper center")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


__all__ = ["TABLE_ORDER", "model_fig1", "model_table1", "table1_markdown"]
