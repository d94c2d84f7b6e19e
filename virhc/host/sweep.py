"""``python -m virhc sweep SWEEP.toml --out DIR``: many runs of one base configuration on Dask.

A sweep file holds a base run configuration (``[base]``, a run file's keys: virhc.host.run_config)
and the settings to vary, by their run file key (a table's entry as ``plant_params.m``)::

    [base]
    model = "crane"
    scenario = "realistic"

    [grid]                                    # every combination
    controller = ["rhc", "lqr"]
    plant_params.m = { scale = [0.7, 1.0, 1.3] }   # times the base's value (here the model's)
    seed = { range = [0, 20] }                # 0, 1, ..., 19

    [monte_carlo]                             # and/or: draws per grid combination
    draws = 50
    seed = 1                                  # the draws' generator: the file expands to the same runs
    seed_per_draw = true                      # draw i runs with plant noise seed base seed + i
    vary.plant_params.c = { uniform = [0.03, 0.07] }
    vary.tolerance = { normal = [1e-6, 2e-7], within = [1e-7, 1e-5] }   # redrawn until within

Each run is checked as a run file before anything starts, gets a stable key (the hash of its
full resolved configuration, virhc.host.run_config.describe_run) and runs as one task on
``dask.distributed``: a LocalCluster of one single-threaded worker process per core by default,
or the scheduler at ``--scheduler``. The firmware is built once here, before any task starts,
and copied into DIR/firmware/ so the workers all run that binary (no worker builds, and a
rebuild of the checkout meanwhile changes nothing). Each finished run's row is saved at once
as DIR/runs/<key>.json (with its full configuration, so ``python -m virhc run --config`` repeats
it); a sweep started again skips the runs saved, so an interrupted one loses at most the runs in
flight. At the end: DIR/sweep.parquet and DIR/sweep.csv (a row per run: its swept settings,
its figures, the error text of a failed run), DIR/sweep.md (mean RMS per controller against
each swept setting) and DIR/sweep.png (the same, plotted).
"""
from __future__ import annotations

import argparse
import filecmp
import hashlib
import itertools
import json
import math
import os
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from virhc.models import is_model_path

from . import run_config

# Row columns that say which run it is (beside the swept settings), and its figures.
IDENTITY = ("key", "model", "controller", "scenario", "seed")
FAULT_COLUMNS = ("vi_failures", "solver_failures", "rejected_measurements", "missing_measurements",
                 "watchdog_trips", "deadline_misses", "nonfinite_faults", "estimator_resets", "stop_reason")
STATUSES = ("none", "converged", "budget", "fallback", "failed")


class SweepError(ValueError):
    """A sweep file that cannot be expanded: the message names the key and the value."""


# --- the sweep file -----------------------------------------------------------------------
def _flatten(table: Mapping, is_leaf: Callable[[Any], bool], prefix: str = "") -> dict[str, Any]:
    """``{"plant_params": {"m": [...]}}`` -> ``{"plant_params.m": [...]}`` down to the leaves."""
    out: dict[str, Any] = {}
    for key, value in table.items():
        path = f"{prefix}{key}"
        if isinstance(value, Mapping) and not is_leaf(value):
            out.update(_flatten(value, is_leaf, path + "."))
        else:
            out[path] = value
    return out


def _get(config: Mapping, path: str) -> Any:
    head, _, rest = path.partition(".")
    return config.get(head) if not rest else (config.get(head) or {}).get(rest)


def _set(config: dict, path: str, value: Any) -> None:
    head, _, rest = path.partition(".")
    if rest:
        table = config.get(head) or {}
        if not isinstance(table, Mapping):
            raise SweepError(f"{path}: the base gives {head} as {table!r}; give it as a table by name to vary {rest}")
        config[head] = {**table, rest: value}
    else:
        config[head] = value


_GRID_FORMS = ("range", "scale", "linspace")
_DRAW_FORMS = ("uniform", "normal")


def _base_value(base: Mapping, path: str) -> float:
    """A setting's value in the resolved base run (the model's default when the base leaves it out)."""
    resolved = run_config.describe_run(**_request_kwargs(run_config.request_from_config(base, "base")))
    value = _get(resolved, path)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SweepError(f"grid.{path}: scale needs a number in the base run, it is {value!r}")
    return float(value)


def _grid_values(base: Mapping, path: str, spec: Any) -> tuple[list, list | None]:
    """The values of one grid setting, and the scale factors when given as ``scale``."""
    where = f"grid.{path}"
    if isinstance(spec, list):
        if not spec:
            raise SweepError(f"{where} = []: give at least one value")
        return spec, None
    if not isinstance(spec, Mapping) or len(spec) != 1 or next(iter(spec)) not in _GRID_FORMS:
        raise SweepError(f"{where} = {spec!r}: expected a list of values or one of "
                         f"{{ range = [start, stop] }}, {{ scale = [factors] }}, {{ linspace = [lo, hi, n] }}")
    form, args = next(iter(spec.items()))
    if form == "range":
        if not (isinstance(args, list) and len(args) in (2, 3) and all(type(a) is int for a in args)):
            raise SweepError(f"{where}.range = {args!r}: expected [start, stop] or [start, stop, step] integers")
        values = list(range(*args))
        if not values:
            raise SweepError(f"{where}.range = {args!r}: no values")
        return values, None
    if form == "linspace":
        if not (isinstance(args, list) and len(args) == 3 and type(args[2]) is int and args[2] >= 1):
            raise SweepError(f"{where}.linspace = {args!r}: expected [lo, hi, n] with an integer n >= 1")
        return [float(v) for v in np.linspace(float(args[0]), float(args[1]), args[2])], None
    if not (isinstance(args, list) and args and all(isinstance(a, (int, float)) and not isinstance(a, bool)
                                                    for a in args)):
        raise SweepError(f"{where}.scale = {args!r}: expected a list of factors")
    value = _base_value(base, path)
    return [value * float(a) for a in args], [float(a) for a in args]


@dataclass
class _Draw:
    path: str
    form: str
    args: list
    within: tuple[float, float] | None

    def sample(self, rng: np.random.Generator) -> float:
        lo, hi = self.within if self.within else (-math.inf, math.inf)
        for _ in range(10_000):  # rejection: a normal bounded by `within`
            v = rng.uniform(*self.args) if self.form == "uniform" else rng.normal(*self.args)
            if lo <= v <= hi:
                return float(v)
        raise SweepError(f"monte_carlo.vary.{self.path}: no draw within {list(self.within)} in 10000 tries")


def _draw(path: str, spec: Any) -> _Draw:
    where = f"monte_carlo.vary.{path}"
    forms = [k for k in spec if k in _DRAW_FORMS] if isinstance(spec, Mapping) else []
    extra = [k for k in spec if k not in _DRAW_FORMS + ("within",)] if isinstance(spec, Mapping) else []
    if len(forms) != 1 or extra:
        raise SweepError(f"{where} = {spec!r}: expected {{ uniform = [lo, hi] }} or "
                         f"{{ normal = [mean, std], within = [lo, hi] }}")
    args = spec[forms[0]]
    if not (isinstance(args, list) and len(args) == 2 and all(isinstance(a, (int, float)) for a in args)) \
            or (forms[0] == "uniform" and not args[0] < args[1]) or (forms[0] == "normal" and not args[1] > 0):
        raise SweepError(f"{where}.{forms[0]} = {args!r}: expected [lo, hi] with lo < hi" if forms[0] == "uniform"
                         else f"{where}.normal = {args!r}: expected [mean, std] with std > 0")
    within = spec.get("within")
    if within is not None and not (isinstance(within, list) and len(within) == 2 and within[0] < within[1]):
        raise SweepError(f"{where}.within = {within!r}: expected [lo, hi] with lo < hi")
    return _Draw(path, forms[0], [float(a) for a in args], tuple(within) if within else None)


@dataclass
class PlannedRun:
    """One run of a sweep: its key, its full configuration, and the row columns it is known by."""

    key: str
    config: dict  # resolved: run_config.describe_run's
    columns: dict  # the swept settings (and the draw, the scale factors) of this run


@dataclass
class Sweep:
    name: str
    runs: list[PlannedRun]
    swept: list[str]  # the settings that vary, in the file's order
    keep_runs: bool = False  # every run's folder (summary.json, trace.csv, tracking.png) in runs/<key>/


def _request_kwargs(request: run_config.RunRequest) -> dict:
    return {"spec": request.spec, "target": request.target, "scenario": request.scenario,
            "settings": request.settings, "faults": request.faults, "mouse": request.mouse}


def run_key(config: Mapping) -> str:
    """A run's stable key: the hash of its full configuration (keys sorted, floats exact)."""
    return hashlib.sha256(json.dumps(config, sort_keys=True).encode()).hexdigest()[:16]


def expand(data: Mapping, where: str = "sweep") -> Sweep:
    """The runs of a sweep file's table (see the module docstring), each checked as a run file."""
    unknown = [k for k in data if k not in ("name", "base", "cases", "grid", "monte_carlo", "keep_runs")]
    if unknown:
        raise SweepError(f"{where}: unknown key {unknown[0]!r}; a sweep file has name, base, cases, grid, "
                         f"monte_carlo, keep_runs")
    keep_runs = data.get("keep_runs", False)
    if not isinstance(keep_runs, bool):
        raise SweepError(f"{where}: keep_runs = {keep_runs!r}: expected true or false")
    cases = data.get("cases", [{}])
    if not (isinstance(cases, list) and cases and all(isinstance(c, Mapping) for c in cases)):
        raise SweepError(f"{where}: cases = {cases!r}: expected a non-empty list of tables ([[cases]])")
    base = dict(data.get("base", {}))
    grid = _flatten(data.get("grid", {}), lambda v: any(k in v for k in _GRID_FORMS))
    grid_values = {path: _grid_values(base, path, spec) for path, spec in grid.items()}
    mc = dict(data.get("monte_carlo", {}))
    unknown = [k for k in mc if k not in ("draws", "seed", "seed_per_draw", "vary")]
    if unknown:
        raise SweepError(f"{where}: unknown key monte_carlo.{unknown[0]}; it has draws, seed, seed_per_draw, vary")
    draws_n = mc.get("draws", 0 if not mc else None)
    if mc and (type(draws_n) is not int or draws_n < 1):
        raise SweepError(f"monte_carlo.draws = {draws_n!r}: expected an integer >= 1")
    draws = [_draw(p, s) for p, s in _flatten(mc.get("vary", {}), lambda v: any(k in v for k in _DRAW_FORMS)).items()]
    seed_per_draw = mc.get("seed_per_draw", True)
    if not isinstance(seed_per_draw, bool):
        raise SweepError(f"monte_carlo.seed_per_draw = {seed_per_draw!r}: expected true or false")
    varies_seed = bool(mc) and seed_per_draw and "seed" not in grid and all(d.path != "seed" for d in draws)
    for key, value in (("monte_carlo.seed", mc.get("seed", 0)),
                       ("base.seed", base.get("seed", run_config.DEFAULTS["seed"]))):
        if type(value) is not int or value < 0:
            raise SweepError(f"{key} = {value!r}: expected an integer >= 0")
    rng = np.random.default_rng(mc.get("seed", 0))
    samples = [{d.path: d.sample(rng) for d in draws} for _ in range(draws_n or 0)] or [None]
    base_seed = base.get("seed", run_config.DEFAULTS["seed"])
    case_keys = list(dict.fromkeys(k for c in cases for k in _flatten(c, lambda v: False)))
    runs, seen = [], set()
    for case, combo in itertools.product(cases, itertools.product(*(range(len(v)) for v, _ in grid_values.values()))):
        for i, sample in enumerate(samples):
            config, columns = dict(base), {}
            for path, value in _flatten(case, lambda v: False).items():
                _set(config, path, value)
                columns[path] = value
            for (path, (values, scales)), j in zip(grid_values.items(), combo):
                _set(config, path, values[j])
                columns[path] = values[j]
                if scales is not None:
                    columns[f"{path} scale"] = scales[j]
            if sample is not None:
                columns["draw"] = i
                for path, value in sample.items():
                    _set(config, path, value)
                    columns[path] = value
                if varies_seed:
                    _set(config, "seed", base_seed + i)
            label = ", ".join(f"{k}={v}" for k, v in columns.items()) or "base"
            try:
                request = run_config.request_from_config(config, f"{where} run ({label})")
            except run_config.ConfigError as err:
                raise SweepError(str(err)) from None
            resolved = run_config.describe_run(**_request_kwargs(request))
            key = run_key(resolved)
            if key in seen:
                continue  # the same run twice (e.g. a grid value equal to another's): run it once
            seen.add(key)
            runs.append(PlannedRun(key, resolved, columns))
    swept = case_keys + list(grid) + [d.path for d in draws] + (["seed"] if varies_seed else [])
    name = data.get("name", "sweep")
    return Sweep(str(name), runs, swept, keep_runs)


def load_sweep(path: str | Path) -> Sweep:
    path = Path(path)
    if not path.is_file():
        raise SweepError(f"sweep file {path} does not exist")
    try:
        data = run_config._toml_loads(path.read_text())
    except ValueError as err:
        raise SweepError(f"{path}: not valid TOML: {err}") from None
    # Model files and reference files relative to the sweep file, as in a run file.
    base = data.get("base", {})
    for key in ("model", "reference_file"):
        value = base.get(key)
        if isinstance(value, str) and (key == "reference_file" or is_model_path(value)) \
                and not Path(value).is_absolute():
            base[key] = str((path.parent / value).resolve())
    data.setdefault("name", path.stem)
    return expand(data, str(path))


# --- one run, on a worker -----------------------------------------------------------------
def _open_prepared(model, request: run_config.RunRequest, firmware: str | None):
    """The run's target, started from the firmware prepared before the sweep (no build here)."""
    from .model_loop import start_model_firmware
    from .model_run import open_model_target

    disc = request.settings.discretization
    if firmware is None:  # a serial URL or device: nothing to build
        return open_model_target(model, request.spec, request.target, request.faults, disc)
    if request.target == "host":
        return start_model_firmware(model, firmware, faults=request.faults, discretization=disc)
    from .link import Link, ProcessWatch
    from .model_loop import hello, model_codec
    from .qemu import QemuBoard
    from .targets import Target

    board = QemuBoard(Path(firmware))  # as virhc.host.model_run.open_model_target, with the prepared ELF
    try:
        board.start()
        link = Link(board.open_serial(timeout=0.05), request.faults, ProcessWatch("QEMU", board.process),
                    codec=model_codec(model))
        return Target("qemu", link, hello(link, model, 30.0, disc), board=board)
    except BaseException:
        board.stop()
        raise


def execute(config: dict, firmware: str | None, run_dir: str | None = None) -> dict:
    """Run one configuration (a task on a worker); the run's summary figures, or its error.
    ``run_dir``: also write the run's folder there (virhc.load_run reads it)."""
    from virhc.models import get_model

    from .model_loop import run_model_loop
    from .model_run import plant_config, run_summary, write_run

    t0 = time.monotonic()
    try:
        request = run_config.request_from_config(config)
        model = get_model(request.spec)
        request.settings.plant = plant_config(model, request.scenario)
        tgt = _open_prepared(model, request, firmware)
        try:
            res = run_model_loop(model, tgt.link, request.settings, info=tgt.info, target_name=tgt.name)
        finally:
            tgt.close()
        info = run_summary(model, request.spec, request.target, request.scenario, request.settings, res,
                           request.faults, request.mouse)
        if run_dir is not None:
            write_run(Path(run_dir), model, res, info)
        return {**info, "wall_s": time.monotonic() - t0}
    except Exception as err:  # noqa: BLE001 - a failed run is a row with its reason, not the end of the sweep
        return {"error": f"{type(err).__name__}: {err}", "wall_s": time.monotonic() - t0}


def row_of(run: PlannedRun, outcome: Mapping) -> dict:
    """The table row of a run: who it is, its swept settings, its figures (None where it failed)."""
    c = run.config
    row: dict[str, Any] = {"key": run.key, "model": Path(c["model"]).stem if "/" in c["model"] else c["model"],
                           "controller": c["controller"], "scenario": c["scenario"], "seed": c["seed"]}
    row.update({k: v for k, v in run.columns.items() if k not in row})
    ok = "error" not in outcome
    row.update({"rms_error": outcome.get("rms_error"), "max_error": outcome.get("max_error"),
                "iterations_median": outcome.get("iterations_median"),
                "iterations_max": outcome.get("iterations_max"),
                "normed_cost": outcome.get("normed_cost"),
                "solve_us_median": outcome.get("compute_us_median"), "solve_us_max": outcome.get("compute_us_max"),
                "solve_us_mean": outcome.get("compute_us_mean"), "solve_us_std": outcome.get("compute_us_std"),
                "lost_ticks": outcome.get("lost_ticks"), "late_commands": outcome.get("late_commands"),
                "deadline_misses_firmware": outcome.get("deadline_misses_firmware")})
    row.update({f"status_{s}": outcome["solver_status"][s] if ok else None for s in STATUSES})
    row.update({f"fault_{f}": outcome["faults"][f] if ok else None for f in FAULT_COLUMNS})
    row["wall_s"] = round(float(outcome.get("wall_s", math.nan)), 3)
    row["error"] = outcome.get("error")
    return row


# --- the sweep ----------------------------------------------------------------------------
def prepare_firmware(sweep: Sweep, out: Path) -> dict[tuple, str | None]:
    """Build each firmware the runs need once, here, and copy it to out/firmware/: the workers
    start those copies and never build (two building one tree at once would race)."""
    from virhc.models import get_model

    from .model_run import ensure_board_firmware, ensure_host_firmware

    prepared: dict[tuple, str | None] = {}
    for run in sweep.runs:
        c = run.config
        what = (c["model"], c["discretization"], c["target"])
        if what in prepared:
            continue
        if c["target"] not in ("host", "qemu"):
            prepared[what] = None
            continue
        model = get_model(c["model"])
        built = (ensure_host_firmware if c["target"] == "host" else ensure_board_firmware)(
            model, c["model"], c["discretization"])
        copy = out / "firmware" / f"{model.name}-{c['discretization']}-{c['target']}{built.suffix}"
        copy.parent.mkdir(parents=True, exist_ok=True)
        if not (copy.is_file() and filecmp.cmp(built, copy, shallow=False)):
            # by a rename: a run still in flight (a cancelled one) may be executing the old copy
            tmp = copy.with_name(copy.name + ".tmp")
            shutil.copy2(built, tmp)
            os.replace(tmp, copy)
        prepared[what] = str(copy)
    return prepared


def _write_json(path: Path, data: Any) -> None:
    """Whole or not at all: an interruption leaves no half-written row."""
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(data, indent=1) + "\n")
    os.replace(tmp, path)


def _saved_row(path: Path, retry_failed: bool) -> dict | None:
    try:
        row = json.loads(path.read_text())["row"]
    except (OSError, ValueError, KeyError):
        return None  # missing or unreadable: run it (again)
    return None if retry_failed and row.get("error") else row


@dataclass
class SweepResult:
    rows: list[dict]
    executed: int  # runs that ran this time
    skipped: int  # runs whose saved row was used
    wall_s: float
    paths: list[Path] = field(default_factory=list)
    stopped: bool = False  # stop_after ended it early


def open_client(scheduler: str | None = None, workers: int | None = None):
    """A dask.distributed Client: of the scheduler at ``scheduler``, or of a LocalCluster with
    ``workers`` (default: one per core) single-threaded worker processes; a run is CPU-bound in
    its firmware and plant, so more threads per worker would only share a core."""
    import logging

    from dask.distributed import Client, LocalCluster

    if scheduler:
        return Client(scheduler)
    cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                           dashboard_address=None, silence_logs=logging.ERROR)
    return Client(cluster)


def run_sweep(sweep: Sweep, out: Path, client=None, scheduler: str | None = None, workers: int | None = None,
              progress: bool = True, retry_failed: bool = False, stop_after: int | None = None) -> SweepResult:
    """Run every run of ``sweep`` not saved in out/runs/ yet (``retry_failed``: failed ones too),
    then write the table and the plots of all of them. ``client``: an open dask Client (else one
    is opened, see :func:`open_client`). ``stop_after``: stop once this many runs are saved (as an
    interruption would; the tests use it)."""
    from dask.distributed import as_completed

    t0 = time.monotonic()
    runs_dir = out / "runs"
    runs_dir.mkdir(parents=True, exist_ok=True)
    rows = {r.key: _saved_row(runs_dir / f"{r.key}.json", retry_failed) for r in sweep.runs}
    todo = [r for r in sweep.runs if rows[r.key] is None]
    executed, stopped = 0, False
    if todo:
        firmware = prepare_firmware(sweep, out)
        own = client is None
        client = open_client(scheduler, workers) if own else client
        try:
            futures = {client.submit(execute, r.config, firmware[(r.config["model"], r.config["discretization"],
                                                                   r.config["target"])],
                                     str(runs_dir / r.key) if sweep.keep_runs else None, pure=False): r
                       for r in todo}
            done = as_completed(futures)
            if progress:
                from tqdm import tqdm

                done = tqdm(done, total=len(futures), unit="run", desc=sweep.name)
            for future in done:
                run = futures[future]
                row = row_of(run, future.result())
                _write_json(runs_dir / f"{run.key}.json", {"key": run.key, "row": row, "config": run.config})
                rows[run.key] = row
                executed += 1
                if stop_after is not None and executed >= stop_after:
                    stopped = True
                    break
            if stopped:
                client.cancel(list(futures))
        finally:
            if own:
                cluster = client.cluster
                client.close()
                if cluster is not None:
                    cluster.close()
    table = [rows[r.key] for r in sweep.runs if rows[r.key] is not None]
    paths = [] if stopped else write_outputs(sweep, table, out)
    return SweepResult(table, executed, len(sweep.runs) - len(todo), time.monotonic() - t0, paths, stopped)


# --- outputs ------------------------------------------------------------------------------
def _numeric_swept(sweep: Sweep, frame) -> list[str]:
    """Swept settings to plot against: numbers, not the controller or the noise seed (seeds are
    averaged over); a scaled setting by its factor."""
    out = []
    for path in sweep.swept:
        if path in ("controller", "seed") or path not in frame:
            continue
        col = f"{path} scale" if f"{path} scale" in frame else path
        if frame[col].map(lambda v: isinstance(v, (int, float)) and not isinstance(v, bool)).all():
            out.append(col)
    return out


def summary_markdown(sweep: Sweep, frame) -> str:
    """Mean (std) RMS per controller at each value of each swept setting, and the failures."""
    ok = frame[frame["error"].isna()]
    lines = [f"# {sweep.name}: {len(frame)} runs, {int(frame['error'].notna().sum())} failed", ""]
    controllers = list(dict.fromkeys(frame["controller"]))
    for col in _numeric_swept(sweep, frame) or [None]:
        lines += [f"RMS tracking error (mean, std over the other settings and seeds) against {col or 'nothing'}",
                  "", f"| {col or ''} | " + " | ".join(controllers) + " |", "|---|" + "---|" * len(controllers)]
        groups = sorted(frame[col].unique()) if col else [None]
        for value in groups:
            cells = []
            for c in controllers:
                sel = ok[(ok["controller"] == c) & ((ok[col] == value) if col else True)]["rms_error"]
                cells.append(f"{sel.mean():.4g} ({sel.std(ddof=0):.2g}), n={len(sel)}" if len(sel) else "failed")
            lines.append(f"| {'' if value is None else f'{value:g}'} | " + " | ".join(cells) + " |")
        lines.append("")
    failed = frame[frame["error"].notna()]
    if len(failed):
        lines += ["Failed runs:", ""] + [f"- {r['key']} ({r['controller']}): {r['error']}" for _, r in
                                         failed.iterrows()]
    return "\n".join(lines) + "\n"


def _output_unit(frame) -> str:
    """The tracked output's unit when every run's model gives one and the same (else generic)."""
    from virhc.models import get_model

    units = set()
    for spec in frame["model"].unique():
        try:
            model = get_model(spec)
        except KeyError:  # a model file's row names its stem only
            return "output units"
        units |= {model.units.get(n, "") for n in model.outputs}
    return units.pop() if len(units) == 1 and "" not in units else "output units"


def plot_sweep(sweep: Sweep, frame, path: Path) -> None:
    """RMS against each swept setting, one line per controller (mean, band of one std; with many
    distinct values, as for Monte Carlo draws, each run as a point)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cols = _numeric_swept(sweep, frame) or [None]
    fig, axes = plt.subplots(1, len(cols), figsize=(6 * len(cols), 4), squeeze=False)
    ok = frame[frame["error"].isna()]
    for ax, col in zip(axes[0], cols):
        for controller in dict.fromkeys(frame["controller"]):
            sel = ok[ok["controller"] == controller]
            failed = int(((frame["controller"] == controller) & frame["error"].notna()).sum())
            label = controller + (f" ({failed} failed)" if failed else "")
            if col is None:
                ax.bar(label, sel["rms_error"].mean(), yerr=sel["rms_error"].std(ddof=0))
                continue
            if sel[col].nunique() > 12:
                ax.plot(sel[col], sel["rms_error"], ".", alpha=0.6, label=label)
                continue
            g = sel.groupby(col)["rms_error"]
            mean, std = g.mean(), g.std(ddof=0).fillna(0.0)
            line, = ax.plot(mean.index, mean.values, "o-", label=label)
            ax.fill_between(mean.index, mean - std, mean + std, color=line.get_color(), alpha=0.2)
        ax.set_xlabel(f"{col[:-len(' scale')]} / its base value" if col and col.endswith(" scale")
                      else col or "controller")
        ax.set_ylabel(f"RMS tracking error [{_output_unit(frame)}]")
        ax.grid(alpha=0.3)
        if col is not None:
            ax.legend(fontsize=8)
    fig.suptitle(f"{sweep.name}: {len(frame)} runs\nper controller the mean, shaded one std, over the other "
                 f"settings and seeds", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_outputs(sweep: Sweep, rows: list[dict], out: Path) -> list[Path]:
    import pandas as pd

    frame = pd.DataFrame(rows)
    paths = [out / "sweep.parquet", out / "sweep.csv", out / "sweep.md", out / "sweep.png"]
    frame.to_parquet(paths[0], index=False)
    frame.to_csv(paths[1], index=False)
    paths[2].write_text(summary_markdown(sweep, frame))
    plot_sweep(sweep, frame, paths[3])
    return paths


# --- the command line -----------------------------------------------------------------------
def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", metavar="SWEEP.toml", help="the sweep file: [base] run settings, [grid] and/or "
                                                      "[monte_carlo] (see docs/sweeps.md)")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder; runs saved in DIR/runs/ are "
                                                                 "skipped when the sweep is started again")
    p.add_argument("--scheduler", metavar="ADDRESS", help="a dask scheduler (tcp://host:8786) instead of a "
                                                          "LocalCluster; its workers must see this checkout at "
                                                          "the same path")
    p.add_argument("--workers", type=int, metavar="N", help="LocalCluster worker processes (default: one per core)")
    p.add_argument("--retry-failed", action="store_true", help="run the saved failed runs again too")
    p.add_argument("--dry-run", action="store_true", help="list the runs (and which are saved), run nothing")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def cmd_sweep(args) -> int:
    import importlib.util

    missing = [m for m in ("distributed", "pandas", "pyarrow") if importlib.util.find_spec(m) is None]
    if missing:
        raise RuntimeError(f"sweeps need dask[distributed], pandas and pyarrow ({', '.join(missing)} missing): "
                           f"pip install 'virhc[sweep]'")
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers {args.workers}: must be >= 1")
    sweep = load_sweep(args.file)
    out = Path(args.out)
    if args.dry_run:
        for run in sweep.runs:
            saved = (out / "runs" / f"{run.key}.json").is_file()
            print(run.key, "saved" if saved else "to run", json.dumps(run.columns))
        return 0
    res = run_sweep(sweep, out, scheduler=args.scheduler, workers=args.workers, progress=not args.no_progress,
                    retry_failed=args.retry_failed)
    failed = sum(1 for r in res.rows if r["error"])
    print(f"{sweep.name}: {len(res.rows)} runs ({res.executed} run now, {res.skipped} saved before, "
          f"{failed} failed) in {res.wall_s:.1f} s")
    print(f"  wrote        {'  '.join(str(p) for p in res.paths)}")
    return 0


__all__ = ["PlannedRun", "Sweep", "SweepError", "SweepResult", "add_arguments", "cmd_sweep", "execute", "expand",
           "load_sweep", "open_client", "prepare_firmware", "row_of", "run_key", "run_sweep", "write_outputs"]
