"""The closed loop: simulated plant <-> serial link <-> firmware, one tick at a time.

Lockstep (default): the plant waits for each command, so deadlines are the
firmware's own budget (it reports ``tick_us`` against the period, in its own
clock: host time, or instruction-counted board time under QEMU). Realtime
(``--realtime``): ticks are paced by the wall clock and a command that arrives
after its tick is a deadline miss; the plant then keeps the previous command.

A measurement that gets no COMMAND in time (lockstep: ``command_timeout``;
realtime: the end of its tick) is a lost tick: the plant keeps the previous
command and the loop goes on. It is never sent again. A COMMAND that turns up
later is counted as late; when STOP is acknowledged every earlier reply is in
(the firmware answers in order), so "lost" then means the firmware never saw
the measurement. Silence longer than the firmware's watchdog ends the run with
an error that says what became of the target's process.

Long runs: the trace is streamed to trace.csv tick by tick and kept in memory
only as preallocated numpy arrays (see :class:`Trace`), so memory does not grow.
"""
from __future__ import annotations

import dataclasses
import time

import numpy as np

from virhc.models import CRANE

from . import protocol as proto
from .consistency import nis_summary
from .loop_book import LoopBook, ReplyTimes, lockstep_exchange, lossy, realtime_exchange
from .metrics import normed_cost, reference_configs, stats, tracking_errors
from .plant import SCENARIOS, CranePlant
from .reference import Superellipse
from .settings import RunSettings

H0 = CRANE.params["h0"]  # the real plant's rail height (the controller's may be set otherwise: --param)


class _Records:
    """A read-only sequence of per-tick protocol messages rebuilt from the arrays (None where missing)."""

    def __init__(self, trace: "Trace", make):
        self._trace, self._make = trace, make

    def __len__(self) -> int:
        return self._trace.n

    def __getitem__(self, k: int):
        if not -len(self) <= k < len(self):
            raise IndexError(k)
        return self._make(k % len(self))

    def __iter__(self):
        return (self._make(k) for k in range(len(self)))


class Trace:
    """Everything recorded per tick, in numpy arrays allocated (and touched) once at the
    start: a long run's memory does not grow tick by tick (tick k's state has index k;
    ticks 0 .. steps - 1 have a measurement, COMMAND and TELEMETRY or a gap).

    ``commands`` and ``telemetry`` rebuild the messages on demand (the benchmark and the
    board tests read them as before).
    """

    def __init__(self, steps: int):
        n = steps

        def arr(*shape, dtype=float, fill=np.nan):
            return np.full(shape, fill, dtype=dtype)  # np.full writes every page now

        self.n = 0  # ticks with a measurement recorded
        self.n_states = 0
        self._t, self._q_true, self._x_true = arr(n + 1), arr(n + 1, 4), arr(n + 1, 8)
        self.measured, self.meas_valid = arr(n, 4), arr(n, dtype=bool, fill=False)
        self.cmd_ok = arr(n, dtype=bool, fill=False)
        self.cmd_mode, self.cmd_flags = arr(n, dtype=np.uint8, fill=0), arr(n, dtype=np.uint8, fill=0)
        self.cmd_velocity, self.cmd_target = arr(n, 2), arr(n, 2)
        self.tel_ok = arr(n, dtype=bool, fill=False)
        self.estimate = arr(n, 8)
        self.iterations = arr(n, dtype=np.uint16, fill=0)
        self.cost, self.dcost = arr(n), arr(n)
        self.solver_status = arr(n, dtype=np.uint8, fill=0)
        self.measurement_status = arr(n, dtype=np.uint8, fill=0)
        self.nis = arr(n)
        self.compute_us, self.tick_us, self.budget_us = (arr(n, dtype=np.uint32, fill=0) for _ in range(3))
        self.deadline_missed = arr(n, dtype=np.uint8, fill=0)
        self.commands = _Records(self, self._command)
        self.telemetry = _Records(self, self._telemetry)

    @property
    def t(self) -> np.ndarray:
        return self._t[: self.n_states]

    @property
    def q_true(self) -> np.ndarray:
        return self._q_true[: self.n_states]

    @property
    def x_true(self) -> np.ndarray:
        return self._x_true[: self.n_states]

    @property
    def late(self) -> np.ndarray:
        """True where no COMMAND was in force from that tick (lost or late)."""
        return ~self.cmd_ok[: self.n]

    def record_state(self, k: int, t: float, q: np.ndarray, x: np.ndarray) -> None:
        self._t[k], self._q_true[k], self._x_true[k] = t, q, x
        self.n_states = k + 1

    def record_tick(self, k: int, valid: bool, q, cmd, tel) -> None:
        self.measured[k], self.meas_valid[k] = q, valid
        if cmd is not None:
            self.cmd_ok[k] = True
            self.cmd_mode[k], self.cmd_flags[k] = cmd.mode, cmd.flags
            self.cmd_velocity[k], self.cmd_target[k] = cmd.velocity, cmd.target
        if tel is not None:
            self.tel_ok[k] = True
            self.estimate[k] = tel.estimate
            self.iterations[k], self.cost[k], self.dcost[k] = tel.iterations, tel.cost, tel.dcost
            self.solver_status[k], self.measurement_status[k] = tel.solver_status, tel.measurement_status
            self.nis[k] = tel.nis
            self.compute_us[k], self.tick_us[k], self.budget_us[k] = tel.compute_us, tel.tick_us, tel.budget_us
            self.deadline_missed[k] = tel.deadline_missed
        self.n = k + 1

    def _command(self, k: int):
        if not self.cmd_ok[k]:
            return None
        return proto.Command(tick=k, mode=int(self.cmd_mode[k]), flags=int(self.cmd_flags[k]),
                             velocity=tuple(self.cmd_velocity[k].tolist()), target=tuple(self.cmd_target[k].tolist()))

    def _telemetry(self, k: int):
        if not self.tel_ok[k]:
            return None
        return proto.Telemetry(tick=k, estimate=tuple(self.estimate[k].tolist()), iterations=int(self.iterations[k]),
                               cost=float(self.cost[k]), dcost=float(self.dcost[k]),
                               solver_status=int(self.solver_status[k]),
                               measurement_status=int(self.measurement_status[k]), nis=float(self.nis[k]),
                               compute_us=int(self.compute_us[k]), tick_us=int(self.tick_us[k]),
                               budget_us=int(self.budget_us[k]), deadline_missed=int(self.deadline_missed[k]))


class ReferenceStreamer:
    """Sends streamed reference points ahead of time (a file) or as they come (the mouse)."""

    def __init__(self, link, points: np.ndarray | None, lookahead_s: float):
        self.link, self.lookahead = link, lookahead_s
        self.points = None if points is None else np.ascontiguousarray(points, dtype=float)
        self.sent = 0
        self._extra = np.empty((0, 3))  # live points (mouse), grown by doubling
        self._n_extra = 0

    def pump(self, t_now: float) -> None:
        if self.points is None:
            return
        while self.sent < len(self.points) and self.points[self.sent, 0] <= t_now + self.lookahead:
            tt, xm, ym = self.points[self.sent]
            self.link.send(proto.ReferencePoint(time=float(tt), y=(float(xm), float(ym))))
            self.sent += 1

    def push_live(self, t: float, xm: float, ym: float) -> None:
        self.link.send(proto.ReferencePoint(time=float(t), y=(float(xm), float(ym))))
        if self._n_extra == len(self._extra):
            self._extra = np.vstack([self._extra, np.empty((max(64, len(self._extra)), 3))])
        self._extra[self._n_extra] = (t, xm, ym)
        self._n_extra += 1

    def all_points(self) -> np.ndarray | None:
        if self.points is None and not self._n_extra:
            return None
        if self.points is None:
            return self._extra[: self._n_extra]
        if not self._n_extra:
            return self.points[: self.sent]
        return np.vstack([self.points[: self.sent], self._extra[: self._n_extra]])


class ReferenceAt:
    """The reference configurations at one time, from what the host knows at that tick.

    Interpolates between the two streamed points around ``t`` only, so a long streamed
    run costs the same per tick at its end as at its start.
    """

    def __init__(self, settings: RunSettings, streamer: ReferenceStreamer):
        self.settings, self.streamer = settings, streamer
        self.shape = Superellipse(*settings.superellipse, h0=settings.h0)

    def __call__(self, t: float) -> np.ndarray:
        s = self.streamer
        if s.points is not None and not s._n_extra and s.sent:
            times = s.points[: s.sent, 0]
            i = int(np.searchsorted(times, t))
            pts = s.points[max(0, i - 1): i + 1]
        else:
            pts = s.all_points()
        if pts is None:
            return self.shape.configs(np.array([t]))[0]
        return reference_configs(self.settings, np.array([t]), pts)[0]


def _initial_configs(settings: RunSettings, points) -> np.ndarray:
    return reference_configs(settings, np.array([0.0]), points)[0]


def run_closed_loop(settings: RunSettings, target, progress: bool = True, points=None, live_reference=None,
                    trace_writer=None, on_tick=None) -> dict:
    """Run one experiment on an open target; returns the results (see write_results).

    ``trace_writer`` (report.TraceWriter) receives every tick as it happens;
    ``on_tick(k, target)`` is called after each tick (the soak samples memory there).
    """
    settings.validate(target.info.horizon_capacity)
    link = target.link
    times = ReplyTimes.for_target(target.name, settings.dt, settings.watchdog_s, lossy(link))
    link.request(settings.configure_message(), [proto.Ack])
    # A full-horizon plan is made at START from what has arrived: give it all of it.
    lookahead = settings.duration_s + 1.0 if settings.controller.startswith("full") else (settings.horizon + 3) * settings.dt
    streamer = ReferenceStreamer(link, points, lookahead)
    streamer.pump(0.0)
    # Full-horizon plans are optimized during START: the board may take a while.
    started = link.request(proto.Start(), [proto.Started], timeout=10.0 if target.name in ("host", "inproc") else 600.0)

    plant = CranePlant(SCENARIOS[settings.scenario], _initial_configs(settings, points), seed=settings.seed, h0=H0)
    ref_at = ReferenceAt(settings, streamer)
    trace = Trace(settings.steps)
    book = LoopBook(link, times)
    dt, steps = settings.dt, settings.steps
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=steps, unit="tick", desc=f"{settings.controller} {settings.rate_hz:g} Hz", leave=False)
    wall0 = time.monotonic()
    book.answered()
    velocity = np.zeros(2)
    try:
        for k in range(steps + 1):
            t = k * dt
            q_now, x_now = plant.configs(), plant.discrete_state()
            trace.record_state(k, t, q_now, x_now)
            if k == steps:
                if trace_writer is not None:
                    trace_writer.write_tick(trace, k, ref_at(t))
                break
            if live_reference is not None:
                live_reference(streamer, t)
            streamer.pump(t)
            valid, q = plant.measure()
            msg = proto.Measurement(tick=k, time=t, flags=proto.MEAS_VALID if valid else 0, q=tuple(q))
            if settings.realtime:
                seq, cmd, tel = realtime_exchange(link, msg, wall0 + (k + 1) * dt, wall0 + k * dt)
            else:
                seq, cmd, tel = lockstep_exchange(link, msg, times)
            book.sort_out(seq)  # first: a late COMMAND of an earlier tick is a sign of life too
            if cmd is None:
                book.missed(k)
            elif cmd.mode != proto.Mode.RUN:  # STOP / ESTOP: the firmware is no longer running the loop
                raise book.stopped(cmd)
            else:
                book.answered()
                velocity = np.array(cmd.velocity)
            trace.record_tick(k, valid, q, cmd, tel)
            if trace_writer is not None:
                trace_writer.write_tick(trace, k, ref_at(t))
            plant.advance(velocity, dt)  # a lost tick: the previous command stays in force
            if bar is not None:
                bar.update(1)
            if on_tick is not None:
                on_tick(k, target)
    finally:
        if bar is not None:
            bar.close()
        if trace_writer is not None:
            trace_writer.close()
    link.request(proto.Stop(), [proto.Ack])
    book.sort_out(None)  # every reply sent before the ACK is in now
    faults = link.request(proto.GetFaults(), [proto.Faults])
    return _results(settings, target, started, trace, plant, faults, book, streamer.all_points())


def _results(settings, target, started, trace: Trace, plant, faults, book: LoopBook, points) -> dict:
    t = trace.t
    q_true = trace.q_true
    x_true = trace.x_true
    q_ref = reference_configs(settings, t, points)
    n = trace.n
    u_cmd = trace.cmd_target[:n].copy()
    # A missed command leaves the previous one in force.
    for k in np.flatnonzero(~trace.cmd_ok[:n]):
        u_cmd[k] = u_cmd[k - 1] if k else q_ref[0, 2:]
    err = tracking_errors(q_true[:, :2], q_ref)
    tel_ok = trace.tel_ok[:n]
    fw_misses = int(trace.deadline_missed[:n][tel_ok].sum())
    host_misses = book.late if settings.realtime else 0
    status_names = {int(s): s.name.lower() for s in proto.SolverStatus}
    statuses = {name: 0 for name in status_names.values()}
    for code, count in zip(*np.unique(trace.solver_status[:n][tel_ok], return_counts=True)):
        statuses[status_names.get(int(code), "none")] += int(count)
    meas = trace.measurement_status[:n][tel_ok]
    summary = {
        "controller": settings.controller,
        "rate_hz": settings.rate_hz,
        "horizon": settings.horizon if settings.controller == "rhc" else settings.steps,
        "steps": settings.steps,
        "substeps": started.substeps,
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
        "solve_us": stats(trace.compute_us[:n][tel_ok]),
        "tick_us": stats(trace.tick_us[:n][tel_ok]),
        "budget_us": int(trace.budget_us[:n][tel_ok][0]) if tel_ok.any() else None,
        "iterations": {k: v for k, v in stats(trace.iterations[:n][tel_ok]).items() if k in ("median", "max", "mean")},
        "solver_status": statuses,
        "measurements": {m.name.lower(): int(np.sum(meas == m)) for m in proto.MeasurementStatus},
        "nis": nis_summary(trace.nis[:n][tel_ok], 4, any(v > 0 for v in SCENARIOS[settings.scenario].noise_std)),
        "start": {"status": started.status, "iterations": started.iterations, "cost": started.cost,
                  "dcost": started.dcost, "compute_us": started.compute_us, "substeps": started.substeps},
        "faults": {f.name: getattr(faults, f.name) for f in dataclasses.fields(faults)},
        "host_link": {"retries": target.link.retries, "bad_packets": target.link.bad_packets,
                      "lost_ticks": book.lost, "late_commands": book.late,
                      "stray_errors": book.stray_errors, "logs": list(target.link.logs)},
        "plant": {"slack_events": plant.slack_events, "slack_impulses": getattr(plant, "slack_impulses", 0),
                  "min_tension_n": plant.min_tension},
        "target": target.name,
        "firmware": {"model": target.info.model_name, "model_hash": f"{target.info.model_hash:016x}",
                     "horizon_capacity": target.info.horizon_capacity, "board": target.info.target == proto.Target.BOARD,
                     "params": settings.model_params},
    }
    if target.name == "qemu":
        from .board_figures import board_summary
        from .targets import board_elf_path

        summary["board"] = board_summary([tel for tel in trace.telemetry if tel is not None], faults,
                                         board_elf_path())
    return {"summary": summary, "trace": trace, "t": t, "q_true": q_true, "x_true": x_true, "q_ref": q_ref,
            "u_cmd": u_cmd, "error": err, "points": points}
