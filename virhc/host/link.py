"""One link layer for every target: framed protocol messages over pyserial.

The host firmware is reached through a pty path, the emulated board through a
``socket://`` URL, a real board through a device path: all are pyserial ports,
so this class is the same for all three. Optional fault injection corrupts or
drops whole frames the host sends, to prove the firmware survives a bad line.

When a process backs the link (crane_fw, QEMU), the link watches it: a dead
process is reported by name with its exit status or signal instead of the
serial or termios error its vanished pty produces.
"""
from __future__ import annotations

import signal
import socket
import subprocess
import time
from collections import Counter, deque
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import serial

from . import protocol as proto

try:  # pyserial's POSIX ports raise termios.error (not an OSError) when the pty is gone
    import termios

    _TERMIOS_ERRORS: tuple = (termios.error,)
except ImportError:  # pragma: no cover - not POSIX
    _TERMIOS_ERRORS = ()

_PORT_ERRORS = (serial.SerialException, OSError, *_TERMIOS_ERRORS)


class LinkError(RuntimeError):
    """The target did not answer as the protocol requires."""


class TargetExited(LinkError):
    """The process behind the link (crane_fw, QEMU) is gone; the message names its exit."""


# --- the process behind a link -----------------------------------------------------
_PROC_STATES = {"R": "running", "S": "sleeping", "D": "in uninterruptible I/O", "T": "stopped (SIGSTOP or SIGTSTP)",
                "t": "stopped by a debugger", "Z": "a zombie (exited)", "X": "dead"}


def exit_description(name: str, returncode: int) -> str:
    """'crane_fw exited with signal SIGKILL (-9)' / 'crane_fw exited with status 3'."""
    if returncode < 0:
        try:
            sig = signal.Signals(-returncode).name
        except ValueError:
            sig = f"signal {-returncode}"
        return f"{name} exited with signal {sig} ({returncode})"
    return f"{name} exited with status {returncode}"


class ProcessWatch:
    """The process a link depends on: whether it still runs, and in what state."""

    def __init__(self, name: str, process: subprocess.Popen):
        self.name, self.process = name, process

    @property
    def pid(self) -> int:
        return self.process.pid

    def exit_reason(self) -> str | None:
        """None while the process runs, else how it ended."""
        rc = self.process.poll()
        return None if rc is None else exit_description(self.name, rc)

    def wait_exit(self, timeout: float) -> str | None:
        """Give a dying process ``timeout`` s to be reaped (its pty closes before its exit status is in)."""
        try:
            self.process.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            return None
        return self.exit_reason()

    def state(self) -> str:
        """'crane_fw (pid 123) is stopped (SIGSTOP or SIGTSTP)' from /proc, or its exit."""
        reason = self.exit_reason()
        if reason is not None:
            return reason
        try:
            stat = Path(f"/proc/{self.pid}/stat").read_text()
            code = stat.rsplit(")", 1)[1].split()[0]
            what = _PROC_STATES.get(code, f"in state {code}")
        except (OSError, IndexError):
            what = "running (state unknown)"
        return f"{self.name} (pid {self.pid}) is {what}"


# --- fault injection ---------------------------------------------------------------
LOOP_KINDS = frozenset({"MEASUREMENT"})
# The counters are read out at the end with GET_FAULTS: that request is never damaged,
# so what it returns can be compared with what was injected.
UNDAMAGED_KINDS = frozenset({"GET_FAULTS"})


def cobs_code_positions(frame: bytes) -> set[int]:
    """Indices of the COBS code (overhead) bytes of ``frame`` (COBS bytes + 0x00)."""
    codes, pos, end = set(), 0, len(frame) - 1
    while pos < end:
        codes.add(pos)
        pos += frame[pos]
    return codes


def flip_one_data_bit(frame: bytes, rng: np.random.Generator) -> bytes:
    """Flip one bit of one COBS *data* byte so that it stays non-zero.

    The decoded packet then has exactly one flipped bit at an unchanged length, and
    CRC-16/CCITT detects every single-bit error: the firmware counts exactly one
    ``crc_errors``. (A flipped code byte could move the implied zeros, change the length
    or run past the frame: a cobs, short or crc error, not one predictable counter; a
    byte turned into 0x00 would split the frame in two.)
    """
    codes = cobs_code_positions(frame)
    data = [i for i in range(len(frame) - 1) if i not in codes]
    if not data:  # a packet of zeros only: no data byte in its COBS form (never a real message)
        raise ValueError("frame has no COBS data byte to corrupt")
    i = data[int(rng.integers(len(data)))]
    bits = [b for b in range(8) if frame[i] ^ (1 << b)]  # never produce a 0x00
    out = bytearray(frame)
    out[i] ^= 1 << bits[int(rng.integers(len(bits)))]
    return bytes(out)


def _check_probability(name: str, v: float) -> None:
    if not 0.0 <= v < 1.0:
        raise ValueError(f"{name} must be in [0, 1), got {v!r}")


@dataclass
class FaultInjection:
    """Damage to whole frames the host sends (seeded), with separate odds for the loop
    (MEASUREMENT frames) and for setup (HELLO, CONFIGURE, START, REFERENCE_POINT, STOP).

    A corrupted frame has one bit of one data byte flipped (see :func:`flip_one_data_bit`),
    a dropped frame is not sent at all. Everything is counted per message kind.
    """

    corrupt_prob: float = 0.0
    drop_prob: float = 0.0
    setup_corrupt_prob: float = 0.0
    setup_drop_prob: float = 0.0
    seed: int = 0
    sent: Counter = field(default_factory=Counter)  # frames offered, per kind
    corrupted: Counter = field(default_factory=Counter)
    dropped: Counter = field(default_factory=Counter)
    rng: np.random.Generator = field(init=False, repr=False)

    def __post_init__(self):
        for name in ("corrupt_prob", "drop_prob", "setup_corrupt_prob", "setup_drop_prob"):
            _check_probability(name, getattr(self, name))
        if self.corrupt_prob + self.drop_prob >= 1.0 or self.setup_corrupt_prob + self.setup_drop_prob >= 1.0:
            raise ValueError("corrupt and drop probabilities of one kind must add up to less than 1")
        self.rng = np.random.default_rng(self.seed)

    @property
    def active(self) -> bool:
        return bool(self.corrupt_prob or self.drop_prob or self.setup_corrupt_prob or self.setup_drop_prob)

    def apply(self, kind: str, frame: bytes) -> bytes | None:
        """The frame to send for a message of ``kind`` ("MEASUREMENT"), or None to drop it."""
        self.sent[kind] += 1
        if kind in UNDAMAGED_KINDS:
            return frame
        loop = kind in LOOP_KINDS
        p_drop = self.drop_prob if loop else self.setup_drop_prob
        p_corrupt = self.corrupt_prob if loop else self.setup_corrupt_prob
        draw = self.rng.random()  # one draw per frame: drop, corrupt or keep
        if draw < p_drop:
            self.dropped[kind] += 1
            return None
        if draw < p_drop + p_corrupt:
            self.corrupted[kind] += 1
            return flip_one_data_bit(frame, self.rng)
        return frame

    def report(self) -> dict:
        """What was injected, for summary.json."""
        return {"corrupted_frames": sum(self.corrupted.values()), "dropped_frames": sum(self.dropped.values()),
                "corrupted": dict(self.corrupted), "dropped": dict(self.dropped), "sent": dict(self.sent),
                "probabilities": {"corrupt": self.corrupt_prob, "drop": self.drop_prob,
                                  "setup_corrupt": self.setup_corrupt_prob, "setup_drop": self.setup_drop_prob}}


def open_port(url: str, timeout: float = 0.05) -> serial.SerialBase:
    """A pyserial port for a device path or any pyserial URL (``socket://host:port``)."""
    port = serial.serial_for_url(url, timeout=timeout, do_not_open=False)
    sock = getattr(port, "_socket", None)
    if sock is not None:  # pyserial leaves Nagle on: every reply would wait ~40 ms
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    return port


class Link:
    """Send messages, wait for replies; keeps what arrived out of order for later.

    ``codec`` is the protocol codec of the target's model (default: the crane's,
    ``proto.CODEC``; another model's from ``proto.build_codec``): messages are encoded and
    decoded with it, and replies are its message classes.
    """

    def __init__(self, port: serial.SerialBase, faults: FaultInjection | None = None,
                 process: ProcessWatch | None = None, codec: proto.Codec | None = None):
        self.port = port
        self.codec = proto.CODEC if codec is None else codec
        self.decoder = proto.FrameDecoder()
        self.faults = faults
        self.process = process
        self.pending: deque[proto.Packet] = deque()
        self.logs: deque[str] = deque(maxlen=200)  # the latest lines; a long run must not grow without bound
        self.bad_packets = 0
        self.retries = 0  # requests sent again after silence
        self._seq = 0

    def close(self) -> None:
        try:
            self.port.close()
        except _PORT_ERRORS:
            pass  # the other end is already gone

    def next_seq(self) -> int:
        self._seq = self._seq % 255 + 1  # 0 is the device's unsolicited seq
        return self._seq

    # -- the process behind the link ---------------------------------------------------
    def peer_state(self) -> str:
        """A sentence on the target's process, or '' when no process is known."""
        return self.process.state() if self.process is not None else ""

    def _check_alive(self) -> None:
        if self.process is not None:
            reason = self.process.exit_reason()
            if reason is not None:
                raise TargetExited(reason)

    def _port_failed(self, err: BaseException, doing: str) -> LinkError:
        """Translate a serial / termios / OS error: a dead target is named as such."""
        if self.process is not None:
            reason = self.process.wait_exit(0.5)
            if reason is not None:
                return TargetExited(f"{reason} (the link failed while {doing}: {err})")
            return LinkError(f"the link failed while {doing}: {err}; {self.process.state()}")
        return LinkError(f"the link to {getattr(self.port, 'name', None) or self.port.port} failed while "
                         f"{doing}: {err}")

    # -- sending and receiving -----------------------------------------------------------
    def send(self, msg, seq: int | None = None) -> int:
        seq = self.next_seq() if seq is None else seq
        payload = self.codec.encode_payload(msg)  # proto.encode_frame, with this link's codec
        data = proto.cobs_encode(proto.encode_packet_raw(int(type(msg).TYPE), seq, payload)) + b"\x00"
        if self.faults is not None:
            data = self.faults.apply(type(msg).TYPE.name, data)
            if data is None:
                return seq
        self._check_alive()
        try:
            self.port.write(data)
            self.port.flush()
        except _PORT_ERRORS as err:
            raise self._port_failed(err, f"sending {type(msg).__name__}") from err
        return seq

    def _pump(self, timeout: float) -> None:
        self._check_alive()
        try:
            self.port.timeout = timeout
            chunk = self.port.read(max(1, self.port.in_waiting))
        except _PORT_ERRORS as err:
            raise self._port_failed(err, "reading") from err
        for packet in self.decoder.feed(chunk):
            if self.codec is not proto.CODEC and packet.version == proto.VERSION:
                # The decoder decodes with the crane's codec: decode again with this link's.
                try:
                    packet.message = self.codec.decode_payload(packet.type, packet.payload)
                    packet.error, packet.detail = None, ""
                except proto.ProtocolError as e:
                    packet.message, packet.error, packet.detail = None, e.kind, str(e)
            if not packet.ok:
                self.bad_packets += 1
            elif isinstance(packet.message, self.codec.classes["Log"]):
                self.logs.append(packet.message.text)
            else:
                self.pending.append(packet)

    def wait(self, types, seq: int | None = None, timeout: float = 2.0):
        """The first pending or arriving message of one of ``types`` (and ``seq``), or None.

        An ERROR reply to ``seq`` is returned too, so the caller sees refusals.
        """
        types = tuple(types)
        deadline = time.monotonic() + timeout
        looked = False
        while True:
            for i, packet in enumerate(self.pending):
                m = packet.message
                if isinstance(m, (*types, self.codec.classes["Error"])) and (seq is None or packet.seq == seq):
                    del self.pending[i]
                    return m
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                if looked:
                    return None
                remaining = 0.0  # out of time already: still take what has arrived
            self._pump(min(remaining, 0.05))
            looked = True

    def take_others(self, keep_seq: int | None = None) -> list[proto.Packet]:
        """Remove and return the pending packets not for ``keep_seq`` (stale or unsolicited)."""
        out = [p for p in self.pending if p.seq != keep_seq]
        if out:
            self.pending = deque(p for p in self.pending if p.seq == keep_seq)
        return out

    def request(self, msg, reply_types, timeout: float = 2.0, attempts: int = 5):
        """Send ``msg`` and return its reply; raises LinkError on silence or an ERROR reply.

        A request that got no reply is sent again (a damaged frame is dropped by the
        firmware, so it never saw it); the wait per attempt is ``timeout / attempts``.
        """
        per_try = max(0.05, timeout / attempts)
        for _ in range(attempts):
            seq = self.send(msg)
            reply = self.wait(reply_types, seq, per_try)
            if reply is not None:
                break
            self.retries += 1
        else:
            state = self.peer_state()
            raise LinkError(f"no reply to {type(msg).__name__} within {attempts} attempts of {per_try:g} s"
                            + (f"; {state}" if state else ""))
        if isinstance(reply, self.codec.classes["Error"]):
            codes = self.codec.enums["ErrorCode"]
            code = codes(reply.code).name.lower() if reply.code in set(codes) else str(reply.code)
            name = self.codec.field_name(reply.request_type, reply.field)
            field = f", field {name}" if name else ""
            raise LinkError(f"{type(msg).__name__} refused: {code}{field}: {reply.message}")
        return reply
