"""Stream fuzzer for crane_fw: random and mutated frames over the real link, checked
against a Python model of exactly the bytes sent.

What is sent (in batches): valid frames of every host -> device message (with values that
keep the firmware predictable), valid CRCs over garbage payloads, wrong version bytes,
unknown and device -> host types, every message type with wrong lengths, zero-length
frames, runs of 0x00, short packets, bit flips (1..3 bits, delimiter included),
truncations (with and without the delimiter, so frames merge), splices of two frames,
length extremes around the packet (proto.MAX_PACKET) / frame (proto.MAX_ENCODED) limits and beyond them,
non-canonical and overrunning COBS, and random bytes.

How it is checked, after every batch (which ends with 0x00, HELLO, GET_FAULTS):

* the link counters of FAULTS (frames_ok, cobs_errors, crc_errors, short_frames,
  oversize_frames) equal those of ``virhc.host.protocol.FrameDecoder`` fed exactly the bytes
  sent, at the position of every GET_FAULTS in the stream, not only the probe;
* the message-layer counters (version_errors, unknown_type, bad_length, bad_value,
  bad_mode) equal a replay of the decoded packets through the firmware's rules
  (runtime/protocol.md sections 5 and 10: a mode machine IDLE / RUN / STOP / ESTOP);
* every reply is the one the rules ask for, in order: ERROR with the right code,
  request type and seq, INFO, ACK, STARTED, FAULTS, COMMAND (+ TELEMETRY in RUN);
* every COMMAND is finite, its target within the limits, |v| <= v_max, zero velocity
  outside RUN, and the TELEMETRY estimate (unless the command is a safe hold) finite and in
  the plausible workspace (|q| <= 5 m, r > 0);
* the HELLO probe is answered (the firmware is alive);
* at the end: the process exits 0 on SIGTERM and its stderr has no sanitizer report.

The mode machine includes what the firmware does on its own: a run that stops for lack of
usable measurements (COMMAND mode STOP with the fault flag), the watchdog, and ESTOPs acted
on as soon as they are read, before the frames queued ahead of them (protocol.md section
9): where a reply shows the firmware already in ESTOP and an ESTOP lies at most
ESTOP_LOOKAHEAD_BYTES further on, the replay takes that ESTOP as acted on (and a RESET
before it is then refused). Streamed REFERENCE_POINTs are modelled exactly (finite, time in
[0, 1e6] s, |position| <= 5 m, later than the last one kept, else ERROR bad_value naming the
first such field: time 0, xm 1, ym 2; RESET and an accepted CONFIGURE forget them). A
MEASUREMENT with a reserved flag bit (anything but bit 0, valid) is refused in every mode
with ERROR bad_value, field 2, and is then handled as a sample flagged missing: its COMMAND
follows the ERROR (and in RUN its TELEMETRY, measurement_status missing), and it counts
toward the no-measurement stop like any unusable tick. The fuzzer never makes CONFIGUREs
that could be accepted except its own (an IK one by default, ``--controller`` for another),
so no garbage configuration can make the firmware compute for long.

Differences between ``virhc.host.protocol``'s own classification (``Packet.error``) and the
firmware's are counted in ``FuzzReport.python_vs_firmware`` (a finding, not a failure):
the Python decoder decodes device -> host types like any other, the firmware refuses
them as unknown_type (protocol.md section 5).

CLI (``make fuzz``)::

    python tests/stream_fuzz.py --frames 1000000 --target asan   # or host, qemu
"""
from __future__ import annotations

import argparse
import binascii
import json
import math
import os
import random
import select
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import threading
import time
import tty
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from virhc.host import protocol as proto  # noqa: E402

# --- targets ---------------------------------------------------------------------------
ASAN_ENV = "VIRHC_ASAN_BUILD_DIR"
ASAN_OPT_OUT = "VIRHC_SKIP_ASAN"  # set to 1 to skip (not fail) the ASan tests when the build is missing
SANITIZER_MARKERS = ("AddressSanitizer", "UndefinedBehaviorSanitizer", "LeakSanitizer", "runtime error:",
                     "ThreadSanitizer", "MemorySanitizer")


def asan_build_dir() -> Path:
    return Path(os.environ.get(ASAN_ENV, ROOT / "build-asan"))


def asan_firmware() -> Path:
    return asan_build_dir() / "bin" / "crane_fw"


def asan_missing_message() -> str | None:
    """Why the ASan+UBSan firmware cannot be used, or None if it is there."""
    exe = asan_firmware()
    if exe.is_file():
        return None
    return (f"ASan+UBSan firmware {exe} not found: build it with `make sanitize` (build-asan/), or "
            f"cmake -S . -B build-asan -DVIRHC_SANITIZE=ON -DCMAKE_BUILD_TYPE=RelWithDebInfo "
            f"-DCMAKE_PREFIX_PATH=<venv purelib>/cmeel.prefix && cmake --build build-asan --target crane_fw; "
            f"or point {ASAN_ENV} at a build that has bin/crane_fw; {ASAN_OPT_OUT}=1 skips these tests")


def require_asan_firmware() -> Path:
    """For pytest: the ASan binary, or fail (skip only when VIRHC_SKIP_ASAN=1) saying how to build it."""
    import pytest

    why = asan_missing_message()
    if why:
        if os.environ.get(ASAN_OPT_OUT) == "1":
            pytest.skip(why)
        pytest.fail(why)
    return asan_firmware()


def sanitizer_env() -> dict:
    env = dict(os.environ)
    env.setdefault("ASAN_OPTIONS", "abort_on_error=0:halt_on_error=1:detect_leaks=1")
    env.setdefault("UBSAN_OPTIONS", "print_stacktrace=1:halt_on_error=1")
    return env


def sanitizer_report(text: str) -> str | None:
    """The first lines of a sanitizer report in ``text``, or None."""
    for marker in SANITIZER_MARKERS:
        i = text.find(marker)
        if i >= 0:
            start = text.rfind("\n", 0, max(0, i - 200)) + 1
            return text[start:start + 3000]
    return None


class Device:
    """A running target: raw bytes out, reply bytes collected by a reader thread."""

    name = "device"

    def __init__(self) -> None:
        self._chunks: list[bytes] = []
        self._lock = threading.Lock()
        self._event = threading.Event()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.bytes_in = 0

    # subclasses: _recv(timeout) -> bytes, write(data), _shutdown() -> (exit_code, stderr)
    def _start_reader(self) -> None:
        self._thread = threading.Thread(target=self._reader, name=f"{self.name}-reader", daemon=True)
        self._thread.start()

    def _reader(self) -> None:
        while not self._stop.is_set():
            try:
                data = self._recv(0.05)
            except OSError:
                break
            if data:
                with self._lock:
                    self._chunks.append(data)
                    self.bytes_in += len(data)
                self._event.set()

    def take(self, timeout: float) -> bytes:
        """All reply bytes received so far (waits up to ``timeout`` if there are none)."""
        if not self._chunks:
            self._event.wait(timeout)
        with self._lock:
            data = b"".join(self._chunks)
            self._chunks.clear()
            self._event.clear()
        return data

    def close(self) -> tuple[int | None, str]:
        """Stop the target; (exit status or None, its stderr)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        return self._shutdown()


class PtyDevice(Device):
    """crane_fw --pty (release or ASan build); stderr goes to a file that is checked at the end."""

    name = "pty"

    def __init__(self, exe: Path, startup_timeout: float = 30.0) -> None:
        super().__init__()
        exe = Path(exe)
        if not exe.is_file():
            raise FileNotFoundError(f"firmware {exe} not found")
        self._stderr = tempfile.TemporaryFile()
        self.proc = subprocess.Popen([str(exe), "--pty"], stdout=subprocess.PIPE, stderr=self._stderr,
                                     stdin=subprocess.DEVNULL, env=sanitizer_env())
        try:
            ready, _, _ = select.select([self.proc.stdout], [], [], startup_timeout)
            line = self.proc.stdout.readline().decode(errors="replace") if ready else ""
            if not line.startswith("PTY "):
                raise RuntimeError(f"{exe} did not announce its pty (got {line!r}): {self.stderr_text()}")
            self.fd = os.open(line.split()[1], os.O_RDWR | os.O_NOCTTY)
            tty.setraw(self.fd)
        except BaseException:
            self._kill()
            raise
        self._start_reader()

    def stderr_text(self) -> str:
        self._stderr.seek(0)
        return self._stderr.read().decode(errors="replace")

    def alive(self) -> bool:
        return self.proc.poll() is None

    def write(self, data: bytes) -> None:
        view = memoryview(data)
        while view:
            n = os.write(self.fd, view[:4096])
            view = view[n:]

    def _recv(self, timeout: float) -> bytes:
        r, _, _ = select.select([self.fd], [], [], timeout)
        return os.read(self.fd, 1 << 16) if r else b""

    def _kill(self) -> None:
        if self.proc.poll() is None:
            os.kill(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                os.kill(self.proc.pid, signal.SIGKILL)
                self.proc.wait(timeout=5.0)

    def _shutdown(self) -> tuple[int | None, str]:
        try:
            os.close(self.fd)
        except OSError:
            pass
        self._kill()
        text = self.stderr_text()
        self._stderr.close()
        return self.proc.returncode, text


class QemuDevice(Device):
    """The board ELF under QEMU (virhc/host/qemu.py); UART0 over TCP."""

    name = "qemu"

    def __init__(self, elf: Path) -> None:
        super().__init__()
        from virhc.host.qemu import QemuBoard

        self.board = QemuBoard(elf)
        self.board.start()
        try:
            self.sock = socket.create_connection(("127.0.0.1", self.board.port), timeout=5.0)
            self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self.sock.settimeout(None)
        except BaseException:
            self.board.stop()
            raise
        self._start_reader()

    def alive(self) -> bool:
        return self.board.running

    def write(self, data: bytes) -> None:
        self.sock.sendall(data)

    def _recv(self, timeout: float) -> bytes:
        r, _, _ = select.select([self.sock], [], [], timeout)
        if not r:
            return b""
        data = self.sock.recv(1 << 16)
        if not data:
            raise OSError("QEMU closed the socket")
        return data

    def _shutdown(self) -> tuple[int | None, str]:
        try:
            self.sock.close()
        finally:
            self.board.stop()
        return None, ""


def open_device(target: str) -> Device:
    """``host`` (build/bin/crane_fw), ``asan`` (VIRHC_ASAN_BUILD_DIR/bin/crane_fw) or ``qemu``."""
    if target == "host":
        build = Path(os.environ.get("VIRHC_BUILD_DIR", ROOT / "build"))
        return PtyDevice(build / "bin" / "crane_fw")
    if target == "asan":
        why = asan_missing_message()
        if why:
            raise FileNotFoundError(why)
        return PtyDevice(asan_firmware())
    if target == "qemu":
        from virhc.host.targets import board_elf_path

        return QemuDevice(board_elf_path())
    raise ValueError(f"unknown target {target!r} (host, asan or qemu)")


class Client:
    """A synchronous request / reply client over a Device (for the semantic tests)."""

    def __init__(self, device: Device) -> None:
        self.device = device
        self.decoder = proto.FrameDecoder()
        self.pending: list = []
        self.logs: list = []
        self._seq = 0

    def next_seq(self) -> int:
        self._seq = self._seq % 250 + 1  # 0 is the device's unsolicited seq
        return self._seq

    def send(self, msg, seq: int | None = None) -> int:
        seq = self.next_seq() if seq is None else seq
        self.send_raw(proto.encode_frame(msg, seq))
        return seq

    def send_raw(self, data: bytes) -> None:
        try:
            self.device.write(data)
        except OSError as e:
            raise AssertionError(f"cannot write to the firmware ({e}); it {'runs' if self.device.alive() else 'EXITED'}")

    def _pump(self, timeout: float) -> None:
        data = self.device.take(timeout)
        for pk in self.decoder.feed(data):
            if isinstance(pk.message, proto.Log):
                self.logs.append((pk.message.level, pk.message.text))
            else:
                self.pending.append(pk)

    def wait(self, seq: int | None, types=(), timeout: float = 10.0):
        """The first reply with ``seq`` (None: any) whose message is one of ``types`` or an ERROR; None on silence."""
        types = tuple(types) + (proto.Error,)
        deadline = time.monotonic() + timeout
        while True:
            for i, pk in enumerate(self.pending):
                if (seq is None or pk.seq == seq) and isinstance(pk.message, types):
                    del self.pending[i]
                    return pk.message
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return None
            if not self.device.alive():  # what it sent before it died is in already
                self._pump(0.05)
                if not any((seq is None or pk.seq == seq) and isinstance(pk.message, types) for pk in self.pending):
                    return None
                continue
            self._pump(min(remaining, 0.05))

    def request(self, msg, types=(proto.Ack, proto.Info, proto.Started, proto.Faults, proto.Command),
                timeout: float = 30.0):
        """Send ``msg``; its reply (an ERROR is returned, not raised). AssertionError on silence."""
        seq = self.send(msg)
        reply = self.wait(seq, types, timeout)
        if reply is None:
            alive = self.device.alive()
            raise AssertionError(f"no reply to {type(msg).__name__} within {timeout:g} s "
                                 f"(firmware {'running' if alive else 'EXITED'})")
        return reply

    def quiet(self, seconds: float = 0.1) -> list:
        """Whatever arrives within ``seconds`` (e.g. to show that nothing was sent)."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self._pump(max(0.0, min(0.05, end - time.monotonic())))
        out, self.pending = self.pending, []
        return [pk.message for pk in out]

    def measure(self, tick: int, time_s: float, q, flags: int = 1, timeout: float = 30.0):
        """MEASUREMENT -> (COMMAND, TELEMETRY or None outside RUN)."""
        seq = self.send(proto.Measurement(tick=tick, time=time_s, flags=flags, q=tuple(q)))
        cmd = self.wait(seq, (proto.Command,), timeout)
        if cmd is None:
            state = "running" if self.device.alive() else "EXITED"
            raise AssertionError(f"no COMMAND for tick {tick} (firmware {state})")
        if isinstance(cmd, proto.Error):
            raise AssertionError(f"MEASUREMENT refused: {cmd!r}")
        tel = None
        if cmd.mode == proto.Mode.RUN:
            tel = self.wait(seq, (proto.Telemetry,), timeout)
            if tel is None:
                raise AssertionError(f"no TELEMETRY for tick {tick}")
        return cmd, tel

    def faults(self) -> proto.Faults:
        f = self.request(proto.GetFaults(), (proto.Faults,))
        assert isinstance(f, proto.Faults), f
        return f

    def alive(self) -> bool:
        info = self.request(proto.Hello(), (proto.Info,), timeout=10.0)
        return isinstance(info, proto.Info) and info.model_name == "crane"


# --- packets ---------------------------------------------------------------------------
# Payload length of every request the firmware accepts (it refuses every other type, whatever
# its length, with unknown_type): {0x01: 0, 0x02: 442, ..., 0x10: 45, 0x11: 24} for the crane.
HOST_LEN = {int(c.TYPE): proto.payload_size(c) for c in proto.MESSAGE_CLASSES if c.SPEC.to_device}
assert set(HOST_LEN) == {code for code in HOST_LEN if code < 0x80} and len(HOST_LEN) == 9
T = proto.MsgType
PROBE_HELLO_SEQ, PROBE_FAULTS_SEQ = 0xFD, 0xFE
MAX_FUZZ_SEQ = 0xFC  # generated frames never use the probes' seqs
CONFIGURE_FLAGS = sum(int(f) for f in proto.ConfigureFlags)  # the catalog's bits, 0x0F in v7
RESERVED_FLAGS = tuple(1 << b for b in range(8) if not (1 << b) & CONFIGURE_FLAGS)  # CONFIGURE: 0x10..0x80
MEASUREMENT_FLAGS = proto.MEAS_VALID  # every other bit of MEASUREMENT flags is reserved: refused
WORKSPACE = proto.WORKSPACE_M  # the plausible workspace (m)
MAX_TIME_S = proto.MAX_TIME_S
assert binascii.crc_hqx(b"123456789", 0xFFFF) == proto.crc16(b"123456789") == 0x29B1


def packet(type_: int, seq: int, payload: bytes = b"", version: int = proto.VERSION) -> bytes:
    body = bytes((version, type_, seq)) + payload
    return body + binascii.crc_hqx(body, 0xFFFF).to_bytes(2, "little")


def frame(type_: int, seq: int, payload: bytes = b"", version: int = proto.VERSION) -> bytes:
    return proto.cobs_encode(packet(type_, seq, payload, version)) + b"\x00"


def nonzero(data: bytes) -> bytes:
    return data.replace(b"\x00", b"\x01")


def msg_frame(msg, seq: int) -> bytes:
    return frame(int(msg.TYPE), seq, proto.encode_payload(msg))


def ik_configure(watchdog_s: float = 5.0, controller: str = "ik") -> proto.Configure:
    """What the fuzzer runs while in RUN: by default IK (cheap and never fails), default limits."""
    from virhc.host.settings import RunSettings

    return RunSettings(controller=controller, rate_hz=10.0, horizon=15, duration_s=10.0,
                       watchdog_s=watchdog_s).configure_message()


IK_CONFIGURE_PAYLOAD = proto.encode_payload(ik_configure())
EXTREMES = (math.nan, -math.nan, math.inf, -math.inf, 1e308, -1e308, 1.7976931348623157e308, 5e-324, 0.0, -0.0,
            1e300, -1e300, 1.35e154, 40.0, -40.0, 5.0, 5.000001, -5.0, 1e-300, 2.5, -0.3)


# --- generator ---------------------------------------------------------------------------
class FrameGenerator:
    """Seeded source of byte chunks (one 'frame' each, possibly damaged or merged)."""

    KINDS = {  # kind -> weight
        "valid": 30, "crc_garbage": 12, "wrong_version": 6, "unknown_type": 6, "wrong_length": 8,
        "zeros": 3, "short": 3, "bit_flip": 10, "truncate": 6, "splice": 5, "oversize": 3, "max_size": 2,
        "cobs_bad": 3, "random": 3,
    }

    def __init__(self, seed: int = 0, allow_mode_changes: bool = True) -> None:
        self.rng = random.Random(seed)
        self.allow_mode_changes = allow_mode_changes
        kinds = list(self.KINDS)
        self._kinds = kinds
        self._cum = []
        total = 0
        for k in kinds:
            total += self.KINDS[k]
            self._cum.append(total)
        self._total = total
        self.counts: Counter = Counter()
        self.ref_t = 0.0
        self.tick = 0

    def seq(self) -> int:
        return self.rng.randint(0, MAX_FUZZ_SEQ)

    def kind(self) -> str:
        x = self.rng.random() * self._total
        for k, c in zip(self._kinds, self._cum):
            if x < c:
                return k
        return self._kinds[-1]

    # values
    def f64(self) -> float:
        r = self.rng.random()
        if r < 0.4:
            return self.rng.choice(EXTREMES)
        if r < 0.7:
            return self.rng.uniform(-2.0, 2.0)
        return struct.unpack("<d", self.rng.randbytes(8))[0]

    def u32(self) -> int:
        return self.rng.choice((0, 1, 2**31 - 1, 2**31, 2**31 + 1, 2**32 - 1, self.rng.getrandbits(32)))

    # valid messages
    def measurement(self) -> proto.Measurement:
        rng = self.rng
        if rng.random() < 0.5:  # plausible: hanging still near the reference start
            self.tick += 1
            n = lambda: rng.gauss(0.0, 1e-3)  # noqa: E731
            return proto.Measurement(tick=self.tick, time=0.1 * self.tick, flags=1,
                                     q=(n(), n(), n(), 1.0 + n()))
        # Mostly flags the firmware takes (valid / missing), so the extreme values reach the
        # estimator; else any byte, mostly with reserved bits set: refused (ERROR), then
        # handled as missing (COMMAND, TELEMETRY in RUN).
        flags = rng.choice((0, 1, 1, rng.getrandbits(8)))
        return proto.Measurement(tick=self.u32(), time=self.f64(), flags=flags,
                                 q=(self.f64(), self.f64(), self.f64(), self.f64()))

    def reference_chunk(self) -> bytes:
        rng = self.rng
        r = rng.random()
        if r < 0.4:  # not finite somewhere: always refused
            vals = [self.ref_t + 1.0, rng.uniform(-0.5, 0.5), rng.uniform(-0.3, 0.3)]
            vals[rng.randrange(3)] = rng.choice((math.nan, math.inf, -math.inf))
            return msg_frame(proto.ReferencePoint(time=vals[0], y=tuple(vals[1:])), self.seq())
        self.ref_t += 0.01
        pt = proto.ReferencePoint(time=self.ref_t, y=(rng.uniform(-0.5, 0.5), rng.uniform(-0.3, 0.3)))
        out = msg_frame(pt, self.seq())
        if r < 0.6:  # the same time again, at once: not later than the previous point, refused
            out += msg_frame(proto.ReferencePoint(time=pt.time, y=pt.y), self.seq())
        return out

    def bad_configure(self) -> bytes:
        """A CONFIGURE of the right length that is always refused: a reserved flag bit set."""
        rng = self.rng
        if rng.random() < 0.5:
            payload = bytearray(IK_CONFIGURE_PAYLOAD)
        else:
            payload = bytearray(rng.randbytes(HOST_LEN[0x02]))
        payload[1] |= rng.choice(RESERVED_FLAGS)
        return frame(0x02, self.seq(), bytes(payload))

    def valid_frame(self, for_damage: bool = False) -> bytes:
        rng = self.rng
        r = rng.random()
        if r < 0.12:
            return msg_frame(proto.Hello(), self.seq())
        if r < 0.20:
            return msg_frame(proto.GetFaults(), self.seq())
        if r < 0.55:
            return msg_frame(self.measurement(), self.seq())
        if r < 0.70:
            return self.reference_chunk() if not for_damage else msg_frame(
                proto.ReferencePoint(time=math.nan, y=(0.0, 0.0)), self.seq())
        if r < 0.80:
            return self.bad_configure()
        if r < 0.88:  # device -> host messages sent to the device: unknown_type
            cls = rng.choice((proto.Ack, proto.Info, proto.Command, proto.Telemetry, proto.Faults, proto.Error,
                              proto.Started))
            return msg_frame(cls(), self.seq())
        if not self.allow_mode_changes or for_damage:
            return msg_frame(proto.Hello(), self.seq())
        # ESTOP is acted on when its bytes are read, before the frames ahead of it are handled
        # (protocol.md section 9): the replay allows for that (Replay._message_or_early_estop).
        return frame(rng.choice((0x03, 0x03, 0x03, 0x04, 0x05, 0x07, 0x07)), self.seq())

    def garbage_packet_payload(self, version: int, type_: int, n: int) -> bytes:
        payload = bytearray(self.rng.randbytes(n))
        if version == proto.VERSION and type_ == 0x02 and n == HOST_LEN[0x02]:
            payload[1] |= self.rng.choice(RESERVED_FLAGS)
        if version == proto.VERSION and type_ == 0x11 and n == HOST_LEN[0x11] and self.rng.random() < 0.5:
            payload[0:8] = struct.pack("<d", self.rng.uniform(0.0, 100.0))  # a time that may be accepted
        return bytes(payload)

    def length(self, expected: int | None = None) -> int:
        rng = self.rng
        choices = [0, 1, 2, 3, 8, 24, 45, HOST_LEN[0x02], 506, 507, proto.MAX_PAYLOAD - 1, proto.MAX_PAYLOAD,
                   rng.randrange(0, proto.MAX_PAYLOAD + 1), rng.randrange(0, 64)]
        if expected is not None:
            choices += [max(0, expected - 1), expected + 1, expected + 2, max(0, expected - 8)]
        n = rng.choice(choices)
        if expected is not None and n == expected:
            n = expected + 1
        return min(n, proto.MAX_PAYLOAD)

    def next(self) -> bytes:
        kind = self.kind()
        self.counts[kind] += 1
        rng = self.rng
        if kind == "valid":
            return self.valid_frame()
        if kind == "crc_garbage":
            version = proto.VERSION if rng.random() < 0.85 else rng.getrandbits(8)
            type_ = rng.choice(list(HOST_LEN)) if rng.random() < 0.6 else rng.getrandbits(8)
            n = HOST_LEN.get(type_, 0) if rng.random() < 0.3 else self.length()
            if version == proto.VERSION and n == 0 and type_ in (0x03, 0x04, 0x05, 0x07) and not self.allow_mode_changes:
                type_ = 0x01
            return frame(type_, self.seq(), self.garbage_packet_payload(version, type_, n), version)
        if kind == "wrong_version":
            version = rng.choice((0, proto.VERSION - 1, proto.VERSION + 1, 0x7F, 0x80, 0xFF, rng.getrandbits(8)))
            if version == proto.VERSION:
                version ^= 0x80
            type_ = rng.choice(list(HOST_LEN))
            n = HOST_LEN[type_] if rng.random() < 0.7 else self.length()
            return frame(type_, self.seq(), rng.randbytes(n), version)
        if kind == "unknown_type":
            type_ = rng.choice([0x00, 0x08, 0x0F, 0x12, 0x3F, 0x40, 0x7F, 0x80, 0x81, 0x83, 0x90, 0x91, 0x92,
                                0x9F, 0xEE, 0xFF] + [rng.getrandbits(8)])
            while type_ in HOST_LEN:
                type_ = rng.getrandbits(8)
            n = rng.choice((0, 1, 2, 33, 38, 52, 76, 101, 121, 122, rng.randrange(0, proto.MAX_PAYLOAD + 1)))
            return frame(type_, self.seq(), rng.randbytes(n))
        if kind == "wrong_length":
            type_ = rng.choice(list(HOST_LEN))
            return frame(type_, self.seq(), rng.randbytes(self.length(HOST_LEN[type_])))
        if kind == "zeros":
            return b"\x00" * rng.choice((1, 2, 3, 16, 100, 600, rng.randrange(1, 40)))
        if kind == "short":
            r = rng.random()
            if r < 0.3:
                return b"\x01\x00"  # COBS of an empty packet
            return proto.cobs_encode(rng.randbytes(rng.randrange(1, 5))) + b"\x00"
        if kind == "bit_flip":
            data = bytearray(self.valid_frame(for_damage=True))
            for _ in range(rng.choice((1, 1, 2, 3))):
                i = rng.randrange(len(data))
                data[i] ^= 1 << rng.randrange(8)
            return bytes(data)
        if kind == "truncate":
            data = self.valid_frame(for_damage=True)
            cut = rng.randrange(1, len(data) - 1) if len(data) > 2 else 1
            return data[:cut] + (b"\x00" if rng.random() < 0.6 else b"")
        if kind == "splice":
            a, b = self.valid_frame(for_damage=True), self.valid_frame(for_damage=True)
            return a[:rng.randrange(1, len(a))] + b[rng.randrange(0, len(b) - 1):]
        if kind == "oversize":
            r = rng.random()
            if r < 0.3:  # a run of non-zero bytes longer than any frame
                over = proto.MAX_ENCODED + 1
                n = rng.choice((over, over + 1, over + 85, 2 * proto.MAX_PACKET, rng.randrange(over, 3 * over)))
                return nonzero(rng.randbytes(n)) + b"\x00"
            if r < 0.5:  # decodes to up to MAX_PACKET bytes (a CRC error) or more (oversize)
                # MAX_PACKET..MAX_ENCODED bytes of 0x01: one zero fewer each
                return b"\x01" * rng.randrange(proto.MAX_PACKET, proto.MAX_ENCODED + 1) + b"\x00"
            # a CRC-good packet longer than MAX_PACKET bytes
            body = (bytes((1, rng.choice(list(HOST_LEN)), self.seq()))
                    + rng.randbytes(rng.randrange(proto.MAX_PAYLOAD + 1, proto.MAX_PAYLOAD + 200)))
            pk = body + binascii.crc_hqx(body, 0xFFFF).to_bytes(2, "little")
            return proto.cobs_encode(pk) + b"\x00"
        if kind == "max_size":  # exactly MAX_PACKET-byte packets (the longest valid frame): refused by type/length
            type_ = rng.choice((0x01, 0x02, 0x10, 0x11, 0x33, 0x9F))
            payload = rng.randbytes(proto.MAX_PAYLOAD) if rng.random() < 0.5 else bytes(proto.MAX_PAYLOAD)
            return frame(type_, self.seq(), payload)
        if kind == "cobs_bad":
            r = rng.random()
            if r < 0.4:  # code announces more bytes than follow
                n = rng.randrange(0, 30)
                return bytes((n + 2 + rng.randrange(0, 50),)) + nonzero(rng.randbytes(n)) + b"\x00"
            # non-canonical: a final full block (code 0xFF, 254 bytes) followed by an empty one
            return b"\xff" + nonzero(rng.randbytes(254)) + b"\x01\x00"
        # random bytes, zeros included
        return rng.randbytes(rng.randrange(1, 120))


# --- the model ---------------------------------------------------------------------------
LINK = ("frames_ok", "cobs_errors", "crc_errors", "short_frames", "oversize_frames")
MESSAGE = ("version_errors", "unknown_type", "bad_length", "bad_value", "bad_mode")
COMPARED = LINK + MESSAGE


class Mismatch(AssertionError):
    pass


@dataclass
class SentPacket:
    version: int
    type: int
    seq: int
    payload: bytes
    python_error: str | None
    link: tuple  # the model decoder's link counters right after this packet
    end: int = 0  # offset of its delimiter in the session's byte stream


def is_estop(p: SentPacket) -> bool:
    """What the firmware's ESTOP lookahead acts on (firmware.cpp is_estop)."""
    return p.version == proto.VERSION and p.type == T.ESTOP and len(p.payload) == 0


# The firmware acts on an ESTOP as soon as its bytes are read into its input ring
# (firmware.cpp kPendingSize), before the frames ahead of it are handled (protocol.md
# section 9): a frame handled while an ESTOP lies at most this many bytes further on may see
# mode ESTOP.
FIRMWARE_PENDING_BYTES = 2048  # firmware.cpp kPendingSize
ESTOP_LOOKAHEAD_BYTES = FIRMWARE_PENDING_BYTES + proto.MAX_FRAME


@dataclass
class FuzzReport:
    frames: int = 0
    batches: int = 0
    bytes_out: int = 0
    bytes_in: int = 0
    seconds: float = 0.0
    packets_decoded: int = 0
    kinds: dict = field(default_factory=dict)
    replies: dict = field(default_factory=dict)
    faults_compared: int = 0
    final_faults: dict = field(default_factory=dict)
    python_vs_firmware: dict = field(default_factory=dict)
    violations: list = field(default_factory=list)
    violation_count: int = 0
    logs: list = field(default_factory=list)
    watchdog_commands: int = 0
    self_stops: int = 0
    early_estops: int = 0  # ESTOPs acted on before the frames ahead of them (seen in the replies)
    refusals: dict = field(default_factory=dict)  # "MEASUREMENT.flags" -> bad_value refusals the model expected
    reply_link_errors: dict = field(default_factory=dict)
    mismatch: str | None = None
    exit_status: int | None = None
    sanitizer: str | None = None
    target: str = ""

    @property
    def frames_per_s(self) -> float:
        return self.frames / self.seconds if self.seconds > 0 else 0.0

    def ok(self) -> bool:
        return (self.mismatch is None and self.violation_count == 0 and self.sanitizer is None
                and self.exit_status in (0, None) and not any(self.reply_link_errors.values()))

    def summary(self) -> str:
        lines = [f"stream fuzz on {self.target}: {self.frames} frames in {self.batches} batches, "
                 f"{self.bytes_out} bytes out, {self.bytes_in} bytes in, {self.seconds:.1f} s, "
                 f"{self.frames_per_s:.0f} frames/s",
                 f"  packets decoded {self.packets_decoded}, FAULTS compared {self.faults_compared}",
                 f"  final counters {self.final_faults}",
                 f"  replies {self.replies}",
                 f"  python vs firmware classification differences {self.python_vs_firmware}",
                 f"  watchdog commands {self.watchdog_commands}, self stops {self.self_stops}, "
                 f"ESTOPs acted on early {self.early_estops}, logs {self.logs[:5]}",
                 f"  bad_value refusals by field {self.refusals}",
                 f"  exit status {self.exit_status}, sanitizer {'REPORT' if self.sanitizer else 'clean'}"]
        if self.mismatch:
            lines.append(f"  MISMATCH: {self.mismatch}")
        if self.violation_count:
            lines.append(f"  COMMAND VIOLATIONS: {self.violation_count}, e.g. {self.violations[:5]}")
        if any(self.reply_link_errors.values()):
            lines.append(f"  REPLY STREAM ERRORS: {self.reply_link_errors}")
        if self.sanitizer:
            lines.append(self.sanitizer)
        return "\n".join(lines)


def firmware_class(p: SentPacket) -> str:
    """How the firmware classifies a CRC-good packet (protocol.md sections 4, 5)."""
    if p.version != proto.VERSION:
        return "version_errors"
    if p.type not in HOST_LEN:
        return "unknown_type"
    if len(p.payload) != HOST_LEN[p.type]:
        return "bad_length"
    return "ok"


def _finite(*vals) -> bool:
    return all(math.isfinite(v) for v in vals)


class Replay:
    """The firmware's message rules, walked over the sent packets and the replies together."""

    def __init__(self, report: FuzzReport) -> None:
        self.report = report
        self.mode = proto.Mode.IDLE
        self.configured = False
        from virhc.host.settings import LIMITS

        self.limits: tuple | None = tuple(LIMITS)  # the firmware's defaults before any CONFIGURE
        self.counts = Counter({k: 0 for k in MESSAGE})
        self.ref_last: float | None = None  # time of the newest streamed point the firmware keeps
        self.replies: list = []
        self.pos = 0
        self.estops: list[int] = []  # stream offsets of the ESTOPs of this batch not handled yet
        self.early: set[int] = set()  # ESTOPs the firmware acted on before their turn

    # reply stream
    def _next(self, p: SentPacket, what: str):
        while True:
            if self.pos >= len(self.replies):
                raise Mismatch(f"no reply left for {what} (request type 0x{p.type:02x} seq {p.seq}); "
                               f"the firmware sent fewer replies than the rules ask for")
            r = self.replies[self.pos]
            self.pos += 1
            m = r.message
            name = type(m).__name__ if m is not None else f"undecodable:{r.error}"
            self.report.replies[name] = self.report.replies.get(name, 0) + 1
            if isinstance(m, proto.Log):
                self.report.logs.append((m.level, m.text))
                if m.level == proto.LogLevel.FAULT:
                    raise Mismatch(f"the firmware reported a fault: {m.text!r}")
                continue
            if isinstance(m, proto.Command) and r.seq == 0 and m.flags & proto.CMD_WATCHDOG:
                self.report.watchdog_commands += 1
                self._check_command(m, None)
                if m.mode not in (proto.Mode.STOP, proto.Mode.ESTOP):
                    raise Mismatch(f"watchdog COMMAND in mode {m.mode}")
                self.mode = proto.Mode(m.mode)
                continue
            return r

    def _violation(self, text: str) -> None:
        self.report.violation_count += 1
        if len(self.report.violations) < 50:
            self.report.violations.append(text)

    def _refusal(self, p: SentPacket, field: int) -> None:
        """A bad_value refusal naming ``field`` of the request (counted by field name)."""
        cls = proto.MSG_TYPES[p.type]
        key = f"{cls.TYPE.name}.{cls.LAYOUT[field].name}"
        self.report.refusals[key] = self.report.refusals.get(key, 0) + 1
        self.counts["bad_value"] += 1
        self._expect_error(p, proto.ErrorCode.BAD_VALUE, field)

    def _expect_error(self, p: SentPacket, code: int, field: int | None = proto.NO_FIELD):
        r = self._next(p, f"ERROR {proto.ErrorCode(code).name}")
        m = r.message
        if not isinstance(m, proto.Error) or m.code != code or m.request_type != p.type or m.request_seq != p.seq \
                or r.seq != p.seq or (field is not None and m.field != field):
            raise Mismatch(f"request type 0x{p.type:02x} seq {p.seq} len {len(p.payload)} v{p.version} in "
                           f"{self.mode.name}: expected ERROR {proto.ErrorCode(code).name} field {field}, got "
                           f"{m!r} (seq {r.seq})")
        return m

    def _expect(self, p: SentPacket, cls, check=None):
        r = self._next(p, cls.__name__)
        m = r.message
        if not isinstance(m, cls) or r.seq != p.seq or (check is not None and not check(m)):
            raise Mismatch(f"request type 0x{p.type:02x} seq {p.seq} in {self.mode.name}: expected "
                           f"{cls.__name__}, got {m!r} (seq {r.seq})")
        return m

    def _check_command(self, cmd: proto.Command, tel: proto.Telemetry | None) -> None:
        """protocol.md section 9, 'What the firmware guarantees for any bytes it receives'."""
        where = f"COMMAND tick {cmd.tick} mode {cmd.mode} flags {cmd.flags}"
        if not _finite(*cmd.velocity, *cmd.target):
            self._violation(f"{where}: not finite {cmd.velocity} {cmd.target}")
            return
        if cmd.mode != proto.Mode.RUN and cmd.velocity != (0.0, 0.0):
            self._violation(f"{where}: velocity {cmd.velocity} outside RUN")
        if self.limits is None:
            return
        xr_min, xr_max, r_min, r_max, vx, vr = self.limits
        tol = 1e-9
        if not (xr_min - tol <= cmd.target[0] <= xr_max + tol and r_min - tol <= cmd.target[1] <= r_max + tol):
            self._violation(f"{where}: target {cmd.target} outside the limits {self.limits[:4]}")
        if abs(cmd.velocity[0]) > vx * (1 + 1e-12) or abs(cmd.velocity[1]) > vr * (1 + 1e-12):
            self._violation(f"{where}: |v| {cmd.velocity} over the limits {self.limits[4:]}")
        if tel is None or cmd.flags & proto.CMD_SAFE:
            return
        est = tel.estimate
        if not _finite(*est):
            self._violation(f"TELEMETRY tick {tel.tick}: estimate not finite {est}")
        elif any(abs(v) > WORKSPACE for v in est[:4]) or not est[3] > 0:
            self._violation(f"TELEMETRY tick {tel.tick}: estimate outside the workspace {est[:4]}")

    # the rules
    def step(self, p: SentPacket) -> None:
        cls = firmware_class(p)
        py = p.python_error or "ok"
        if py != cls:
            key = f"type 0x{p.type:02x}: python {py} / firmware {cls}"
            self.report.python_vs_firmware[key] = self.report.python_vs_firmware.get(key, 0) + 1
        if cls == "version_errors":
            self.counts["version_errors"] += 1
            self._expect_error(p, proto.ErrorCode.BAD_VERSION)
        elif cls == "unknown_type":
            self.counts["unknown_type"] += 1
            self._expect_error(p, proto.ErrorCode.UNKNOWN_TYPE)
        elif cls == "bad_length":
            self.counts["bad_length"] += 1
            self._expect_error(p, proto.ErrorCode.BAD_LENGTH)
        elif is_estop(p):
            self._message(p)
            self.estops = [e for e in self.estops if e != p.end]
        else:
            self._message_or_early_estop(p)

    def _early_estop(self, p: SentPacket) -> int | None:
        for e in self.estops:
            if p.end < e <= p.end + ESTOP_LOOKAHEAD_BYTES and e not in self.early:
                return e
        return None

    def _snapshot(self) -> tuple:
        r = self.report
        return (self.mode, self.configured, self.limits, Counter(self.counts), self.ref_last, self.pos,
                r.violation_count, list(r.violations), dict(r.replies), list(r.logs), r.watchdog_commands,
                r.self_stops, r.faults_compared, dict(r.final_faults), dict(r.refusals))

    def _restore(self, snap: tuple) -> None:
        r = self.report
        (self.mode, self.configured, self.limits, self.counts, self.ref_last, self.pos, r.violation_count,
         r.violations, r.replies, r.logs, r.watchdog_commands, r.self_stops, r.faults_compared,
         r.final_faults, r.refusals) = snap

    def _message_or_early_estop(self, p: SentPacket) -> None:
        """The rules in the current mode; if the reply says otherwise and an ESTOP is close ahead,
        the firmware has already acted on it: the rules in ESTOP."""
        e = self._early_estop(p)
        if e is None:
            self._message(p)
            return
        snap = self._snapshot()
        try:
            self._message(p)
        except Mismatch as first:
            self._restore(snap)
            self.mode = proto.Mode.ESTOP
            self.early.add(e)
            self.report.early_estops += 1
            try:
                self._message(p)
            except Mismatch:
                raise first from None

    def _bad_mode(self, p: SentPacket) -> None:
        self.counts["bad_mode"] += 1
        self._expect_error(p, proto.ErrorCode.BAD_MODE)

    def _message(self, p: SentPacket):
        M = proto.Mode
        t = p.type
        if t == T.HELLO:
            self._expect(p, proto.Info, lambda m: m.model_name == "crane" and m.protocol_version == proto.VERSION)
        elif t == T.GET_FAULTS:
            f = self._expect(p, proto.Faults)
            self._compare_faults(p, f)
        elif t == T.CONFIGURE:
            flags = p.payload[1]
            if self.mode in (M.RUN, M.ESTOP):
                self._bad_mode(p)
            elif flags & ~CONFIGURE_FLAGS:
                # Refused for its own ranges, the first bad field in wire order named: flags (1),
                # or controller (0) when a garbage payload has an unknown code there too.
                field, _ = proto.refusal(proto.decode_payload(t, p.payload))
                assert field in (proto.ConfigureField.CONTROLLER, proto.ConfigureField.FLAGS)
                self._refusal(p, field)
            else:  # a CONFIGURE the generator meant to be valid (or an accident): ACK or a refusal naming a field
                r = self._next(p, "ACK or ERROR")
                m = r.message
                if isinstance(m, proto.Ack) and m.acked_type == t and m.acked_seq == p.seq and r.seq == p.seq:
                    cfg = proto.decode_payload(t, p.payload)
                    self.configured = True
                    self.ref_last = None
                    self.limits = tuple(cfg.limits)
                elif isinstance(m, proto.Error) and m.code in (proto.ErrorCode.BAD_VALUE,
                                                               proto.ErrorCode.OVER_CAPACITY) \
                        and m.field < len(proto.Configure.LAYOUT) and m.request_seq == p.seq:
                    self.counts["bad_value"] += 1
                else:
                    raise Mismatch(f"CONFIGURE seq {p.seq} in {self.mode.name}: got {m!r}")
        elif t == T.START:
            if self.mode in (M.RUN, M.ESTOP):
                self._bad_mode(p)
            elif not self.configured:
                self._expect_error(p, proto.ErrorCode.NOT_CONFIGURED)
            else:
                r = self._next(p, "STARTED")
                m = r.message
                if isinstance(m, proto.Started) and r.seq == p.seq:
                    self.mode = M.RUN
                elif isinstance(m, proto.Error) and m.code == proto.ErrorCode.BAD_VALUE and r.seq == p.seq \
                        and m.field < len(proto.Configure.LAYOUT):
                    self.counts["bad_value"] += 1  # a configuration that cannot work, naming the field
                elif not (isinstance(m, proto.Error) and m.code == proto.ErrorCode.SOLVER_FAILED and r.seq == p.seq):
                    raise Mismatch(f"START seq {p.seq} in {self.mode.name}: got {m!r}")
        elif t == T.STOP:
            if self.mode == M.ESTOP:
                self._bad_mode(p)
            else:
                self._expect(p, proto.Ack, lambda m: m.acked_type == t and m.acked_seq == p.seq)
                self.mode = M.STOP
        elif t == T.ESTOP:
            self._expect(p, proto.Ack, lambda m: m.acked_type == t and m.acked_seq == p.seq)
            self.mode = M.ESTOP
        elif t == T.RESET:
            # Refused in RUN, and while the firmware has acted on an ESTOP that is still ahead
            # in its input (a RESET queued before the ESTOP must not undo it).
            if self.mode == M.RUN or any(e in self.early for e in self.estops):
                self._bad_mode(p)
            else:
                self._expect(p, proto.Ack, lambda m: m.acked_type == t and m.acked_seq == p.seq)
                self.mode = M.IDLE
                self.ref_last = None
        elif t == T.MEASUREMENT:
            meas = proto.decode_payload(t, p.payload)
            refused = bool(meas.flags & ~MEASUREMENT_FLAGS)
            if refused:
                # Reserved flag bits (any mode): ERROR bad_value naming flags, then the sample is
                # handled as one flagged missing (q ignored): its COMMAND, and in RUN its
                # TELEMETRY, follow; an unusable tick toward the no-measurement stop.
                self._refusal(p, int(proto.MeasurementField.FLAGS))
            cmd = self._expect(p, proto.Command, lambda m: m.tick == meas.tick)
            if self.mode == M.RUN and cmd.mode == M.STOP and cmd.flags & proto.CMD_FAULT:
                self.report.self_stops += 1  # no usable measurement for watchdog_s: the run stopped itself
                self.mode = M.STOP
            if cmd.mode != self.mode:
                hint = ""
                if self.mode == M.ESTOP and any(e in self.early for e in self.estops):
                    hint = (" (the firmware had already acted on an ESTOP further on in its input, as an earlier "
                            "reply showed, and has left ESTOP without a RESET)")
                got = M(cmd.mode).name if cmd.mode in M._value2member_map_ else cmd.mode
                raise Mismatch(f"MEASUREMENT seq {p.seq}: COMMAND mode {got}, model mode "
                               f"{self.mode.name}{hint}")
            tel = None
            if self.mode == M.RUN:
                # A refused sample is a missing one: the estimator never sees its q.
                tel = self._expect(p, proto.Telemetry, lambda m: m.tick == meas.tick and (
                    not refused or m.measurement_status == proto.MeasurementStatus.MISSING))
            self._check_command(cmd, tel)
        elif t == T.REFERENCE_POINT:
            # protocol.md sections 5 and 10: refused when not finite, time outside [0, 1e6] s, a position
            # outside +-5 m, or not later than the last point kept; RESET and an accepted CONFIGURE forget them.
            # ERROR.field: the first field out of its range in wire order (time 0, y 1), else
            # time (0) for a point not later than the last.
            pt = proto.decode_payload(t, p.payload)
            F = proto.ReferencePointField
            if not 0.0 <= pt.time <= MAX_TIME_S:  # NaN included
                field = F.TIME
            elif not all(abs(v) <= WORKSPACE for v in pt.y):
                field = F.Y
            elif self.ref_last is not None and not pt.time > self.ref_last:
                field = F.TIME
            else:
                field = None
            if field is None:
                self.ref_last = pt.time
            else:
                self._refusal(p, int(field))
        return None

    def _compare_faults(self, p: SentPacket, f: proto.Faults) -> None:
        self.report.faults_compared += 1
        want = dict(zip(LINK, p.link))
        want.update(self.counts)
        got = {k: getattr(f, k) for k in COMPARED}
        self.report.final_faults = got
        if got != want:
            diff = {k: (got[k], want[k]) for k in COMPARED if got[k] != want[k]}
            raise Mismatch(f"FAULTS seq {p.seq} differs from the model (firmware, model): {diff}")


class StreamFuzzer:
    """Drives one device: batches of generated chunks, the model, the replay."""

    def __init__(self, device: Device, seed: int = 0, batch_frames: int = 2000,
                 reply_timeout: float = 30.0, configure_after: float = 0.25, controller: str = "ik") -> None:
        self.device = device
        self.gen = FrameGenerator(seed)
        self.model = proto.FrameDecoder()
        self.reply_decoder = proto.FrameDecoder()
        self.report = FuzzReport(target=device.name)
        self.replay = Replay(self.report)
        self.batch_frames = batch_frames
        self.reply_timeout = reply_timeout
        self.configure_after = configure_after
        self.controller = controller
        self._offset = 0
        self._configured_sent = False
        self._carry: list = []

    def _model_feed(self, data: bytes, out: list) -> None:
        start = 0
        n = len(data)
        while start < n:
            z = data.find(0, start)
            end = n if z < 0 else z + 1
            for pk in self.model.feed(data[start:end]):
                c = self.model.counters
                out.append(SentPacket(pk.version, pk.type, pk.seq, pk.payload, pk.error,
                                      (c.frames_ok, c.cobs_errors, c.crc_errors, c.short_frames,
                                       c.oversize_frames), self._offset + end))
            start = end
        self._offset += n

    def batch(self, frames: int) -> None:
        if not self._configured_sent and self.report.frames >= self.configure_after * self._total:
            # From here on START enters RUN. A batch of its own (no ESTOP close behind it):
            # RESET (never refused before a configuration), CONFIGURE.
            self._configured_sent = True
            self._exchange([msg_frame(proto.Reset(), 1), msg_frame(ik_configure(controller=self.controller), 2)], 0)
        gen = self.gen
        chunks = []
        if gen.allow_mode_changes and gen.rng.random() < 0.15:
            chunks.append(msg_frame(proto.Estop(), gen.seq()))  # first: nothing ahead of it
        chunks.extend(gen.next() for _ in range(frames))
        self._exchange(chunks, frames)

    def _exchange(self, chunks: list, frames: int) -> None:
        """Send ``chunks``, 0x00 and the probe; replay the replies against the model."""
        chunks = chunks + [b"\x00", msg_frame(proto.Hello(), PROBE_HELLO_SEQ),
                           msg_frame(proto.GetFaults(), PROBE_FAULTS_SEQ)]
        data = b"".join(chunks)
        sent: list[SentPacket] = []
        self._model_feed(data, sent)
        self.device.write(data)
        replies = self._collect()
        self.report.frames += frames
        self.report.batches += 1
        self.report.bytes_out += len(data)
        self.report.packets_decoded += len(sent)
        rp = self.replay
        rp.replies, rp.pos = replies, 0
        rp.estops = [p.end for p in sent if is_estop(p)]
        for p in sent:
            rp.step(p)
        while rp.pos < len(replies):  # only LOGs and watchdog commands may be left over
            m = replies[rp.pos].message
            if isinstance(m, proto.Log) or (isinstance(m, proto.Command) and m.flags & proto.CMD_WATCHDOG):
                rp.pos += 1
                continue
            raise Mismatch(f"{len(replies) - rp.pos} replies more than the rules ask for, the first {m!r}")

    def _collect(self) -> list:
        """The replies up to and including the probe's INFO + FAULTS; later ones are kept for the next batch."""
        replies = self._carry
        self._carry = []
        deadline = time.monotonic() + self.reply_timeout
        scanned = 0
        while True:
            for i in range(max(1, scanned), len(replies)):
                a, b = replies[i - 1], replies[i]
                if b.seq == PROBE_FAULTS_SEQ and isinstance(b.message, proto.Faults) and \
                        a.seq == PROBE_HELLO_SEQ and isinstance(a.message, proto.Info):
                    self._carry = replies[i + 1:]
                    return replies[:i + 1]
            scanned = len(replies)
            if time.monotonic() > deadline:
                alive = self.device.alive()
                raise Mismatch(f"the HELLO / GET_FAULTS probe was not answered within {self.reply_timeout:g} s "
                               f"(target {'running' if alive else 'EXITED'}; {len(replies)} replies this batch)")
            data = self.device.take(0.05)
            if data:
                replies.extend(self.reply_decoder.feed(data))
            elif not self.device.alive():
                raise Mismatch("the target exited")

    def run(self, total_frames: int) -> FuzzReport:
        self._total = total_frames
        t0 = time.monotonic()
        try:
            while self.report.frames < total_frames:
                self.batch(min(self.batch_frames, total_frames - self.report.frames))
        except Mismatch as e:
            self.report.mismatch = str(e)
        except OSError as e:  # the link broke: the target exited (its stderr says why)
            self.report.mismatch = f"the link to the target failed ({e}); target {'running' if self.device.alive() else 'EXITED'}"
        finally:
            self.report.seconds = time.monotonic() - t0
            self.report.kinds = dict(self.gen.counts)
            self.report.bytes_in = self.device.bytes_in
            c = self.reply_decoder.counters
            self.report.reply_link_errors = {k: getattr(c, k) for k in LINK[1:]}
        if self.report.mismatch is None and not self._configured_sent:
            self.report.mismatch = "the run ended before the configured phase"
        elif self.report.mismatch is None and not self.replay.configured:
            self.report.mismatch = f"the {self.controller} CONFIGURE was not accepted: the RUN phase did not happen"
        return self.report


def fuzz(target: str | Device, frames: int, seed: int = 0, batch_frames: int = 2000,
         reply_timeout: float = 30.0, controller: str = "ik") -> FuzzReport:
    """Open ``target`` (or use a Device), fuzz ``frames`` frames, close it; the report."""
    device = open_device(target) if isinstance(target, str) else target
    report = None
    try:
        report = StreamFuzzer(device, seed=seed, batch_frames=batch_frames, reply_timeout=reply_timeout,
                              controller=controller).run(frames)
    finally:
        status, stderr = device.close()
        if report is not None:
            report.target = target if isinstance(target, str) else device.name
            report.exit_status = status
            report.sanitizer = sanitizer_report(stderr)
    return report


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=1_000_000)
    ap.add_argument("--target", choices=("host", "asan", "qemu"), default="asan")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--batch", type=int, default=2000, help="frames per batch (checked after each)")
    ap.add_argument("--controller", default="ik", choices=("ik", "lqr", "rhc", "full-ff", "full-fb"),
                    help="what runs while the fuzzer is in RUN (default ik: cheap)")
    ap.add_argument("--json", type=Path, help="write the report as JSON")
    args = ap.parse_args(argv)
    try:
        report = fuzz(args.target, args.frames, args.seed, args.batch,
                      reply_timeout=120.0 if args.target == "qemu" else 30.0, controller=args.controller)
    except FileNotFoundError as e:
        print(f"stream_fuzz: {e}", file=sys.stderr)
        return 2
    print(report.summary())
    if args.json:
        d = dict(report.__dict__, frames_per_s=report.frames_per_s, ok=report.ok())
        args.json.write_text(json.dumps(d, indent=1, default=str))
    return 0 if report.ok() else 1


if __name__ == "__main__":
    sys.exit(main())
