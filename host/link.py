"""One link layer for every target: framed protocol messages over pyserial.

The host firmware is reached through a pty path, the emulated board through a
``socket://`` URL, a real board through a device path: all are pyserial ports,
so this class is the same for all three. Optional fault injection corrupts or
drops bytes the host sends, to prove the firmware survives a bad line.
"""
from __future__ import annotations

import socket
import time
from collections import deque
from dataclasses import dataclass, field

import numpy as np
import serial

from . import protocol as proto


class LinkError(RuntimeError):
    """The target did not answer as the protocol requires."""


@dataclass
class FaultInjection:
    """Damage applied to outgoing bytes (seeded): per-byte probabilities."""

    corrupt_prob: float = 0.0  # flip one random bit of a byte
    drop_prob: float = 0.0  # leave a byte out
    seed: int = 0
    corrupted: int = 0
    dropped: int = 0
    rng: np.random.Generator = field(init=False, repr=False)

    def __post_init__(self):
        for name in ("corrupt_prob", "drop_prob"):
            v = getattr(self, name)
            if not 0.0 <= v < 1.0:
                raise ValueError(f"{name} must be in [0, 1), got {v!r}")
        self.rng = np.random.default_rng(self.seed)

    def apply(self, data: bytes) -> bytes:
        if not (self.corrupt_prob or self.drop_prob):
            return data
        out = bytearray()
        for b in data:
            if self.rng.random() < self.drop_prob:
                self.dropped += 1
                continue
            if self.rng.random() < self.corrupt_prob:
                b ^= 1 << int(self.rng.integers(8))
                self.corrupted += 1
            out.append(b)
        return bytes(out)


def open_port(url: str, timeout: float = 0.05) -> serial.SerialBase:
    """A pyserial port for a device path or any pyserial URL (``socket://host:port``)."""
    port = serial.serial_for_url(url, timeout=timeout, do_not_open=False)
    sock = getattr(port, "_socket", None)
    if sock is not None:  # pyserial leaves Nagle on: every reply would wait ~40 ms
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    return port


class Link:
    """Send messages, wait for replies; keeps what arrived out of order for later."""

    def __init__(self, port: serial.SerialBase, faults: FaultInjection | None = None):
        self.port = port
        self.decoder = proto.FrameDecoder()
        self.faults = faults
        self.pending: deque[proto.Packet] = deque()
        self.logs: list[str] = []
        self.bad_packets = 0
        self.retries = 0  # requests sent again after silence
        self._seq = 0

    def close(self) -> None:
        self.port.close()

    def next_seq(self) -> int:
        self._seq = self._seq % 255 + 1  # 0 is the device's unsolicited seq
        return self._seq

    def send(self, msg, seq: int | None = None) -> int:
        seq = self.next_seq() if seq is None else seq
        data = proto.encode_frame(msg, seq)
        if self.faults is not None:
            data = self.faults.apply(data)
        self.port.write(data)
        self.port.flush()
        return seq

    def _pump(self, timeout: float) -> None:
        self.port.timeout = timeout
        chunk = self.port.read(max(1, self.port.in_waiting))
        for packet in self.decoder.feed(chunk):
            if not packet.ok:
                self.bad_packets += 1
            elif isinstance(packet.message, proto.Log):
                self.logs.append(packet.message.text)
            else:
                self.pending.append(packet)

    def wait(self, types, seq: int | None = None, timeout: float = 2.0):
        """The first pending or arriving message of one of ``types`` (and ``seq``), or None.

        An ERROR reply to ``seq`` is returned too, so the caller sees refusals.
        """
        types = tuple(types)
        deadline = time.monotonic() + timeout
        while True:
            for i, packet in enumerate(self.pending):
                m = packet.message
                if (isinstance(m, types) or isinstance(m, proto.Error)) and (seq is None or packet.seq == seq):
                    del self.pending[i]
                    return m
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return None
            self._pump(min(remaining, 0.05))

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
            raise LinkError(f"no reply to {type(msg).__name__} within {attempts} attempts of {per_try:g} s")
        if isinstance(reply, proto.Error):
            code = proto.ErrorCode(reply.code).name.lower()
            field = "" if reply.field == proto.NO_FIELD else f", field {proto.ConfigureField(reply.field).name.lower()}"
            raise LinkError(f"{type(msg).__name__} refused: {code}{field}: {reply.message}")
        return reply
