"""Writing a run's results: summary.json, trace.csv, tracking.png, and the screen summary."""
from __future__ import annotations

import csv
import json
from pathlib import Path


from .plots import tracking_plot
from .settings import CONTROLLER_LABELS

TRACE_COLUMNS = (["t", "ref_xm", "ref_ym", "ref_xr", "ref_r", "xm", "ym", "xr", "r", "meas_valid",
                  "meas_xm", "meas_ym", "meas_xr", "meas_r"]
                 + [f"est_{n}" for n in ("xm", "ym", "xr", "r", "p_xm", "p_ym", "v_xr", "v_r")]
                 + ["cmd_v_xr", "cmd_v_r", "cmd_xr", "cmd_r", "cmd_flags", "cmd_late", "solver_status",
                    "iterations", "cost", "dcost", "compute_us", "tick_us", "deadline_missed",
                    "measurement_status"])


def write_trace(res: dict, path: Path) -> None:
    tr = res["trace"]
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(TRACE_COLUMNS)
        for k, t in enumerate(res["t"]):
            row = [f"{t:.6f}", *res["q_ref"][k], *res["q_true"][k]]
            if k < len(tr.commands):
                cmd, tel = tr.commands[k], tr.telemetry[k]
                row += [int(tr.meas_valid[k]), *tr.measured[k]]
                row += list(tel.estimate) if tel is not None else [""] * 8
                row += [*cmd.velocity, *cmd.target, cmd.flags] if cmd is not None else [""] * 5
                row += [int(tr.late[k])]
                row += ([tel.solver_status, tel.iterations, tel.cost, tel.dcost, tel.compute_us, tel.tick_us,
                         tel.deadline_missed, tel.measurement_status] if tel is not None else [""] * 8)
            w.writerow(row)


def write_results(res: dict, out: Path) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    s = res["summary"]
    (out / "summary.json").write_text(json.dumps(s, indent=2) + "\n")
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
