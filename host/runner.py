"""The closed loop: simulated plant <-> serial link <-> firmware, one tick at a time.

Lockstep (default): the plant waits for each command, so deadlines are the
firmware's own budget (it reports ``tick_us`` against the period, in its own
clock: host time, or instruction-counted board time under QEMU). Realtime
(``--realtime``): ticks are paced by the wall clock and a command that arrives
after its tick is a deadline miss; the plant then keeps the previous command.
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

import numpy as np

from . import protocol as proto
from .link import LinkError
from .metrics import normed_cost, reference_configs, stats, tracking_errors
from .plant import SCENARIOS, CranePlant
from .settings import RunSettings

H0 = 1.0
REPLY_RETRIES = 5


@dataclass
class Trace:
    """Everything recorded per tick (arrays are stacked at the end)."""

    t: list = field(default_factory=list)
    q_true: list = field(default_factory=list)
    x_true: list = field(default_factory=list)
    measured: list = field(default_factory=list)
    meas_valid: list = field(default_factory=list)
    commands: list = field(default_factory=list)  # proto.Command per tick
    telemetry: list = field(default_factory=list)  # proto.Telemetry or None per tick
    late: list = field(default_factory=list)


class ReferenceStreamer:
    """Sends streamed reference points ahead of time (a file) or as they come (the mouse)."""

    def __init__(self, link, points: np.ndarray | None, lookahead_s: float):
        self.link, self.points, self.lookahead = link, points, lookahead_s
        self.sent = 0
        self.extra: list[np.ndarray] = []  # live points (mouse)

    def pump(self, t_now: float) -> None:
        if self.points is None:
            return
        while self.sent < len(self.points) and self.points[self.sent, 0] <= t_now + self.lookahead:
            tt, xm, ym = self.points[self.sent]
            self.link.send(proto.ReferencePoint(time=float(tt), xm=float(xm), ym=float(ym)))
            self.sent += 1

    def push_live(self, t: float, xm: float, ym: float) -> None:
        self.link.send(proto.ReferencePoint(time=float(t), xm=float(xm), ym=float(ym)))
        self.extra.append(np.array([t, xm, ym]))

    def all_points(self) -> np.ndarray | None:
        if self.points is None and not self.extra:
            return None
        parts = ([self.points[: self.sent]] if self.points is not None else []) + ([np.array(self.extra)] if self.extra else [])
        return np.vstack(parts)


def _initial_configs(settings: RunSettings, points) -> np.ndarray:
    return reference_configs(settings, np.array([0.0]), points)[0]


def _exchange(link, msg, timeout: float, trace_retries: list):
    """Send a measurement and collect its COMMAND (and TELEMETRY), resending on silence."""
    for attempt in range(REPLY_RETRIES):
        seq = link.send(msg)
        cmd = link.wait([proto.Command], seq, timeout)
        if cmd is None:
            trace_retries.append(msg.tick)
            continue
        if isinstance(cmd, proto.Error):
            raise LinkError(f"MEASUREMENT refused: {cmd.message}")
        tel = link.wait([proto.Telemetry], seq, timeout)
        return cmd, (None if isinstance(tel, proto.Error) else tel)
    raise LinkError(f"no COMMAND for tick {msg.tick} after {REPLY_RETRIES} attempts")


def run_closed_loop(settings: RunSettings, target, progress: bool = True, points=None, live_reference=None) -> dict:
    """Run one experiment on an open target; returns the results (see write_results)."""
    settings.validate(target.info.horizon_capacity)
    link = target.link
    reply_timeout = 0.1 if target.name == "host" else 5.0  # per attempt; a lost frame is resent
    link.request(settings.configure_message(), [proto.Ack])
    # A full-horizon plan is made at START from what has arrived: give it all of it.
    lookahead = settings.duration_s + 1.0 if settings.controller.startswith("full") else (settings.horizon + 3) * settings.dt
    streamer = ReferenceStreamer(link, points, lookahead)
    streamer.pump(0.0)
    # Full-horizon plans are optimized during START: the board may take a while.
    started = link.request(proto.Start(), [proto.Started], timeout=10.0 if target.name == "host" else 600.0)

    plant = CranePlant(SCENARIOS[settings.scenario], _initial_configs(settings, points), seed=settings.seed, h0=H0)
    trace = Trace()
    retries: list = []
    dt, steps = settings.dt, settings.steps
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=steps, unit="tick", desc=f"{settings.controller} {settings.rate_hz:g} Hz", leave=False)
    wall0 = time.monotonic()
    velocity = np.zeros(2)
    try:
        for k in range(steps + 1):
            t = k * dt
            trace.t.append(t)
            trace.q_true.append(plant.configs())
            trace.x_true.append(plant.discrete_state())
            if k == steps:
                break
            if live_reference is not None:
                live_reference(streamer, t)
            streamer.pump(t)
            valid, q = plant.measure()
            trace.measured.append(q)
            trace.meas_valid.append(valid)
            msg = proto.Measurement(tick=k, time=t, flags=proto.MEAS_VALID if valid else 0, q=tuple(q))
            if settings.realtime:
                cmd, tel, late = _realtime_exchange(link, msg, wall0 + (k + 1) * dt, wall0 + k * dt)
            else:
                cmd, tel = _exchange(link, msg, reply_timeout, retries)
                late = False
            trace.late.append(late)
            trace.commands.append(cmd)
            trace.telemetry.append(tel)
            if cmd is not None and not late:
                velocity = np.array(cmd.velocity)
            plant.advance(velocity, dt)
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    link.request(proto.Stop(), [proto.Ack])
    faults = link.request(proto.GetFaults(), [proto.Faults])
    return _results(settings, target, started, trace, plant, faults, retries, streamer.all_points())


def _realtime_exchange(link, msg, deadline: float, tick_start: float):
    """Pace by the wall clock; a command after ``deadline`` is late (a miss)."""
    pause = tick_start - time.monotonic()
    if pause > 0:
        time.sleep(pause)
    seq = link.send(msg)
    cmd = link.wait([proto.Command], seq, max(0.0, deadline - time.monotonic()))
    late = cmd is None
    tel = link.wait([proto.Telemetry], seq, 0.0)
    # Stale replies of earlier ticks must not be mistaken for later ones.
    link.pending = type(link.pending)(p for p in link.pending if p.seq == seq)
    return (None if late else cmd), tel, late


def _results(settings, target, started, trace: Trace, plant, faults, retries, points) -> dict:
    t = np.array(trace.t)
    q_true = np.array(trace.q_true)
    x_true = np.array(trace.x_true)
    q_ref = reference_configs(settings, t, points)
    n = len(trace.commands)
    u_cmd = np.array([c.target if c is not None else (np.nan, np.nan) for c in trace.commands]).reshape(n, 2)
    # A missed command leaves the previous one in force.
    for k in range(n):
        if not np.all(np.isfinite(u_cmd[k])):
            u_cmd[k] = u_cmd[k - 1] if k else q_ref[0, 2:]
    err = tracking_errors(q_true[:, :2], q_ref)
    tels = [tel for tel in trace.telemetry if tel is not None]
    fw_misses = sum(tel.deadline_missed for tel in tels)
    host_misses = int(sum(trace.late))
    status_names = {int(s): s.name.lower() for s in proto.SolverStatus}
    statuses = {name: 0 for name in status_names.values()}
    for tel in tels:
        statuses[status_names.get(tel.solver_status, "none")] += 1
    summary = {
        "controller": settings.controller,
        "rate_hz": settings.rate_hz,
        "horizon": settings.horizon if settings.controller == "rhc" else settings.steps,
        "steps": settings.steps,
        "duration_s": settings.duration_s,
        "scenario": settings.scenario,
        "seed": settings.seed,
        "mode": "realtime" if settings.realtime else "lockstep",
        "normed_cost": normed_cost(settings, x_true, u_cmd, q_ref),
        "rms_error_m": float(np.sqrt(np.mean(err**2))),
        "max_error_m": float(err.max()),
        "deadline_misses": fw_misses + host_misses,
        "deadline_misses_firmware": fw_misses,
        "deadline_misses_host": host_misses,
        "solve_us": stats(tel.compute_us for tel in tels),
        "tick_us": stats(tel.tick_us for tel in tels),
        "budget_us": tels[0].budget_us if tels else None,
        "iterations": {k: v for k, v in stats(tel.iterations for tel in tels).items() if k in ("median", "max", "mean")},
        "solver_status": statuses,
        "measurements": {m.name.lower(): sum(tel.measurement_status == m for tel in tels)
                         for m in proto.MeasurementStatus},
        "start": {"status": started.status, "iterations": started.iterations, "cost": started.cost,
                  "dcost": started.dcost, "compute_us": started.compute_us},
        "faults": {f.name: getattr(faults, f.name) for f in dataclasses.fields(faults)},
        "host_link": {"retries": len(retries) + target.link.retries, "bad_packets": target.link.bad_packets,
                      "logs": list(target.link.logs)},
        "plant": {"slack_events": plant.slack_events, "slack_impulses": getattr(plant, "slack_impulses", 0),
                  "min_tension_n": plant.min_tension},
        "target": target.name,
        "firmware": {"model": target.info.model_name, "model_hash": f"{target.info.model_hash:016x}",
                     "horizon_capacity": target.info.horizon_capacity, "board": target.info.target == 1},
    }
    if target.name == "qemu":
        from .board_figures import board_summary
        from .targets import board_elf_path

        summary["board"] = board_summary(tels, faults, board_elf_path())
    return {"summary": summary, "trace": trace, "t": t, "q_true": q_true, "x_true": x_true, "q_ref": q_ref,
            "u_cmd": u_cmd, "error": err, "points": points}
