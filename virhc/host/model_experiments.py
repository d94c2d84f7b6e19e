"""``table1`` and ``fig1`` for any model (``--model NAME|FILE.py``), as sweeps.

* :func:`model_table1`: every controller at every rate (the paper's Table 1 / Fig. 2 shape):
  the normed cost (against the paper's experimental figures, for the crane), the tracking RMS /
  max of the model's output, solver figures, and the output against its reference per rate
  (table1.png).
* :func:`model_fig1`: RHC against the horizon length at each rate, every window converged
  (the paper's Fig. 1): tracking RMS, normed cost and compute time per step (fig1.png).

Both are sweeps (:mod:`virhc.host.sweep`): the runs go as dask.distributed tasks (a LocalCluster
of ``jobs`` workers, or ``scheduler``), every finished run is saved in OUT/runs/ with its folder
(summary.json, trace.csv, tracking.png), a study started again skips the saved runs, and
OUT/sweep.{parquet,csv,md,png} hold the table of all of them. A run that fails (a controller that
cannot hold the system, a firmware that stops) is a row with its error, not the end of the study.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from virhc.models import get_model

from .settings import CONTROLLER_LABELS

TABLE_ORDER = ["ik", "lqr", "full-ff", "full-fb", "rhc"]
DURATION_S = 10.0
PAPER_TABLE1 = {  # the crane's experimental normed cost, Table 1 of the paper
    "ik": {6: 0.2973, 10: 0.2786, 30: 0.2870},
    "lqr": {6: 0.1909, 10: 0.1705, 30: 0.1512},
    "full-ff": {6: 0.0177, 10: 0.0102, 30: 0.0091},
    "full-fb": {6: 0.0174, 10: 0.0064, 30: 0.0068},
    "rhc": {6: 0.0073, 10: 0.0097, 30: 0.2150},
}


def _study(name: str, data: dict, out: Path, jobs: int, scheduler: str | None, progress: bool):
    """Expand and run one study's sweep; its rows with the run folders' paths."""
    from .sweep import expand, run_sweep

    sweep = expand({"name": name, "keep_runs": True, **data}, name)
    res = run_sweep(sweep, out, scheduler=scheduler, workers=jobs, progress=progress)
    print(f"{name}: {len(res.rows)} runs ({res.executed} run now, {res.skipped} saved before) in {res.wall_s:.1f} s",
          file=sys.stderr)
    for row in res.rows:
        row["run_dir"] = str(out / "runs" / row["key"])
    return res.rows


def _rows_ok(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in r.items() if k != "error" or v} for r in rows]


def model_table1(spec: str, out: Path, target: str = "host", scenario: str = "nominal", rates=(6.0, 10.0, 30.0),
                 seed: int = 0, progress: bool = True, jobs: int = 2, scheduler: str | None = None) -> list[dict]:
    """Every controller at every rate on ``spec``'s built-in reference; table1.{json,md,png}."""
    model = get_model(spec)
    horizon = int(model.tuning.get("horizon", (15,))[0])
    out.mkdir(parents=True, exist_ok=True)
    rows = _study(f"{model.name}-table1", {
        "base": {"model": spec, "target": target, "scenario": scenario, "horizon": horizon,
                 "duration_s": DURATION_S, "seed": seed},
        "grid": {"rate_hz": [float(r) for r in rates], "controller": TABLE_ORDER}}, out, jobs, scheduler, progress)
    rows = _rows_ok(rows)
    for row in rows:
        row["horizon"] = horizon
        if model.name == "crane":
            row["paper_normed_cost"] = PAPER_TABLE1[row["controller"]].get(int(row["rate_hz"]))
    _table1_plot(model, rows, rates, out / "table1.png")
    (out / "table1.json").write_text(json.dumps({"model": model.name, "target": target, "scenario": scenario,
                                                 "duration_s": DURATION_S, "rows": rows}, indent=2) + "\n")
    (out / "table1.md").write_text(table1_markdown(model, rows, rates, target, scenario))
    print((out / "table1.md").read_text())
    return rows


def table1_markdown(model, rows, rates, target, scenario) -> str:
    unit = model.units.get(model.outputs[0], "")
    def row_of(c, r):
        return next(x for x in rows if x["controller"] == c and x["rate_hz"] == r)

    def label(c):
        return CONTROLLER_LABELS[c] + (f" (N = {rows[0]['horizon']})" if c == "rhc" else "")

    paper = model.name == "crane"
    lines = [f"{model.name}: normed cost, {scenario} plant, target {target}"
             + (" (paper: experimental, Table 1)" if paper else ""), "",
             "| Controller | " + " | ".join(f"{r:g} Hz ours | {r:g} Hz paper" if paper else f"{r:g} Hz"
                                           for r in rates) + " |", "|---|" + ("---|---|" if paper else "---|") * len(rates)]
    for c in TABLE_ORDER:
        cells = []
        for r in rates:
            row = row_of(c, r)
            ours = "failed" if "error" in row else f"{row['normed_cost']:.4f}"
            known = row.get("paper_normed_cost")
            cells.append(f"{ours} | {'-' if known is None else f'{known:.4f}'}" if paper else ours)
        lines.append(f"| {label(c)} | " + " | ".join(cells) + " |")
    lines += ["", f"RMS tracking error of ({', '.join(model.outputs)}) [{unit or 'output units'}], "
              f"{DURATION_S:g} s of the built-in reference:", "",
              "| Controller | " + " | ".join(f"{r:g} Hz" for r in rates) + " |", "|---|" + "---|" * len(rates)]
    for c in TABLE_ORDER:
        cells = []
        for r in rates:
            row = row_of(c, r)
            cells.append("failed" if "error" in row else f"{row['rms_error']:.4g}")
        lines.append(f"| {label(c)} | " + " | ".join(cells) + " |")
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


def _table1_plot(model, rows: list[dict], rates, path: Path) -> None:
    """The first tracked output over time of every (controller, rate) run, one panel per rate."""
    from virhc.api import load_run

    plt = _plt()
    fig, axes = plt.subplots(len(rates), 1, figsize=(10, 3 * len(rates)), sharex=True, squeeze=False)
    name = model.outputs[0]
    for ax, rate in zip(axes[:, 0], rates):
        drawn = False
        for row in sorted((r for r in rows if r["rate_hz"] == rate and "error" not in r),
                          key=lambda r: TABLE_ORDER.index(r["controller"])):
            trace = load_run(row["run_dir"]).trace
            if not drawn:
                ax.plot(trace["t"], trace[f"ref_{name}"], "k--", lw=1, label="reference")
                drawn = True
            ax.plot(trace["t"], trace[name], lw=1.2, label=CONTROLLER_LABELS[row["controller"]])
        unit = model.units.get(name, "")
        ax.set_ylabel(f"{name} [{unit}]" if unit else name)
        ax.set_title(f"{model.name}, {rate:g} Hz")
        ax.legend(fontsize=7, ncol=3)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def model_fig1(spec: str, out: Path, target: str = "host", scenario: str = "nominal", rates=(10.0, 30.0),
               horizons=(0.2, 0.5, 1.0, 1.5, 2.0), jobs: int = 2, progress: bool = True,
               scheduler: str | None = None) -> list[dict]:
    """RHC against the horizon length (seconds) at each rate on ``spec``; fig1.{json,png}.

    No iteration cap and the whole period as the budget (the most CONFIGURE allows; lockstep, so
    the plant waits), so a window stops on the tolerance and its time is the converged step's."""
    model = get_model(spec)
    out.mkdir(parents=True, exist_ok=True)
    tasks = sorted({(float(rate), max(1, int(round(h * rate)))) for rate in rates for h in horizons})
    rows = _study(f"{model.name}-fig1", {
        "base": {"model": spec, "target": target, "scenario": scenario, "controller": "rhc",
                 "duration_s": DURATION_S, "max_iterations": 0},
        "cases": [{"rate_hz": rate, "horizon": n, "budget_us": int(1e6 / rate)} for rate, n in tasks]},
        out, jobs, scheduler, progress)
    rows = sorted(_rows_ok(rows), key=lambda r: (r["rate_hz"], r["horizon"]))
    for row in rows:
        row["horizon_s"] = row["horizon"] / row["rate_hz"]
    _fig1_plot(model, rows, out / "fig1.png")
    (out / "fig1.json").write_text(json.dumps({"model": model.name, "target": target, "scenario": scenario,
                                               "rows": rows}, indent=2) + "\n")
    for r in rows:
        what = r.get("error") or (f"RMS {r['rms_error']:.4g}  normed cost {r['normed_cost']:.5f}  compute "
                                  f"{r['solve_us_mean'] / 1e3:.3f} +- {r['solve_us_std'] / 1e3:.3f} ms")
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
