"""One run of the crane's own loop end to end (``virhc run`` without ``--config``)."""
from __future__ import annotations

import dataclasses

from pathlib import Path


from .link import FaultInjection
from .report import write_results
from .runner import run_closed_loop
from .settings import RunSettings, load_reference_csv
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
        from virhc.models import CRANE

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
    res["summary"]["config"] = crane_run_config(settings, target_spec, faults)
    paths = write_results(res, out) if out is not None else None
    return res, paths


def crane_run_config(settings: RunSettings, target: str, faults: FaultInjection | None) -> dict:
    """The crane loop's run with every setting resolved (JSON-able): ``virhc run --config
    DIR/summary.json`` repeats it (:func:`run_crane_config`)."""
    config: dict = {"loop": "crane", "target": target}
    for f in dataclasses.fields(settings):
        value = getattr(settings, f.name)
        config[f.name] = list(value) if isinstance(value, tuple) else value
    if faults is not None:
        config["faults"] = {"corrupt_prob": faults.corrupt_prob, "drop_prob": faults.drop_prob,
                            "setup_corrupt_prob": faults.setup_corrupt_prob,
                            "setup_drop_prob": faults.setup_drop_prob, "seed": faults.seed}
    return config


def run_crane_config(config: dict, out: Path | None, progress: bool = True):
    """Run a configuration :func:`crane_run_config` wrote (flags may have been merged over it)."""
    fields = {f.name for f in dataclasses.fields(RunSettings)}
    unknown = sorted(set(config) - fields - {"loop", "target", "faults", "model", "discretization"})
    if unknown:
        raise ValueError(f"the crane loop's run has no setting {unknown[0]!r} (= {config[unknown[0]]!r})")
    if config.get("model", "crane") != "crane" or config.get("discretization", "vi") != "vi":
        raise ValueError("the crane loop runs the crane's VI firmware: model and discretization cannot change")
    settings = RunSettings(**{k: tuple(v) if isinstance(v, list) else v for k, v in config.items() if k in fields})
    settings.validate()
    f = config.get("faults") or {}
    return run_one(settings, config.get("target", "host"), out, progress=progress,
                   corrupt_prob=f.get("corrupt_prob", 0.0), drop_prob=f.get("drop_prob", 0.0),
                   setup_corrupt_prob=f.get("setup_corrupt_prob", 0.0), setup_drop_prob=f.get("setup_drop_prob", 0.0),
                   seed_faults=f.get("seed", 1))
