"""``python -m virhc bench --peers``: the peers and the firmware's RHC, closed loop, one table.

For each rate (10, 30 Hz) and scenario (nominal, realistic, limited), N = 15, 10 s, seed 0:
the firmware's RHC on the host firmware (the bench's own runner: link, EKF, lockstep), then
each peer on the same plant, reference, weights and limits (peer_loop.py), told of the servos
and bounds what the firmware's prediction is told (peer_actuation.py) and, where the firmware
is asked for terminal_lqr, the LQR terminal cost in their own coordinates (terminal_cost.py),
given the true state and, as a second set, finite-difference velocities of the measured
configurations.
acados needs .venv-acados; without it the rows are left out and the report says how to make it.
"""
from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from .. import protocol as proto
from ..metrics import stats
from . import acados_env
from .peer_loop import peer_settings, run_peer, violations

RATES = (10.0, 30.0)
SCENARIOS = ("nominal", "realistic", "limited")
STATES = ("true", "fd")
PEERS = ("acados-rti", "acados-sqp", "ipopt")
LABELS = {"rhc-firmware": "virhc RHC on the host firmware (its EKF; optimizer time on its own clock)",
          "acados-rti": "acados SQP-RTI (ERK RK4, HPIPM; acados time_tot)",
          "acados-sqp": "acados SQP to 1e-6 (merit backtracking, ERK RK4, HPIPM; acados time_tot)",
          "ipopt": "CasADi + IPOPT on the firmware's VI window (tol 1e-8; nlpsol call time)"}
STATE_LABELS = {"ekf": "the firmware's EKF on the measurements", "true": "the plant's true state",
                "fd": "measured configurations, finite-difference velocities"}


def make_peer(name: str, settings):
    if name == "ipopt":
        from .ipopt_peer import IpoptPeer
        return IpoptPeer(settings)
    from .acados_client import AcadosPeer
    return AcadosPeer(settings, nlp=name.split("-", 1)[1])


def _row(summary: dict, wall_s: float) -> dict:
    keys = ("controller", "rate_hz", "horizon", "scenario", "state", "rms_error_m", "max_error_m", "normed_cost",
            "violations", "iterations", "failed_solves", "ended_early")
    row = {k: summary.get(k) for k in keys}
    row.update(solve_us_median=summary["solve_us"]["median"], solve_us_max=summary["solve_us"]["max"],
               step_us_median=summary["step_us"]["median"], step_us_max=summary["step_us"]["max"], wall_s=wall_s)
    return row


def firmware_row(rate: float, scenario: str, duration: float) -> tuple[dict, dict]:
    """The firmware's RHC through the bench's own runner (run_one), its figures as a peer row."""
    from ..experiment import run_one

    settings = peer_settings(rate, scenario, duration_s=duration)
    t0 = time.perf_counter()
    res, _ = run_one(settings, "host", None, progress=False)
    tr, sm = res["trace"], res["summary"]
    n = tr.n
    vel = np.where(tr.cmd_ok[:n, None], tr.cmd_velocity[:n], np.nan)
    summary = {"controller": "rhc-firmware", "rate_hz": rate, "horizon": settings.horizon, "scenario": scenario,
               "state": "ekf", "rms_error_m": sm["rms_error_m"], "max_error_m": sm["max_error_m"],
               "normed_cost": sm["normed_cost"],
               "violations": dict(violations(settings, res["x_true"][:n], vel),
                                  clamped=int(np.sum(tr.cmd_flags[:n] & proto.CMD_CLAMPED != 0))),
               "iterations": sm["iterations"],
               "failed_solves": int(sum(sm["solver_status"].get(k, 0) for k in ("budget", "fallback", "failed"))),
               "solve_us": sm["solve_us"], "step_us": stats(tr.tick_us[:n][tr.tel_ok[:n]])}
    return _row(summary, time.perf_counter() - t0), _curve(summary, res)


def _curve(summary: dict, res: dict) -> dict:
    """The plot's line: the error against time, labelled with the row's RMS and violations."""
    label = (f"{summary['controller']}: {100 * summary['rms_error_m']:.2f} cm RMS, "
             f"{summary['violations']['total']} violations")
    return {"t": res["t"], "error": res["error"], "label": label}


def run_peer_bench(out: Path, quick: bool = False, progress: bool = True) -> dict:
    rates, scenarios, states, duration = ((10.0,), ("nominal",), ("true",), 2.0) if quick else \
        (RATES, SCENARIOS, STATES, 10.0)
    have_acados = acados_env.available()
    peers = PEERS if have_acados else ("ipopt",)
    note = None if have_acados else acados_env.how_to_create()
    if note:
        print(note)
    jobs = [(r, s) for r in rates for s in scenarios]
    if progress:
        from tqdm import tqdm
        jobs = tqdm(jobs, unit="config", desc="bench peers")
    rows, curves = [], {}
    for rate, scenario in jobs:
        row, curve = firmware_row(rate, scenario, duration)
        rows.append(row)
        curves[(rate, scenario, "rhc-firmware")] = curve
        for state in states:
            for name in peers:
                settings = peer_settings(rate, scenario, duration_s=duration)
                t0 = time.perf_counter()
                peer = make_peer(name, settings)
                try:
                    res = run_peer(peer, settings, state)
                finally:
                    peer.close()
                rows.append(_row(res["summary"], time.perf_counter() - t0))
                if res["summary"]["ended_early"]:
                    print(f"{name} {scenario} {rate:g} Hz ({state}): {res['summary']['ended_early']}")
                if state == "true":
                    curves[(rate, scenario, name)] = _curve(res["summary"], res)
    acados = acados_env.check() if have_acados else None
    _plot(curves, out / "peers_tracking.png")
    return {"rows": rows, "acados": acados, "note": note, "duration_s": duration, "horizon": 15,
            "labels": LABELS, "states": STATE_LABELS, "source": _source()}


def _source() -> str:
    """Which tree the firmware rows come from (the firmware is rebuilt from it by others)."""
    import subprocess

    try:
        return subprocess.run(["git", "describe", "--always", "--dirty"], cwd=acados_env.ROOT, capture_output=True,
                              text=True, timeout=10).stdout.strip()
    except OSError:
        return "unknown"


def _cm(v):
    return f"{100 * v:.2f}"


def _us(v):
    return "-" if v is None else f"{v:,.0f}"


def report_lines(peers: dict) -> list[str]:
    """bench.md's closed-loop section (bench_report.write_report appends it)."""
    lines = ["", f"## Closed loop against the peers (N = {peers['horizon']}, {peers['duration_s']:g} s, seed 0, "
                 "same plant, reference, weights, servo model and bounds as the firmware)", ""]
    if peers.get("note"):
        lines += [f"**{peers['note']}**", ""]
    if peers.get("acados"):
        lines += [f"acados: comma-deps-acados {peers['acados']} (.venv-acados, subprocess); firmware and host "
                  f"from tree {peers.get('source', '?')}.", ""]
    lines += ["| scenario | rate | controller | state | RMS cm | max cm | violations speed / position / accel | "
              "clamped | solve us median / max | step us median / max | iterations median / max | failed solves |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    order = {"rhc-firmware": 0, **{p: i + 1 for i, p in enumerate(PEERS)}}
    st = {"ekf": 0, "true": 1, "fd": 2}
    rows = sorted(peers["rows"], key=lambda r: (SCENARIOS.index(r["scenario"]) if r["scenario"] in SCENARIOS else 9,
                                                r["rate_hz"], st[r["state"]], order[r["controller"]]))
    for r in rows:
        v, it = r["violations"], r["iterations"]
        ended = f"; the plant failed at t = {r['ended_early']['t']:.2f} s" if r.get("ended_early") else ""
        lines.append(f"| {r['scenario']} | {r['rate_hz']:g} Hz | {r['controller']} | {r['state']} | "
                     f"{_cm(r['rms_error_m'])} | {_cm(r['max_error_m'])} | {v['speed']} / {v['position']} / "
                     f"{v.get('accel', '-')} | {v.get('clamped', '-')} | "
                     f"{_us(r['solve_us_median'])} / {_us(r['solve_us_max'])} | "
                     f"{_us(r['step_us_median'])} / {_us(r['step_us_max'])} | "
                     f"{it['median']:g} / {it['max']:g} | {r['failed_solves']}{ended} |")
    lines += ["", "Controllers: " + "; ".join(f"`{k}` = {v}" for k, v in peers["labels"].items()) + ".",
              "State: " + "; ".join(f"`{k}` = {v}" for k, v in peers["states"].items()) + ".",
              "Every controller is told the scenario's servos and bounds as the firmware's prediction is "
              "(nominal: ideal servos, 3 / 2 m/s; realistic: 30 ms servos, 1.5 m/s; limited: the same and the "
              "acceleration bound |vc - v| <= 4 m/s^2 x 30 ms, and the LQR's cost-to-go as terminal cost, each "
              "peer's of its own model); the peers as hard constraints. "
              "Violations: command components (2 per tick) beyond a limit, as commanded: speed over the limit "
              "told (3 / 2 m/s, 1.5 m/s with the servos); position: the commanded configuration q + dt vc outside "
              "[-1, 1] / [0.3, 1.5] m; accel: beyond the plant servo's acceleration (|vc - v| > accel_max tau: "
              "20 m/s^2 on realistic, 4 on limited), which the servo saturates; clamped: the firmware's final "
              "clamp acted. Step: the whole controller tick in its own process (firmware: "
              "tick_us; acados: setting references, solving, shifting, through its Python interface; IPOPT: "
              "rollout of the warm start and the solve). docs/peers.md explains the model and the choices."]
    return lines


def _plot(curves: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = sorted({(r, s) for r, s, _ in curves}, key=lambda k: (SCENARIOS.index(k[1]), k[0]))
    if not keys:
        return
    fig, axes = plt.subplots(len(keys), 1, figsize=(9, 2.6 * len(keys)), squeeze=False, sharex=True)
    for ax, (rate, scenario) in zip(axes[:, 0], keys):
        for (r, s, name), c in curves.items():
            if (r, s) == (rate, scenario):
                ax.plot(c["t"], 100 * np.asarray(c["error"]), lw=1, label=c.get("label", name))
        ax.set_yscale("log")
        ax.set_ylim(bottom=3e-3)  # the error is 0 at t = 0 (the plant starts on the reference)
        ax.set_ylabel("payload error [cm]")
        ax.set_title(f"{scenario}, {rate:g} Hz (peers: true state)", fontsize=9)
        ax.legend(fontsize=7, ncol=2)
    axes[-1, 0].set_xlabel("t [s]")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
