"""``python -m virhc ablation``: which properties of the VI matter.

Every discrete map of the same model (``vi``, ``vi-left``, ``euler``, ``rk4``;
docs/discretizations.md) runs behind the same firmware, for every controller, rate and plant
scenario, against the same continuous plant (:class:`virhc.host.model_plant.ModelPlant`). Per run
(:func:`run_row`): tracking RMS / max of the output, the normed cost
(:func:`virhc.host.model_metrics.normed_cost`), what the map predicts along the run (constraint
drift, output error; :func:`virhc.host.model_metrics.prediction_errors`), the estimator's error,
optimizer iterations and solve time, and every failure. Per map and rate, once: the map's
undamped energy behaviour (:func:`virhc.host.model_metrics.undamped_energy`).

Writes ``ablation.json`` (``rows``, ``energy``), ``ablation.md`` (tables), ``ablation.png``
(tracking RMS against rate per map, a panel per controller and scenario) and
``ablation_drift.png`` (prediction drift and error, energy, against rate per map). A run that
fails (a firmware that will not build, a controller that cannot hold the plant, an error
reply) is a row with its error text; the study goes on.

The realistic plant is random (measurement noise, dropouts): it runs once per ``seeds``
entry and the tables give the median over them; the nominal plant is deterministic and runs
once.
"""
from __future__ import annotations

import argparse
import json
import math
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

from virhc.codegen.discretizations import DISCRETIZATIONS
from virhc.models import get_model

from .arg_types import positive_float
from .model_loop import ModelLoopSettings, model_codec
from .model_run import SCENARIOS, ensure_board_firmware, ensure_host_firmware, run_model
from .settings import CONTROLLER_LABELS

CONTROLLERS = ("lqr", "rhc", "full-fb")
# Below the paper's rates (6, 10, 30 Hz) is where it claims the VI's structure helps most.
RATES = (2.0, 4.0, 6.0, 10.0, 30.0)
HORIZON = 15
DURATION_S = 10.0
ENERGY_DURATION_S = 200.0
SEEDS = (0,)
# Scenarios without randomness (the seed changes nothing): run once, with seed 0.
DETERMINISTIC = ("nominal",)
# The smoke grid (tests): two maps, RHC, two rates, the nominal plant, 4 s.
SMOKE = {"discretizations": ("vi", "rk4"), "controllers": ("rhc",), "rates": (2.0, 10.0),
         "scenarios": ("nominal",), "duration_s": 4.0, "energy_duration_s": 60.0}
ROW_KEYS = ("discretization", "controller", "rate_hz", "scenario", "seed", "rms_error_m", "max_error_m", "normed_cost",
            "constraint_drift", "prediction_rms_m", "estimator_rms", "estimator_state_rms", "iterations_median",
            "solve_us_median", "failures", "error")
MAP_STYLE = {"vi": ("tab:blue", "o-"), "vi-left": ("tab:cyan", "x--"), "euler": ("tab:red", "s-"),
             "rk4": ("tab:green", "^-")}


# Errors of the machine rather than of the run: the lockstep host sent no measurement for the
# firmware's watchdog (1 s) because the shared machine stalled it, or a firmware rebuild
# (run_model builds when runtime/ changed) failed while someone was editing or building. Such
# a run is tried again, up to RETRIES more times; the row counts its retries.
TRANSIENT = ("FAULTS.stop_reason watchdog", "_fw failed (cmake --build")
RETRIES = 2


# --- one run ---------------------------------------------------------------------------------
def _transient(error: str | None) -> bool:
    return bool(error) and any(t in error for t in TRANSIENT)


def _error_text(err: BaseException) -> str:
    return f"{type(err).__name__}: {err}"[:2000]


def _failure_row(case: dict, error: str) -> dict:
    return {**case, **{k: None for k in ROW_KEYS if k not in case}, "error": error,
            "failures": {"run_error": 1}}


def run_row(case: dict) -> dict:
    """One run of ``case`` (spec, target, discretization, controller, rate_hz, scenario, seed,
    horizon, duration_s[, configure]) and its metrics; a failure is a row with ``error``. A
    run that failed for the machine (``TRANSIENT``) is tried again."""
    for attempt in range(RETRIES + 1):
        row = _run_once(case)
        if not _transient(row.get("error")):
            break
    row["retries"] = attempt
    return row


def _run_once(case: dict) -> dict:
    from .model_metrics import estimator_errors, normed_cost, prediction_errors

    spec = case["spec"]
    model = get_model(spec)
    # The study compares discrete maps under one and the same prediction: ideal actuators and
    # no latency compensation, the model's limits (docs/ablation.md was measured so), whatever
    # the plant; a case's own configure overrides that.
    codec_defaults = model_codec(model).classes["Configure"]()
    ideal = {"servo_tau": (0.0,) * model.nu, "latency_s": 0.0, "limits": codec_defaults.limits}
    settings = ModelLoopSettings(controller=case["controller"], rate_hz=case["rate_hz"], horizon=case["horizon"],
                                 duration_s=case["duration_s"], discretization=case["discretization"],
                                 seed=case["seed"], configure={**ideal, **(case.get("configure") or {})})
    key = {k: v for k, v in case.items() if k not in ("spec", "configure")}
    t0 = time.monotonic()
    try:
        out = run_model(spec, case["target"], None, settings, case["scenario"], progress=False)
    except Exception as err:  # noqa: BLE001 - the study goes on; the row says why
        return _failure_row(key, _error_text(err))
    s, res = out["summary"], out["result"]
    status, faults = s["solver_status"], s["faults"]
    row = {**key, "rms_error_m": s["rms_error"], "max_error_m": s["max_error"],
           "iterations_median": s["iterations_median"], "solve_us_median": s["compute_us_median"],
           "solve_us_max": s["compute_us_max"], "lost_ticks": s["lost_ticks"],
           "deadline_misses": s["deadline_misses_firmware"], "error": None,
           "failures": {"solver_failed": status.get("failed", 0), "solver_fallback": status.get("fallback", 0),
                        "solver_budget": status.get("budget", 0), "vi_failures": faults["vi_failures"],
                        "solver_failures": faults["solver_failures"], "nonfinite_faults": faults["nonfinite_faults"],
                        "lost_ticks": s["lost_ticks"]}}
    if "board" in s:
        row["instructions_per_step_median"] = s["board"]["instructions_per_step"]["median"]
        row["instructions_per_step_max"] = s["board"]["instructions_per_step"]["max"]
    try:  # the metrics of a run that did finish: an error here is the row's too
        row["normed_cost"] = normed_cost(model, res)
        est = estimator_errors(model, res, case["discretization"])
        row["estimator_rms"], row["estimator_state_rms"] = est["configs"], est["state"]
        pred = prediction_errors(model, res, case["discretization"], case["horizon"])
        row.update(constraint_drift=pred["constraint_drift"], prediction_rms_m=pred["rms_m"],
                   prediction_max_m=pred["max_m"])
        row["failures"]["prediction_failed"] = pred["failed"]
    except Exception as err:  # noqa: BLE001
        row = {**{k: None for k in ROW_KEYS}, **row, "error": f"metrics: {_error_text(err)}"}
    row["wall_s"] = round(time.monotonic() - t0, 2)
    return row


def energy_row(task: tuple) -> dict:
    """The undamped energy behaviour of one map at one rate (a failure is a row with ``error``)."""
    from .model_metrics import undamped_energy

    spec, discretization, rate, duration = task
    try:
        return undamped_energy(get_model(spec), discretization, rate, duration)
    except Exception as err:  # noqa: BLE001
        return {"discretization": discretization, "rate_hz": rate, "duration_s": duration,
                "error": _error_text(err)}


# --- the grid --------------------------------------------------------------------------------
def prepare(spec: str, target: str, discretizations) -> dict[str, str]:
    """Build every map's firmware once, before parallel runs would race to build it; returns
    the build errors by map (those maps' runs become failure rows)."""
    model = get_model(spec)
    ensure = ensure_board_firmware if target == "qemu" else ensure_host_firmware
    errors = {}
    for d in discretizations:
        try:
            ensure(model, spec, d)
        except Exception as err:  # noqa: BLE001
            errors[d] = f"firmware build: {_error_text(err)}"
    return errors


def cases(spec: str, target: str, discretizations, controllers, rates, scenarios, duration_s: float,
          horizon: int = HORIZON, seeds=SEEDS) -> list[dict]:
    return [{"spec": spec, "model": get_model(spec).name, "target": target, "discretization": d, "controller": c,
             "rate_hz": float(r), "scenario": sc, "seed": int(seed), "horizon": horizon, "duration_s": duration_s}
            for sc in scenarios for c in controllers for d in discretizations for r in rates
            for seed in ((0,) if sc in DETERMINISTIC else seeds)]


def _key(row: dict) -> tuple:
    return row["scenario"], row["controller"], row["discretization"], row["rate_hz"], row["seed"]


def _progress(total: int, desc: str, on: bool):
    if not on:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="run", desc=desc)


def run_grid(work: list[dict], energy_tasks: list[tuple], jobs: int, build_errors: dict, progress: bool):
    """Rows of every case and energy rows of every task, ``jobs`` at a time."""
    rows: list[dict] = []
    energy: list[dict] = []
    todo = []
    for case in work:
        if case["discretization"] in build_errors:
            rows.append(_failure_row({k: v for k, v in case.items() if k != "spec"},
                                     build_errors[case["discretization"]]))
        else:
            todo.append(case)
    bar = _progress(len(todo) + len(energy_tasks), "ablation", progress)
    with ProcessPoolExecutor(max_workers=max(1, jobs)) as pool:
        futures = {pool.submit(run_row, c): ("run", c) for c in todo}
        futures.update({pool.submit(energy_row, t): ("energy", t) for t in energy_tasks})
        for fut in as_completed(futures):
            kind, what = futures[fut]
            try:
                result = fut.result()
            except Exception as err:  # noqa: BLE001 - a worker that died
                result = (_failure_row({k: v for k, v in what.items() if k != "spec"}, _error_text(err))
                          if kind == "run" else {"discretization": what[1], "rate_hz": what[2],
                                                 "error": _error_text(err)})
            (rows if kind == "run" else energy).append(result)
            if bar is not None:
                bar.update(1)
    if bar is not None:
        bar.close()
    order = {_key(c): i for i, c in enumerate(work)}
    rows.sort(key=lambda r: order[_key(r)])
    energy.sort(key=lambda e: (list(DISCRETIZATIONS).index(e["discretization"]), e["rate_hz"]))
    return rows, energy


def ablation(out: Path, spec: str = "crane", target: str = "host", discretizations=DISCRETIZATIONS,
             controllers=CONTROLLERS, rates=RATES, scenarios=SCENARIOS, duration_s: float = DURATION_S,
             energy_duration_s: float = ENERGY_DURATION_S, horizon: int = HORIZON, seeds=SEEDS, jobs: int = 2,
             progress: bool = True, extra_cases=()) -> dict:
    """The study (module docstring); writes ablation.{json,md,png} and ablation_drift.png into
    ``out`` and returns the json's content. ``extra_cases``: more cases (e.g. a test's)."""
    model = get_model(spec)
    t0 = time.monotonic()
    out.mkdir(parents=True, exist_ok=True)
    build_errors = prepare(spec, target, discretizations)
    work = cases(spec, target, discretizations, controllers, rates, scenarios, duration_s, horizon, seeds)
    work += [{"spec": spec, "model": model.name, "target": target, "horizon": horizon, "duration_s": duration_s,
              "seed": 0, **c} for c in extra_cases]
    energy_tasks = [(spec, d, float(r), energy_duration_s) for d in discretizations for r in rates]
    rows, energy = run_grid(work, energy_tasks, jobs, build_errors, progress)
    doc = {"model": model.name, "spec": spec, "target": target, "duration_s": duration_s, "horizon": horizon,
           "energy_duration_s": energy_duration_s, "discretizations": list(discretizations),
           "controllers": list(controllers), "rates": [float(r) for r in rates], "scenarios": list(scenarios),
           "seeds": [int(x) for x in seeds],
           "wall_s": round(time.monotonic() - t0, 1), "rows": rows, "energy": energy}
    (out / "ablation.json").write_text(json.dumps(_jsonable(doc), indent=2, allow_nan=False) + "\n")
    write_report(out, doc)
    return doc


def retry_transient(out: Path, jobs: int = 2, progress: bool = True) -> dict:
    """Run again the rows of ``out``'s ablation.json that failed for the machine
    (``TRANSIENT``), put their new rows in, and write the json and the report again."""
    path = out / "ablation.json"
    doc = json.loads(path.read_text())
    spec = doc.get("spec", doc["model"])
    again = [i for i, r in enumerate(doc["rows"]) if _transient(r.get("error"))]
    keep = ("model", "target", "discretization", "controller", "rate_hz", "scenario", "seed", "horizon", "duration_s")
    work = [{"spec": spec, **{k: doc["rows"][i][k] for k in keep}} for i in again]
    bar = _progress(len(work), "ablation again", progress)
    with ProcessPoolExecutor(max_workers=max(1, jobs)) as pool:
        for i, row in zip(again, pool.map(run_row, work)):
            doc["rows"][i] = row
            if bar is not None:
                bar.update(1)
    if bar is not None:
        bar.close()
    doc["rerun_rows"] = doc.get("rerun_rows", 0) + len(again)
    path.write_text(json.dumps(_jsonable(doc), indent=2, allow_nan=False) + "\n")
    write_report(out, doc)
    return doc


def write_report(out: Path, doc: dict) -> None:
    """ablation.md, ablation.png and ablation_drift.png of a study's ``doc`` (its json)."""
    (out / "ablation.md").write_text(markdown(doc, get_model(doc["model"])))
    plot_tracking(doc, out / "ablation.png")
    plot_drift(doc, out / "ablation_drift.png")


def _jsonable(value):
    """NaN and infinities as None (strict JSON)."""
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


# --- tables ----------------------------------------------------------------------------------
def _fmt(value, spec: str = ".3g") -> str:
    return "-" if value is None else format(value, spec)


def _find(rows, **key):
    return next((r for r in rows if all(r.get(k) == v for k, v in key.items())), None)


def _select(rows, **key):
    return [r for r in rows if all(r.get(k) == v for k, v in key.items())]


def _median(rows, column: str):
    """The median of ``column`` over ``rows`` (the seeds of one case) that have it, and how
    many rows failed (an error, or no value)."""
    vals = [r[column] for r in rows if r.get(column) is not None and r.get("error") is None]
    return (float(np.median(vals)) if vals else None), len(rows) - len(vals)


def _cell(rows, column: str, spec: str) -> str:
    value, failed = _median(rows, column)
    if not rows:
        return ""
    if value is None:
        return "failed"
    return _fmt(value, spec) + (f" ({failed}/{len(rows)} failed)" if failed else "")


def _grid_table(doc: dict, scenario: str, column: str, spec: str) -> list[str]:
    rates = doc["rates"]
    lines = ["| Controller | map | " + " | ".join(f"{r:g} Hz" for r in rates) + " |",
             "|---|---|" + "---|" * len(rates)]
    for c in doc["controllers"]:
        best = {}
        for r in rates:  # the best map per controller and rate (median over seeds), in bold
            vals = [(_median(_select(doc["rows"], controller=c, discretization=d, rate_hz=r, scenario=scenario),
                             column)[0], d) for d in doc["discretizations"]]
            vals = [v for v in vals if v[0] is not None]
            best[r] = min(vals)[1] if vals else None
        for d in doc["discretizations"]:
            cells = []
            for r in rates:
                text = _cell(_select(doc["rows"], controller=c, discretization=d, rate_hz=r, scenario=scenario),
                             column, spec)
                cells.append(f"**{text}**" if best[r] == d and text not in ("", "failed") else text)
            label = CONTROLLER_LABELS.get(c, c) + (f" (N = {doc['horizon']})" if c == "rhc" else "")
            lines.append(f"| {label} | {d} | " + " | ".join(cells) + " |")
    return lines


def _map_table(doc: dict) -> list[str]:
    """Per map and rate: the prediction along the runs (each run's max drift: the median and
    the largest over the runs; RMS error of the RHC runs per scenario) and the undamped energy."""
    lines = ["| map | rate | max \\|h\\| predicted: median, largest | prediction RMS, nominal | prediction RMS, realistic | "
             "estimator RMS (q), nominal | undamped energy at the end | amplitude kept | energy oscillation |",
             "|---|---|---|---|---|---|---|---|---|"]
    for d in doc["discretizations"]:
        for r in doc["rates"]:
            runs = _select(doc["rows"], discretization=d, rate_hz=r)
            drifts = [x["constraint_drift"] for x in runs if x.get("constraint_drift") is not None]
            pred = {sc: _median(_select(runs, scenario=sc, controller="rhc"), "prediction_rms_m")[0]
                    for sc in ("nominal", "realistic")}
            est = _median(_select(runs, scenario="nominal", controller="rhc"), "estimator_rms")[0]
            e = _find(doc["energy"], discretization=d, rate_hz=r) or {}
            if e.get("error"):
                energy = amp = osc = "failed"
            elif e.get("diverged_at_s") is not None:
                energy, amp, osc = f"diverged at {e['diverged_at_s']:.3g} s", "-", "-"
            else:
                energy, amp, osc = (_fmt(e.get(k), ".3g") for k in ("energy_end", "amplitude_ratio",
                                                                      "energy_oscillation"))
            drift = f"{np.median(drifts):.2g}, {max(drifts):.2g}" if drifts else "-"
            lines.append(f"| {d} | {r:g} Hz | {drift} | "
                         f"{_fmt(pred['nominal'])} | {_fmt(pred['realistic'])} | {_fmt(est)} | "
                         f"{energy} | {amp} | {osc} |")
    return lines


def _all_rows_table(doc: dict) -> list[str]:
    board = any(x.get("instructions_per_step_median") is not None for x in doc["rows"])
    lines = ["| scenario | seed | controller | map | rate | RMS | max | normed cost | max \\|h\\| pred. | pred. RMS | "
             "est. RMS q | est. RMS x | iterations | solve us | " + ("instructions per step | " if board else "")
             + "failures |", "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|" + ("---|" if board else "")
             + "---|"]
    for x in doc["rows"]:
        fails = ", ".join([f"{k} {v}" for k, v in (x.get("failures") or {}).items() if v]
                          + ([f"retried {x['retries']}"] if x.get("retries") else [])) or "-"
        lines.append(f"| {x['scenario']} | {x['seed']} | {x['controller']} | {x['discretization']} | {x['rate_hz']:g} | "
                     f"{_fmt(x.get('rms_error_m'), '.4g')} | {_fmt(x.get('max_error_m'), '.4g')} | "
                     f"{_fmt(x.get('normed_cost'), '.4g')} | {_fmt(x.get('constraint_drift'), '.2g')} | "
                     f"{_fmt(x.get('prediction_rms_m'))} | {_fmt(x.get('estimator_rms'))} | "
                     f"{_fmt(x.get('estimator_state_rms'))} | {_fmt(x.get('iterations_median'), 'g')} | "
                     f"{_fmt(x.get('solve_us_median'), 'g')} | "
                     + (f"{_fmt(x.get('instructions_per_step_median'), ',')} | " if board else "") + f"{fails} |")
    return lines


def markdown(doc: dict, model) -> str:
    unit = model.units.get(model.outputs[0], "") or "output units"
    lines = [f"# Ablation: {model.name}, target {doc['target']}", "",
             f"Every map behind the same firmware, against the same continuous plant; {doc['duration_s']:g} s of "
             f"the built-in reference per run, RHC N = {doc['horizon']}. Tracked output "
             f"({', '.join(model.outputs)}) [{unit}]. Random scenarios: the median over plant seeds "
             f"{', '.join(map(str, doc['seeds']))} (the nominal plant runs once). Bold: the best map for that "
             f"controller and rate. "
             f"Study wall time {doc['wall_s']:g} s.", ""]
    for sc in doc["scenarios"]:
        lines += [f"## Tracking RMS [{unit}], {sc} plant", ""] + _grid_table(doc, sc, "rms_error_m", ".4g") + [""]
        lines += [f"## Normed cost, {sc} plant", ""] + _grid_table(doc, sc, "normed_cost", ".4g") + [""]
    lines += ["## What each map predicts, and its undamped energy", "",
              f"max |h| predicted: the constraint along every prediction (from each true state, the applied "
              f"commands, {doc['horizon']} steps), its max per run; the median and the largest over the runs of "
              f"the map at that rate (a run whose closed loop diverged gives the largest). Prediction RMS: the "
              f"predicted output's distance from the plant's over those windows (RHC runs) [{unit}]. Estimator "
              f"RMS: TELEMETRY's configurations minus the plant's (RHC, nominal). Undamped energy: the map "
              f"rolled out {doc['energy_duration_s']:g} s from a swing, damping 0, inputs held; the swing's "
              f"energy in the last 10 s (1: as released, 0: at rest), the amplitude kept (last 10 s over first "
              f"10 s) and the energy's range in the first 10 s.", ""] + _map_table(doc) + [""]
    lines += ["## All rows", "", "Solve us: the median compute time per tick (on the board, board time); instructions "
              "per step: the median per optimizing tick (the board's clock counts instructions).", ""] \
        + _all_rows_table(doc) + [""]
    failed = [x for x in doc["rows"] if x.get("error")]
    failed_energy = [e for e in doc["energy"] if e.get("error")]
    if failed or failed_energy:
        lines += ["## Failed runs", ""]
        lines += [f"- {x['scenario']} (seed {x['seed']}) {x['controller']} {x['discretization']} {x['rate_hz']:g} Hz: "
                  f"{x['error']}"
                  for x in failed]
        lines += [f"- energy {e['discretization']} {e['rate_hz']:g} Hz: {e['error']}" for e in failed_energy]
        lines.append("")
    return "\n".join(lines)


# --- plots -----------------------------------------------------------------------------------
def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _line(ax, rows, d, column, floor=None, label=True, ceiling=None):
    """``column`` against rate for map ``d`` (the median over the rows of a rate: the seeds)."""
    rates = sorted({x["rate_hz"] for x in rows if x["discretization"] == d})
    pts = [(r, _median(_select(rows, discretization=d, rate_hz=r), column)[0]) for r in rates]
    pts = [p for p in pts if p[1] is not None]
    if not pts:
        return
    color, style = MAP_STYLE.get(d, ("k", "o-"))
    xs, ys = zip(*pts)
    ys = [max(y, floor) for y in ys] if floor is not None else ys
    ys = [min(y, ceiling) for y in ys] if ceiling is not None else ys
    ax.plot(xs, ys, style, color=color, label=d if label else None, ms=5)


def plot_tracking(doc: dict, path: Path) -> None:
    """Tracking RMS against rate per map: a panel per controller (columns) and scenario (rows)."""
    plt = _plt()
    scs, ctrls = doc["scenarios"], doc["controllers"]
    fig, axes = plt.subplots(len(scs), len(ctrls), figsize=(4.6 * len(ctrls), 3.6 * len(scs)), squeeze=False)
    for i, sc in enumerate(scs):
        for j, c in enumerate(ctrls):
            ax = axes[i, j]
            rows = [x for x in doc["rows"] if x["scenario"] == sc and x["controller"] == c]
            for d in doc["discretizations"]:
                _line(ax, rows, d, "rms_error_m")
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xticks(doc["rates"], [f"{r:g}" for r in doc["rates"]])
            ax.minorticks_off()
            many = sc not in DETERMINISTIC and len(doc["seeds"]) > 1
            ax.set_title(f"{CONTROLLER_LABELS.get(c, c)}, {sc}" + (" (median of seeds)" if many else ""),
                         fontsize=10)
            ax.set_xlabel("rate [Hz]")
            ax.set_ylabel("tracking RMS")
            ax.grid(alpha=0.3, which="both")
            ax.legend(fontsize=8)
    fig.suptitle(f"{doc['model']}: tracking RMS against rate per discretization ({doc['target']})", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_drift(doc: dict, path: Path) -> None:
    """Per map against rate: the predicted constraint drift (per run its max, the median over
    the runs), the prediction error of the RHC runs (first scenario), the undamped energy at
    the end and the amplitude kept. Values are clipped to the panels' ranges: a diverged map's
    drift and error reach 1e90."""
    plt = _plt()
    fig, axes = plt.subplots(1, 4, figsize=(19, 4.0))
    drift_rows = [x for x in doc["rows"] if x.get("constraint_drift") is not None]
    pred_rows = [x for x in doc["rows"] if x["controller"] == "rhc" and x["scenario"] == doc["scenarios"][0]]
    for d in doc["discretizations"]:
        _line(axes[0], drift_rows, d, "constraint_drift", floor=1e-17, ceiling=1e3)
        _line(axes[1], pred_rows, d, "prediction_rms_m", ceiling=1e1)
        _line(axes[2], doc["energy"], d, "energy_end")
        _line(axes[3], doc["energy"], d, "amplitude_ratio", floor=1e-16)
        for e in doc["energy"]:
            if e["discretization"] == d and e.get("diverged_at_s") is not None:
                axes[2].annotate(f"{d} diverged", (e["rate_hz"], 0.5), color=MAP_STYLE.get(d, ("k",))[0],
                                 fontsize=7, rotation=90, ha="center", va="center")
    titles = ["max |h| along the predictions (median of runs; 1e-17 to 1e3)", f"prediction RMS (RHC, {doc['scenarios'][0]}; up to 10)",
              f"undamped energy after {doc['energy_duration_s']:g} s (1 = as released)",
              "undamped amplitude kept (last / first 10 s)"]
    for ax, title, log in zip(axes, titles, (True, True, False, True)):
        ax.set_xscale("log")
        if log:
            ax.set_yscale("log")
        ax.set_xticks(doc["rates"], [f"{r:g}" for r in doc["rates"]])
        ax.minorticks_off()
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("rate [Hz]")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    fig.suptitle(f"{doc['model']}: what each map predicts, and its energy without damping", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# --- the command -----------------------------------------------------------------------------
def add_arguments(p: argparse.ArgumentParser) -> None:
    from .settings import CONTROLLERS as ALL_CONTROLLERS

    p.add_argument("--model", default="crane", metavar="NAME|FILE.py",
                   help="the system: a shipped model or a model file (default crane)")
    p.add_argument("--out", default="out/ablation", metavar="DIR", help="output directory (default out/ablation)")
    # Grid options default to None: --smoke fills in the ones not given.
    p.add_argument("--discretizations", nargs="+", choices=DISCRETIZATIONS,
                   metavar="MAP", help=f"the maps to compare (default all: {' '.join(DISCRETIZATIONS)})")
    p.add_argument("--controllers", nargs="+", choices=list(ALL_CONTROLLERS),
                   metavar="C", help=f"controllers (default {' '.join(CONTROLLERS)}; rhc with N = --horizon)")
    p.add_argument("--rates", nargs="+", type=positive_float, metavar="HZ",
                   help=f"control rates (default {' '.join(f'{r:g}' for r in RATES)})")
    p.add_argument("--scenarios", nargs="+", choices=SCENARIOS,
                   help="plant scenarios (default nominal realistic)")
    p.add_argument("--duration", type=positive_float, metavar="S",
                   help=f"run length (default {DURATION_S:g} s)")
    p.add_argument("--seeds", nargs="+", type=int, default=list(SEEDS), metavar="K",
                   help="plant seeds of the random (realistic) scenario; tables give the median (default 0)")
    p.add_argument("--horizon", type=int, default=HORIZON, metavar="N", help=f"RHC window (default {HORIZON})")
    p.add_argument("--energy-duration", type=positive_float, metavar="S",
                   help=f"length of the undamped energy rollout per map and rate (default {ENERGY_DURATION_S:g} s)")
    p.add_argument("--jobs", type=int, default=2, help="parallel runs (default 2)")
    p.add_argument("--target", choices=("host", "qemu"), default="host",
                   help="host (the firmware on a pty) or qemu (the emulated board; every map's board firmware is "
                        "built into build-board-<model>[-<map>]/)")
    p.add_argument("--smoke", action="store_true",
                   help="a small grid (vi and rk4, RHC, 2 and 10 Hz, nominal, 4 s, energy over 60 s) for the grid "
                        "options not given")
    p.add_argument("--retry-transient", action="store_true",
                   help="run again only the rows of --out's ablation.json that failed for the machine (the "
                        "watchdog tripped because the host stalled, a firmware rebuild failed), then rewrite the "
                        "report")
    p.add_argument("--report-only", action="store_true",
                   help="run nothing: write ablation.md and the plots again from --out's ablation.json")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def cmd_ablation(args) -> int:
    if args.retry_transient:
        if not (Path(args.out) / "ablation.json").is_file():
            raise ValueError(f"--retry-transient: {args.out}/ablation.json does not exist")
        doc = retry_transient(Path(args.out), args.jobs, not args.no_progress)
        failed = sum(1 for r in doc["rows"] if r.get("error"))
        print(f"ran again; {failed} of {len(doc['rows'])} rows failed: {args.out}/ablation.md")
        return 0
    if args.report_only:
        path = Path(args.out) / "ablation.json"
        if not path.is_file():
            raise ValueError(f"--report-only: {path} does not exist")
        write_report(Path(args.out), json.loads(path.read_text()))
        print(f"wrote {args.out}/ablation.md, ablation.png, ablation_drift.png from {path}")
        return 0
    given = {"discretizations": args.discretizations, "controllers": args.controllers, "rates": args.rates,
             "scenarios": args.scenarios, "duration_s": args.duration, "energy_duration_s": args.energy_duration}
    base = SMOKE if args.smoke else {"discretizations": DISCRETIZATIONS, "controllers": CONTROLLERS, "rates": RATES,
                                     "scenarios": SCENARIOS, "duration_s": DURATION_S,
                                     "energy_duration_s": ENERGY_DURATION_S}
    grid = {k: base[k] if v is None else v for k, v in given.items()}
    doc = ablation(Path(args.out), args.model, args.target, horizon=args.horizon, seeds=args.seeds, jobs=args.jobs,
                   progress=not args.no_progress, **grid)
    failed = sum(1 for r in doc["rows"] if r.get("error"))
    print(f"{len(doc['rows'])} runs ({failed} failed) in {doc['wall_s']:g} s: {args.out}/ablation.md, "
          f"ablation.json, ablation.png, ablation_drift.png")
    return 0


__all__ = ["CONTROLLERS", "RATES", "ROW_KEYS", "SMOKE", "ablation", "add_arguments", "cmd_ablation", "markdown",
           "run_row"]
