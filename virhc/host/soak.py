"""Soak test: a long RHC run (lockstep, so faster than real time) with a streamed reference,
watching the memory of the firmware and of the host.

    python -m virhc soak --ticks 100000 --out out/soak

One reference point per tick is streamed the whole time, so the firmware's reference ring
(1024 points) is reused again and again. Every ``--sample-every`` ticks the resident set
size (VmRSS in /proc/PID/status) of crane_fw and of this process is recorded. Writes
``soak.json`` (RSS first / last / max and growth after warm-up, deadline misses, FAULTS
counters, ticks per second) and ``soak.png`` (RSS against tick), plus the run's own files in
``DIR/run``.
"""
from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from . import protocol as proto
from .settings import RunSettings

# FAULTS fields that are no faults: frames_ok counts good frames, the stack figures are sizes
# (0 on the host build), input_gap_max_us is a duration; stop_reason is checked on its own
# (STOP, the host's, is the expected one); clamped_commands is the last line doing its job
# (without the optimizer's input bounds, off by default, RHC's plan may reach past a limit).
NOT_FAULTS = frozenset({"frames_ok", "stack_high_water_bytes", "stack_size_bytes", "input_gap_max_us",
                        "stop_reason", "clamped_commands"})


def unexpected_faults(faults: dict) -> dict:
    """The FAULTS fields a healthy run leaves at zero that are not, and a stop that was not the host's."""
    out = {k: v for k, v in faults.items() if v and k not in NOT_FAULTS}
    if faults.get("stop_reason", proto.StopReason.STOP) != proto.StopReason.STOP:
        out["stop_reason"] = faults["stop_reason"]
    return out


def rss_kb(pid: int | str = "self") -> int | None:
    """Resident set size of ``pid`` in KiB (None when the process is gone)."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except OSError:
        return None
    return None


def soak_reference(ticks: int, rate_hz: float, path: Path) -> Path:
    """One payload point per tick (and a horizon's worth beyond the end): slow sweeps in x and y."""
    n = ticks + 64
    t = np.arange(n) / rate_hz
    xm = 0.35 * np.sin(2 * np.pi * t / 20.0)
    ym = -0.08 * (1 - np.cos(2 * np.pi * t / 13.0)) / 2
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w") as fh:
        fh.write("t,xm,ym\n")
        for row in zip(t, xm, ym):
            fh.write("%.6f,%.6f,%.6f\n" % row)
    return path


def model_soak_points(model, ticks: int, rate_hz: float, rest) -> np.ndarray:
    """Rows (t, y...) one per tick (and 64 beyond the end) for any model: each tracked output
    sweeps slowly about its rest value, a third of the way to the edge of its ``output_box``,
    with periods of 20 s, 13 s, 17 s, ... so the outputs do not move in step."""
    n = ticks + 64
    t = np.arange(n) / rate_hz
    cols = [t]
    for i, (r, (lo, hi)) in enumerate(zip(rest, model.output_box(rest))):
        amplitude = min(hi - r, r - lo) / 3
        cols.append(r + amplitude * np.sin(2 * np.pi * t / (20.0, 13.0, 17.0, 23.0)[i % 4]))
    return np.stack(cols, axis=-1)


class RssSampler:
    """on_tick callback: RSS of the target's process (crane_fw, or QEMU) and of the host."""

    def __init__(self, every: int):
        self.every = every
        self.samples: list[tuple[int, int | None, int | None, float]] = []
        self.firmware_pid: int | None = None
        self.t_first: float | None = None
        self.t_last: float | None = None

    def __call__(self, k: int, target) -> None:
        now = time.monotonic()
        if self.t_first is None:
            self.t_first = now
        self.t_last = now
        if k % self.every:
            return
        if self.firmware_pid is None:
            proc = target.process or getattr(target.board, "process", None)
            self.firmware_pid = proc.pid if proc is not None else None
        fw = rss_kb(self.firmware_pid) if self.firmware_pid else None
        self.samples.append((k, fw, rss_kb(), now))


def rss_figures(samples, column: int, warmup_tick: int) -> dict:
    """first / last / max KiB, and how much the RSS grew after warm-up (max after it - at it)."""
    vals = [(s[0], s[column]) for s in samples if s[column] is not None]
    if not vals:
        return {"first_kb": None, "last_kb": None, "max_kb": None, "growth_after_warmup_kb": None}
    after = [v for k, v in vals if k >= warmup_tick] or [vals[-1][1]]
    return {"first_kb": vals[0][1], "last_kb": vals[-1][1], "max_kb": max(v for _, v in vals),
            "at_warmup_kb": after[0], "growth_after_warmup_kb": max(after) - after[0]}


def _crane_soak(ticks, out, rate_hz, horizon, target, progress, sampler) -> dict:
    from .experiment import run_one

    ref = soak_reference(ticks, rate_hz, out / "reference.csv")
    settings = RunSettings(controller="rhc", rate_hz=rate_hz, horizon=horizon, duration_s=ticks / rate_hz,
                           reference=str(ref))
    if settings.steps != ticks:
        raise ValueError(f"{ticks} ticks at {rate_hz:g} Hz do not make a whole run (got {settings.steps})")
    res, _ = run_one(settings, target, out / "run", progress=progress, on_tick=sampler)
    sm = res["summary"]
    return {"deadline_misses": sm["deadline_misses"], "faults": sm["faults"],
            "lost_ticks": sm["host_link"]["lost_ticks"],
            "reference_points": len(res["points"]) if res["points"] is not None else 0,
            "rms_error": sm["rms_error_m"], "max_error": sm["max_error_m"], "solver_status": sm["solver_status"]}


def _model_soak(spec, ticks, out, rate_hz, horizon, target, progress, sampler) -> dict:
    from virhc.codegen.api import DiscreteModel
    from virhc.models import get_model

    from .model_loop import ModelLoopSettings
    from .model_run import run_model

    model = get_model(spec)
    rest = DiscreteModel(model, 1.0 / rate_hz).rest_output()
    points = model_soak_points(model, ticks, rate_hz, rest)
    settings = ModelLoopSettings(controller="rhc", rate_hz=rate_hz, horizon=horizon, duration_s=ticks / rate_hz,
                                 points=points)
    if settings.steps != ticks:
        raise ValueError(f"{ticks} ticks at {rate_hz:g} Hz do not make a whole run (got {settings.steps})")
    res = run_model(spec, target, out / "run", settings, "nominal", progress=progress, on_tick=sampler)
    sm = res["summary"]
    return {"deadline_misses": sm["deadline_misses_firmware"], "faults": sm["faults"],
            "lost_ticks": sm["lost_ticks"], "reference_points": int(np.sum(points[:, 0] <= ticks / rate_hz + 2)),
            "rms_error": sm["rms_error"], "max_error": sm["max_error"], "solver_status": sm["solver_status"]}


def run_soak(ticks: int, out: Path, rate_hz: float = 30.0, horizon: int = 15, sample_every: int = 500,
             target: str = "host", progress: bool = True, model: str = "crane") -> dict:
    """``ticks`` RHC ticks of ``model`` (a name or a model file) with one streamed point per tick."""
    out.mkdir(parents=True, exist_ok=True)
    sampler = RssSampler(max(1, sample_every))
    wall0 = time.monotonic()
    if model == "crane":
        sm = _crane_soak(ticks, out, rate_hz, horizon, target, progress, sampler)
    else:
        sm = _model_soak(model, ticks, out, rate_hz, horizon, target, progress, sampler)
    wall = time.monotonic() - wall0
    loop_s = (sampler.t_last - sampler.t_first) if sampler.t_first is not None else None
    warmup = min(ticks // 10, 2000)
    faults = sm["faults"]
    report = {
        "model": model, "ticks": ticks, "rate_hz": rate_hz, "horizon": horizon, "target": target,
        "wall_s": wall, "loop_s": loop_s, "ticks_per_s": (ticks - 1) / loop_s if loop_s else None,
        "simulated_s": ticks / rate_hz,
        "warmup_ticks": warmup,
        "firmware_rss": rss_figures(sampler.samples, 1, warmup),
        "host_rss": rss_figures(sampler.samples, 2, warmup),
        "deadline_misses": sm["deadline_misses"],
        "faults": faults,
        "unexpected_faults": unexpected_faults(faults),
        "lost_ticks": sm["lost_ticks"],
        "reference_points": sm["reference_points"],
        "rms_error": sm["rms_error"], "max_error": sm["max_error"],  # in the model's output units
        "solver_status": sm["solver_status"],
        "samples": [{"tick": k, "firmware_kb": fw, "host_kb": host} for k, fw, host, _ in sampler.samples],
    }
    (out / "soak.json").write_text(json.dumps(report, indent=2) + "\n")
    soak_plot(report, out / "soak.png")
    return report


def soak_plot(report: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = report["samples"]
    ticks = [x["tick"] for x in s]
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for key, label in (("firmware_kb", f"{report['model']}_fw"), ("host_kb", "host (python)")):
        ax.plot(ticks, [np.nan if x[key] is None else x[key] / 1024 for x in s], ".-", ms=3, label=label)
    ax.axvline(report["warmup_ticks"], color="gray", ls=":", lw=1, label="end of warm-up")
    ax.set_xlabel("tick"); ax.set_ylabel("resident set size [MiB]"); ax.set_ylim(bottom=0)
    ax.set_title(f"soak: {report['model']}, RHC N={report['horizon']} at {report['rate_hz']:g} Hz, {report['ticks']} ticks "
                 f"({report['ticks_per_s']:.0f} ticks/s), streamed reference")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def format_report(r: dict) -> str:
    fw, host = r["firmware_rss"], r["host_rss"]
    return "\n".join([
        f"soak: {r['model']}, {r['ticks']} ticks RHC N={r['horizon']} at {r['rate_hz']:g} Hz ({r['simulated_s'] / 3600:.2f} h "
        f"simulated) in {r['wall_s']:.0f} s, {r['ticks_per_s']:.0f} ticks/s",
        f"  firmware RSS  first {fw['first_kb']} KiB  last {fw['last_kb']} KiB  max {fw['max_kb']} KiB  "
        f"growth after warm-up {fw['growth_after_warmup_kb']} KiB",
        f"  host RSS      first {host['first_kb']} KiB  last {host['last_kb']} KiB  max {host['max_kb']} KiB  "
        f"growth after warm-up {host['growth_after_warmup_kb']} KiB",
        f"  deadline misses {r['deadline_misses']}   lost ticks {r['lost_ticks']}   reference points "
        f"{r['reference_points']}   faults {r['unexpected_faults'] or 'none'}",
    ])


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--model", default="crane", metavar="NAME|FILE.py",
                   help="the system: a shipped model or the path of a model file (default crane); another "
                        "model's outputs sweep slowly about its rest output")
    p.add_argument("--ticks", type=int, default=100_000, metavar="N",
                   help="control ticks to run (default 100000: about an hour at 30 Hz)")
    p.add_argument("--rate", type=float, default=30.0, metavar="HZ", help="control rate (default 30)")
    p.add_argument("--horizon", type=int, default=15, metavar="N", help="RHC window in steps (default 15)")
    p.add_argument("--sample-every", type=int, default=500, metavar="TICKS",
                   help="sample the RSS every this many ticks (default 500)")
    p.add_argument("--target", default="host", help="host (the firmware on a pty; its RSS is sampled) or qemu")
    p.add_argument("--out", default="out/soak", metavar="DIR", help="output directory (default out/soak)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def cmd_soak(args) -> int:
    if args.ticks < 100:
        raise ValueError(f"--ticks must be >= 100, got {args.ticks}")
    if args.sample_every < 1:
        raise ValueError(f"--sample-every must be >= 1 tick, got {args.sample_every}")
    r = run_soak(args.ticks, Path(args.out), rate_hz=args.rate, horizon=args.horizon,
                 sample_every=args.sample_every, target=args.target, progress=not args.no_progress,
                 model=args.model)
    print(format_report(r))
    print(f"  wrote        {Path(args.out) / 'soak.json'}  {Path(args.out) / 'soak.png'}")
    return 0
