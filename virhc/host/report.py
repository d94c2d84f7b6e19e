"""Writing a run's results: summary.json, trace.csv, tracking.png, and the screen summary."""
from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from .consistency import describe
from .plots import tracking_plot
from .settings import CONTROLLER_LABELS

TRACE_COLUMNS = (["t", "ref_xm", "ref_ym", "ref_xr", "ref_r", "xm", "ym", "xr", "r", "meas_valid",
                  "meas_xm", "meas_ym", "meas_xr", "meas_r"]
                 + [f"est_{n}" for n in ("xm", "ym", "xr", "r", "p_xm", "p_ym", "v_xr", "v_r")]
                 + ["cmd_v_xr", "cmd_v_r", "cmd_xr", "cmd_r", "cmd_flags", "cmd_late", "solver_status",
                    "iterations", "cost", "dcost", "compute_us", "tick_us", "deadline_missed",
                    "measurement_status", "nis"])


def trace_row(trace, k: int, q_ref_k) -> list:
    """One trace.csv row: tick k's state, and (before the last tick) what was measured,
    estimated and commanded; empty cells where a tick had no COMMAND / TELEMETRY."""
    row = [f"{trace.t[k]:.6f}", *np.asarray(q_ref_k).tolist(), *trace.q_true[k].tolist()]
    if k < trace.n:
        row += [int(trace.meas_valid[k]), *trace.measured[k].tolist()]
        tel = bool(trace.tel_ok[k])
        row += trace.estimate[k].tolist() if tel else [""] * 8
        row += ([*trace.cmd_velocity[k].tolist(), *trace.cmd_target[k].tolist(), int(trace.cmd_flags[k])]
                if trace.cmd_ok[k] else [""] * 5)
        row += [int(not trace.cmd_ok[k])]
        row += ([int(trace.solver_status[k]), int(trace.iterations[k]), float(trace.cost[k]), float(trace.dcost[k]),
                 int(trace.compute_us[k]), int(trace.tick_us[k]), int(trace.deadline_missed[k]),
                 int(trace.measurement_status[k]), float(trace.nis[k])] if tel else [""] * 9)
    return row


class TraceWriter:
    """trace.csv written while the loop runs: nothing of the trace piles up in memory,
    and a run that dies midway still leaves the ticks it made.

    The reference columns are the reference the host knew at that tick (for a streamed
    file, the points sent so far bracket it; summary.json uses all points sent)."""

    def __init__(self, path: Path):
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self._fh = path.open("w", newline="")
        self._csv = csv.writer(self._fh)
        self._csv.writerow(TRACE_COLUMNS)

    def write_tick(self, trace, k: int, q_ref_k) -> None:
        self._csv.writerow(trace_row(trace, k, q_ref_k))

    def close(self) -> None:
        if not self._fh.closed:
            self._fh.close()


def write_trace(res: dict, path: Path) -> None:
    """trace.csv from a finished run's arrays (when it was not streamed during the run)."""
    writer = TraceWriter(path)
    try:
        for k in range(len(res["t"])):
            writer.write_tick(res["trace"], k, res["q_ref"][k])
    finally:
        writer.close()


def write_results(res: dict, out: Path) -> dict:
    """summary.json and tracking.png; trace.csv too unless the run streamed it there."""
    out.mkdir(parents=True, exist_ok=True)
    s = res["summary"]
    (out / "summary.json").write_text(json.dumps(s, indent=2) + "\n")
    if res.get("trace_path") != out / "trace.csv":
        write_trace(res, out / "trace.csv")
    title = (f"{CONTROLLER_LABELS[s['controller']]}"
             + (f" (N={s['horizon']})" if s["controller"] == "rhc" else "")
             + f", {s['rate_hz']:g} Hz, {s['scenario']} scenario, target {s['target']}")
    tracking_plot(res, out / "tracking.png", title)
    return {"summary": out / "summary.json", "trace": out / "trace.csv", "plot": out / "tracking.png"}


def _us(v) -> str:
    return "-" if v is None else (f"{v / 1e3:.2f} ms" if v >= 1000 else f"{v:.0f} us")


def format_summary(s: dict, paths: dict | None = None) -> str:
    label = CONTROLLER_LABELS[s["controller"]] + (f" N={s['horizon']}" if s["controller"] == "rhc" else "")
    f = s["faults"]
    link_faults = sum(f[k] for k in ("cobs_errors", "crc_errors", "short_frames", "oversize_frames"))
    lines = [
        f"{label} at {s['rate_hz']:g} Hz on {s['target']} ({s['scenario']}, {s['mode']}, seed {s['seed']}): "
        f"{s['steps']} ticks",
        f"  tracking     RMS {s['rms_error_m'] * 100:.2f} cm   max {s['max_error_m'] * 100:.2f} cm   "
        f"normed cost {s['normed_cost']:.5f}",
        f"  optimizer    median {_us(s['solve_us']['median'])}   p99 {_us(s['solve_us']['p99'])}   "
        f"max {_us(s['solve_us']['max'])}   iterations median {s['iterations']['median']} max {s['iterations']['max']}",
        f"  per tick     median {_us(s['tick_us']['median'])}   max {_us(s['tick_us']['max'])}   "
        f"budget {_us(s['budget_us'])}   deadline misses {s['deadline_misses']}",
        "  solver       " + "   ".join(f"{k} {v}" for k, v in s["solver_status"].items() if v),
        f"  faults       link {link_faults} (crc {f['crc_errors']}, cobs {f['cobs_errors']})   measurements "
        f"rejected {f['rejected_measurements']} missing {f['missing_measurements']}   vi failures "
        f"{f['vi_failures']}   solver failures {f['solver_failures']}   watchdog {f['watchdog_trips']}",
    ]
    if s.get("nis"):
        lines.append(f"  estimator    NIS {describe(s['nis'])}")
    hl = s.get("host_link", {})
    injected = hl.get("injected")
    if injected or hl.get("lost_ticks") or hl.get("late_commands"):
        line = (f"  link         lost ticks {hl.get('lost_ticks', 0)}   late commands {hl.get('late_commands', 0)}   "
                f"request retries {hl.get('retries', 0)}")
        if injected:
            line += (f"   injected: {injected['corrupted_frames']} frames corrupted, {injected['dropped_frames']} "
                     f"dropped")
        lines.append(line)
    if s["controller"].startswith("full"):
        st = s["start"]
        lines.append(f"  plan         {st['iterations']} iterations, cost {st['cost']:.4f}, |dcost| "
                     f"{abs(st['dcost']):.1e}, {_us(st['compute_us'])} on the target")
    if "board" in s:
        b = s["board"]
        ins = b["instructions_per_step"]
        elf = b["elf"] or {}
        lines.append(f"  board        {ins['median']} instructions per step (median), max {ins['max']}, at "
                     f"{b['instructions_per_second'] / 1e6:.0f} MIPS; stack {b['stack_high_water_bytes']} of "
                     f"{b['stack_size_bytes']} B; flash {elf.get('flash_bytes', '-')} B, RAM {elf.get('ram_bytes', '-')} B")
    if paths:
        lines.append("  wrote        " + "  ".join(str(p) for p in paths.values()))
    return "\n".join(lines)
