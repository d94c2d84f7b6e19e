"""What every closed loop shares, whatever the model: how long to wait for a reply, the
bookkeeping of lost and late ticks, and one MEASUREMENT -> COMMAND (+ TELEMETRY) exchange,
in lockstep or paced by the wall clock.

The message classes are the link's codec's (``link.codec.classes``), so the crane's loop
(:mod:`virhc.host.runner`) and the generic one (:mod:`virhc.host.model_loop`) use the same code.
"""
from __future__ import annotations

import dataclasses
import time

from .link import LinkError


@dataclasses.dataclass
class ReplyTimes:
    """How long the loop waits for replies, and how much silence ends a run."""

    command_s: float  # lockstep: a measurement without a COMMAND within this is a lost tick
    telemetry_s: float  # lockstep: the optimizer's report after the COMMAND
    silence_s: float  # no COMMAND at all for this long: the run is over
    watchdog_s: float  # the firmware's own limit (it stops the loop after this much silence)

    @classmethod
    def for_target(cls, target_name: str, dt: float, watchdog_s: float, lossy: bool) -> "ReplyTimes":
        """``lossy``: MEASUREMENT frames are being damaged on purpose, so lost ticks are expected.

        The host firmware answers a MEASUREMENT within a millisecond: with injected losses
        0.1 s tells a lost tick from a slow one and keeps lockstep runs fast. Otherwise a
        missing COMMAND is rare and a slow firmware (sanitized, a loaded machine, the board
        under QEMU) must not be taken for a lossy one: wait most of the watchdog, beyond which
        the firmware stops the loop by itself anyway.
        """
        if lossy:
            command = 0.1 if target_name in ("host", "inproc") else 0.5 * watchdog_s
        else:
            command = 0.8 * watchdog_s
        return cls(command, command + dt, watchdog_s + 0.2, watchdog_s)


def lossy(link) -> bool:
    """Whether MEASUREMENT frames are damaged or dropped on purpose on this link."""
    return link.faults is not None and bool(link.faults.corrupt_prob or link.faults.drop_prob)


class LoopBook:
    """Bookkeeping of replies across ticks: lost ticks, late COMMANDs, silence, the watchdog."""

    def __init__(self, link, times: ReplyTimes):
        self.link, self.times = link, times
        self.classes = link.codec.classes
        self.unanswered: set[int] = set()  # ticks without a COMMAND so far
        self.late = 0  # ticks whose COMMAND came after the loop moved on
        self.stray_errors = 0
        self.last_command_wall = time.monotonic()
        self.silent_since_tick: int | None = None

    def answered(self) -> None:
        self.last_command_wall = time.monotonic()
        self.silent_since_tick = None

    def missed(self, tick: int) -> None:
        self.unanswered.add(tick)
        if self.silent_since_tick is None:
            self.silent_since_tick = tick
        silent = time.monotonic() - self.last_command_wall
        if silent > self.times.silence_s:
            state = self.link.peer_state()
            raise LinkError(f"no COMMAND from the target for {silent:.1f} s (ticks {self.silent_since_tick} to "
                            f"{tick} unanswered)" + (f": {state}" if state else ""))

    def sort_out(self, keep_seq: int | None) -> None:
        """Classify packets that are not the current tick's: late COMMANDs, the firmware's own stop."""
        for p in self.link.take_others(keep_seq):
            m = p.message
            if isinstance(m, self.classes["Command"]):
                if p.seq == 0:  # unsolicited: the firmware left RUN by itself (watchdog or a fault)
                    raise self.stopped(m)
                if m.tick in self.unanswered:
                    self.unanswered.discard(m.tick)
                    self.late += 1
                    self.answered()
            elif isinstance(m, self.classes["Error"]):
                self.stray_errors += 1

    def stopped(self, cmd) -> LinkError:
        """The error for a firmware that left RUN during the loop, naming FAULTS.stop_reason."""
        codec = self.link.codec
        watchdog_flag = codec.enums["CommandFlags"].WATCHDOG
        why = "the watchdog (no measurement for more than %g s)" % self.times.watchdog_s \
            if cmd.flags & watchdog_flag else "a fault"
        try:
            faults = self.link.request(self.classes["GetFaults"](), [self.classes["Faults"]], timeout=1.0)
            why += f"; FAULTS.stop_reason {codec.enums['StopReason'](faults.stop_reason).name.lower()}"
        except (LinkError, ValueError):
            pass
        modes = codec.enums["Mode"]
        mode = modes(cmd.mode).name.lower() if cmd.mode in set(modes) else str(cmd.mode)
        return LinkError(f"the firmware stopped the loop after tick {cmd.tick} (mode {mode}): {why}")

    @property
    def lost(self) -> int:
        return len(self.unanswered)


def _replies(link, seq: int, command_timeout: float, telemetry_timeout):
    classes = link.codec.classes
    cmd = link.wait([classes["Command"]], seq, command_timeout)
    if cmd is None:
        return seq, None, None
    if isinstance(cmd, classes["Error"]):
        raise LinkError(f"MEASUREMENT refused: {cmd.message}")
    tel = link.wait([classes["Telemetry"]], seq, telemetry_timeout())
    return seq, cmd, (None if isinstance(tel, classes["Error"]) else tel)


def lockstep_exchange(link, msg, times: ReplyTimes):
    """Send one MEASUREMENT; -> (seq, COMMAND or None when the tick is lost, TELEMETRY or None)."""
    return _replies(link, link.send(msg), times.command_s, lambda: times.telemetry_s)


def realtime_exchange(link, msg, deadline: float, tick_start: float):
    """Pace by the wall clock; no COMMAND by ``deadline`` (the tick's end) and the tick is missed."""
    pause = tick_start - time.monotonic()
    if pause > 0:
        time.sleep(pause)
    seq = link.send(msg)
    return _replies(link, seq, max(0.0, deadline - time.monotonic()),
                    lambda: max(0.0, deadline - time.monotonic()))
