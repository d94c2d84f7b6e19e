"""Experiments: one run end to end, Table 1 / Fig. 2, and the Fig. 1 horizon sweep."""
from __future__ import annotations

import json
from pathlib import Path


from .link import FaultInjection
from .report import format_summary, write_results
from .runner import run_closed_loop
from .settings import CONTROLLER_LABELS, RunSettings, load_reference_csv
from .targets import open_target


def run_one(settings: RunSettings, target_spec: str, out: Path | None, progress=True, corrupt_prob=0.0,
            drop_prob=0.0, seed_faults=1, setup_corrupt_prob=0.0, setup_drop_prob=0.0, on_tick=None):
    """Start the target, run, stop it; write the files when ``out`` is given.

    ``corrupt_prob`` / ``drop_prob``: share of MEASUREMENT frames damaged / left out;
    ``setup_*``: the same for the other frames (HELLO, CONFIGURE, START, REFERENCE_POINT, STOP).
    trace.csv is written while the run goes (``out / "trace.csv"``).
    """
    from .report import TraceWriter

    points, live = None, None
    if settings.reference == "mouse":
        from codegen.models import CRANE

        from .mouse import MouseReference
        from .reference import Superellipse

        live = MouseReference(CRANE, start=Superellipse(*settings.superellipse, h0=settings.h0).output(0.0))
    elif settings.reference is not None:
        points = load_reference_csv(settings.reference)
    faults = FaultInjection(corrupt_prob, drop_prob, setup_corrupt_prob, setup_drop_prob, seed_faults)
    faults = faults if faults.active else None
    trace_path = out / "trace.csv" if out is not None else None
    with open_target(target_spec, faults) as target:
        writer = TraceWriter(trace_path) if trace_path is not None else None
        res = run_closed_loop(settings, target, progress=progress, points=points, live_reference=live,
                              trace_writer=writer, on_tick=on_tick)
    res["trace_path"] = trace_path
    if faults is not None:
        res["summary"]["host_link"]["injected"] = faults.report()
    paths = write_results(res, out) if out is not None else None
    return res, paths


PAPER_TABLE1 = {  # experimental normed cost, Table 1 of the paper
    "ik": {6: 0.2973, 10: 0.2786, 30: 0.2870},
    "lqr": {6: 0.1909, 10: 0.1705, 30: 0.1512},
    "full-ff": {6: 0.0177, 10: 0.0102, 30: 0.0091},
    "full-fb": {6: 0.0174, 10: 0.0064, 30: 0.0068},
    "rhc": {6: 0.0073, 10: 0.0097, 30: 0.2150},
}
TABLE_ORDER = ["ik", "lqr", "full-ff", "full-fb", "rhc"]


def table1(out: Path, target_spec="host", scenario="nominal", rates=(6.0, 10.0, 30.0), seed=0, progress=True):
    from .plots import fig2_plot

    out.mkdir(parents=True, exist_ok=True)
    runs, rows = {}, []
    for rate in rates:
        for controller in TABLE_ORDER:
            s = RunSettings(controller=controller, rate_hz=rate, horizon=15, scenario=scenario, seed=seed)
            res, _ = run_one(s, target_spec, out / f"{controller}_{rate:g}hz", progress=progress)
            res["label"] = CONTROLLER_LABELS[controller]
            runs[(controller, rate)] = res
            sm = res["summary"]
            rows.append({"controller": controller, "rate_hz": rate, "normed_cost": sm["normed_cost"],
                         "paper_normed_cost": PAPER_TABLE1[controller].get(int(rate)),
                         "rms_error_m": sm["rms_error_m"], "max_error_m": sm["max_error_m"],
                         "deadline_misses": sm["deadline_misses"], "solve_us_median": sm["solve_us"]["median"],
                         "solve_us_max": sm["solve_us"]["max"], "iterations_max": sm["iterations"]["max"]})
            print(format_summary(sm))
    fig2_plot(runs, out / "fig2.png", rates)
    (out / "table1.json").write_text(json.dumps({"target": target_spec, "scenario": scenario, "rows": rows},
                                                indent=2) + "\n")
    (out / "table1.md").write_text(_table_md(rows, rates, target_spec, scenario))
    print((out / "table1.md").read_text())
    return rows


def _table_md(rows, rates, target, scenario) -> str:
    head = "| Controller | " + " | ".join(f"{r:g} Hz ours | {r:g} Hz paper" for r in rates) + " |"
    sep = "|---|" + "---|---|" * len(rates)
    lines = [f"Normed cost, {scenario} plant, target {target} (paper: experimental, Table 1)", "", head, sep]
    for c in TABLE_ORDER:
        cells = []
        for r in rates:
            row = next(x for x in rows if x["controller"] == c and x["rate_hz"] == r)
            paper = row["paper_normed_cost"]
            cells.append(f"{row['normed_cost']:.4f} | {'-' if paper is None else f'{paper:.4f}'}")
        label = CONTROLLER_LABELS[c] + (" (N = 15)" if c == "rhc" else "")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    lines += ["", "RMS payload error [cm]:", "", "| Controller | " + " | ".join(f"{r:g} Hz" for r in rates) + " |",
              "|---|" + "---|" * len(rates)]
    for c in TABLE_ORDER:
        cells = [f"{next(x for x in rows if x['controller'] == c and x['rate_hz'] == r)['rms_error_m'] * 100:.2f}"
                 for r in rates]
        lines.append(f"| {CONTROLLER_LABELS[c]} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _fig1_point(args):
    rate, steps, target_spec, scenario = args
    s = RunSettings(controller="rhc", rate_hz=rate, horizon=steps, scenario=scenario)
    res, _ = run_one(s, target_spec, None, progress=False)
    sm = res["summary"]
    return {"rate_hz": rate, "horizon": steps, "horizon_s": steps / rate, "normed_cost": sm["normed_cost"],
            "rms_error_m": sm["rms_error_m"], "solve_us_mean": sm["solve_us"]["mean"],
            "solve_us_std": sm["solve_us"]["std"], "solve_us_max": sm["solve_us"]["max"],
            "solve_us_min": sm["solve_us"]["min"],
            "iterations_max": sm["iterations"]["max"], "deadline_misses": sm["deadline_misses"],
            "converged": sm["solver_status"].get("converged", 0), "steps": sm["steps"]}


def fig1(out: Path, target_spec="host", scenario="nominal", rates=(10.0, 30.0), horizons=(0.4, 0.8, 1.2, 2.0),
         jobs=2, progress=True):
    """Every RHC step converges (generous budget, as in the paper's simulation) and is timed."""
    from concurrent.futures import ProcessPoolExecutor

    from .plots import fig1_plot

    out.mkdir(parents=True, exist_ok=True)
    tasks = sorted({(rate, max(1, int(round(h * rate)))) for rate in rates for h in horizons})
    work = [(rate, n, target_spec, scenario) for rate, n in tasks]
    rows = []
    with ProcessPoolExecutor(max_workers=max(1, jobs)) as pool:
        it = pool.map(_fig1_point, work)
        if progress:
            from tqdm import tqdm
            it = tqdm(it, total=len(work), unit="run", desc="fig1")
        rows = list(it)
    fig1_plot(rows, out / "fig1.png")
    (out / "fig1.json").write_text(json.dumps({"target": target_spec, "scenario": scenario, "rows": rows},
                                              indent=2) + "\n")
    for r in rows:
        print(f"{r['rate_hz']:5.0f} Hz  N={r['horizon']:3d} ({r['horizon_s']:.2f} s)  normed cost "
              f"{r['normed_cost']:.5f}  compute {r['solve_us_mean'] / 1e3:.3f} +- {r['solve_us_std'] / 1e3:.3f} ms")
    return rows
