"""The host side of the virhc serial protocol (v1): framing, CRC, COBS and every message.

The normative description is ``runtime/protocol.md``; the firmware's codec is
``runtime/protocol/`` (C++). Both are checked against ``runtime/protocol/protocol_vectors.txt``,
which ``python -m host.protocol_vectors`` writes from this module.

Conventions of this module:

* Messages are dataclasses with the field names of the C++ structs. Integer fields are
  ``int``; ``char[N]`` fields are ``str`` (ASCII). Array fields are **tuples of float** when
  decoded; on encode any 1-D sequence of the right length is accepted (tuple, list, NumPy
  array).
* Encoding validates what the wire cannot carry (wrong array length, integer out of the
  field's range, non-ASCII or too long text, non-numbers) and raises ``ValueError`` naming
  ``Class.field``. NaN and infinities are encoded as they are: the firmware rejects them.
* Decoding checks lengths only. A CRC-good packet that cannot be decoded is still returned
  by :class:`FrameDecoder`, with ``Packet.error`` set to the name of the FAULTS counter it
  belongs to (``"version_errors"``, ``"unknown_type"`` or ``"bad_length"``) and
  ``Packet.message`` = None, so a caller counts it with ``counts[packet.error] += 1``.
  :func:`decode_packet` raises :class:`ProtocolError` whose ``kind`` is such a counter name.
"""
from __future__ import annotations

import dataclasses
import enum
import operator
import struct
from dataclasses import dataclass
from typing import Any, ClassVar, Iterable, Union

import numpy as np

# --- sizes -------------------------------------------------------------------------------
VERSION = 1
HEADER_SIZE = 3  # version, type, seq
CRC_SIZE = 2
MIN_PACKET = HEADER_SIZE + CRC_SIZE
MAX_PACKET = 512
MAX_PAYLOAD = MAX_PACKET - MIN_PACKET  # 507


def cobs_max_encoded(n: int) -> int:
    """Worst-case COBS size of ``n`` bytes (one code byte per started 254-byte run)."""
    return n + n // 254 + 1


MAX_ENCODED = cobs_max_encoded(MAX_PACKET)  # 515: longest frame before its delimiter
MAX_FRAME = MAX_ENCODED + 1  # 516 with the 0x00 delimiter

NQ, NX, NU = 4, 8, 2  # fixed by protocol v1 (crane: xm, ym, xr, r)
NUM_LIMITS, NUM_REFERENCE = 6, 5
LOG_MAX_TEXT = 120
NO_FIELD = 255


# --- identifiers ------------------------------------------------------------------------
class MsgType(enum.IntEnum):
    """Message type byte: host -> device 0x01..0x3F, device -> host 0x80..0xFF."""

    HELLO = 0x01
    CONFIGURE = 0x02
    START = 0x03
    STOP = 0x04
    ESTOP = 0x05
    GET_FAULTS = 0x06
    RESET = 0x07
    MEASUREMENT = 0x10
    REFERENCE_POINT = 0x11
    ACK = 0x80
    INFO = 0x81
    STARTED = 0x83
    COMMAND = 0x90
    TELEMETRY = 0x91
    FAULTS = 0x92
    LOG = 0x9F
    ERROR = 0xEE


class ErrorCode(enum.IntEnum):
    """ERROR.code values."""

    BAD_LENGTH = 1
    UNKNOWN_TYPE = 2
    BAD_VERSION = 3
    BAD_VALUE = 4
    BAD_MODE = 5
    NOT_CONFIGURED = 6
    SOLVER_FAILED = 7
    OVER_CAPACITY = 8


class Controller(enum.IntEnum):
    IK = 0
    LQR = 1
    RHC = 2
    FULL_FF = 3
    FULL_FB = 4


class Mode(enum.IntEnum):
    IDLE = 0
    RUN = 1
    STOP = 2
    ESTOP = 3


class SolverStatus(enum.IntEnum):
    NONE = 0
    CONVERGED = 1
    BUDGET = 2
    FALLBACK = 3
    FAILED = 4


class MeasurementStatus(enum.IntEnum):
    FUSED = 0
    MISSING = 1
    REJECTED = 2
    RESYNCED = 3  # the filter restarted around the measurement (consistent disagreement, or a lost estimate)


class StopReason(enum.IntEnum):
    """FAULTS.stop_reason: why the last run left RUN."""

    NONE = 0
    STOP = 1  # the host sent STOP
    ESTOP = 2
    WATCHDOG = 3  # measurements stopped arriving for watchdog_s
    NO_MEASUREMENT = 4  # no usable (plausible) measurement for watchdog_s


class LogLevel(enum.IntEnum):
    INFO = 0
    WARNING = 1
    FAULT = 2


class ConfigureField(enum.IntEnum):
    """Index of each CONFIGURE field in wire order (what ERROR.field names)."""

    CONTROLLER = 0
    FLAGS = 1
    HORIZON = 2
    MAX_ITERATIONS = 3
    RATE_HZ = 4
    BUDGET_US = 5
    TOLERANCE = 6
    DURATION_S = 7
    Q_DIAG = 8
    R_DIAG = 9
    P_DIAG = 10
    LIMITS = 11
    REFERENCE = 12
    MEAS_STD = 13
    PROC_STD = 14
    WATCHDOG_S = 15


CFG_COLD_START = 0x01
CFG_STREAMED_REFERENCE = 0x02
MEAS_VALID = 0x01
CMD_CLAMPED = 0x01
CMD_WATCHDOG = 0x02
CMD_SAFE = 0x04
CMD_FAULT = 0x08


# --- CRC-16/CCITT-FALSE -----------------------------------------------------------------
def _crc_table() -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if crc & 0x8000 else (crc << 1)
        table.append(crc & 0xFFFF)
    return tuple(table)


_CRC_TABLE = _crc_table()


def crc16(data: bytes, crc: int = 0xFFFF) -> int:
    """CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, xorout 0)."""
    for b in data:
        crc = ((crc << 8) & 0xFFFF) ^ _CRC_TABLE[(crc >> 8) ^ b]
    return crc


# --- COBS -------------------------------------------------------------------------------
def cobs_encode(data: bytes) -> bytes:
    """Canonical COBS: no 0x00 in the output; no empty block after a final 0xFF block.

    Mirrors ``virhc::proto::CobsEncoder``: a block's code byte is reserved when the block
    opens and written when it closes (at a zero, after 254 data bytes, or at the end).
    """
    out = bytearray(b"\x00")  # code byte of the first block
    code_pos, code, is_open = 0, 1, True
    for b in data:
        if not is_open:  # the previous block was full (0xFF): start a new one
            code_pos, code, is_open = len(out), 1, True
            out.append(0)
        if b == 0:  # the zero is implied by ending the block here
            out[code_pos] = code
            code_pos, code = len(out), 1
            out.append(0)
            continue
        out.append(b)
        code += 1
        if code == 0xFF:
            out[code_pos] = code
            is_open = False
    if is_open:
        out[code_pos] = code
    return bytes(out)


def cobs_decode(frame: bytes) -> bytes:
    """Decode one COBS frame (no delimiter); ``ValueError`` unless it is canonical COBS."""
    if not frame:
        raise ValueError("COBS: empty frame")
    out = bytearray()
    i, n = 0, len(frame)
    prev_code = 0
    while i < n:
        code = frame[i]
        i += 1
        if code == 0:
            raise ValueError(f"COBS: 0x00 at offset {i - 1}")
        if code == 1 and i == n and prev_code == 0xFF:
            raise ValueError("COBS: non-canonical empty block after a full block")
        end = i + code - 1
        if end > n:
            raise ValueError(f"COBS: code 0x{code:02x} at offset {i - 1} runs past the end")
        block = frame[i:end]
        if 0 in block:
            raise ValueError(f"COBS: 0x00 inside the block at offset {i - 1}")
        out += block
        i = end
        if code != 0xFF and i < n:
            out.append(0)
        prev_code = code
    return bytes(out)


# --- message layouts --------------------------------------------------------------------
@dataclass(frozen=True)
class FieldSpec:
    """One field of a payload: ``kind`` is u8/u16/u32/u64/f64/char, ``count`` the array
    length (1 = scalar) or for char the byte count; ``doc`` goes into protocol.md."""

    name: str
    kind: str
    count: int = 1
    doc: str = ""
    array: bool = False

    @property
    def size(self) -> int:
        return _KIND_SIZE[self.kind] * self.count

    @property
    def type_name(self) -> str:
        if self.kind == "char":
            return f"char[{self.count}]"
        return f"{self.kind}[{self.count}]" if self.array else self.kind


_KIND_SIZE = {"u8": 1, "u16": 2, "u32": 4, "u64": 8, "f64": 8, "char": 1}
_KIND_FMT = {"u8": "B", "u16": "H", "u32": "I", "u64": "Q", "f64": "d"}
_KIND_BITS = {"u8": 8, "u16": 16, "u32": 32, "u64": 64}


def _f(name: str, kind: str, doc: str = "") -> FieldSpec:
    return FieldSpec(name, kind, 1, doc)


def _a(name: str, count: int, doc: str = "") -> FieldSpec:
    return FieldSpec(name, "f64", count, doc, array=True)


def _c(name: str, count: int, doc: str = "") -> FieldSpec:
    return FieldSpec(name, "char", count, doc)


Floats = tuple[float, ...]


def _zeros(n: int) -> Floats:
    return (0.0,) * n


@dataclass
class Hello:
    """HELLO: asks the device for INFO."""

    TYPE: ClassVar[MsgType] = MsgType.HELLO
    LAYOUT: ClassVar[tuple[FieldSpec, ...]] = ()


@dataclass
class Start:
    """START: IDLE/STOP -> RUN; answered by STARTED (or ERROR)."""

    TYPE: ClassVar[MsgType] = MsgType.START
    LAYOUT: ClassVar[tuple[FieldSpec, ...]] = ()


@dataclass
class Stop:
    """STOP: RUN -> STOP; answered by ACK."""

    TYPE: ClassVar[MsgType] = MsgType.STOP
    LAYOUT: ClassVar[tuple[FieldSpec, ...]] = ()


@dataclass
class Estop:
    """ESTOP: any mode -> ESTOP (latched); answered by ACK."""

    TYPE: ClassVar[MsgType] = MsgType.ESTOP
    LAYOUT: ClassVar[tuple[FieldSpec, ...]] = ()


@dataclass
class GetFaults:
    """GET_FAULTS: answered by FAULTS."""

    TYPE: ClassVar[MsgType] = MsgType.GET_FAULTS
    LAYOUT: ClassVar[tuple[FieldSpec, ...]] = ()


@dataclass
class Reset:
    """RESET: ESTOP/STOP -> IDLE; answered by ACK."""

    TYPE: ClassVar[MsgType] = MsgType.RESET
    LAYOUT: ClassVar[tuple[FieldSpec, ...]] = ()


@dataclass
class Info:
    """INFO: reply to HELLO."""

    TYPE: ClassVar[MsgType] = MsgType.INFO
    LAYOUT: ClassVar[tuple[FieldSpec, ...]] = (
        _f("protocol_version", "u8", "protocol version of the firmware (1)"),
        _f("generator_version", "u16", "CRANE_GENERATOR_VERSION of the generated C"),
        _c("model_name", 16, "model name, NUL-padded ASCII (\"crane\")"),
        _f("model_hash", "u64", "CRANE_MODEL_HASH_U64 of the symbolic model"),
        _f("nq", "u8", "configurations (4)"),
        _f("nx", "u8", "states (8)"),
        _f("nu", "u8", "inputs (2)"),
        _f("horizon_capacity", "u16", "largest RHC horizon N the firmware holds (steps)"),
        _f("target", "u8", "0 = host POSIX build, 1 = board build"),
    )
    protocol_version: int = VERSION
    generator_version: int = 0
    model_name: str = ""
    model_hash: int = 0
    nq: int = NQ
    nx: int = NX
    nu: int = NU
    horizon_capacity: int = 0
    target: int = 0


@dataclass
class Configure:
    """CONFIGURE: everything a run needs; answered by ACK or ERROR."""

    TYPE: ClassVar[MsgType] = MsgType.CONFIGURE
    LAYOUT: ClassVar[tuple[FieldSpec, ...]] = (
        _f("controller", "u8", "0 ik, 1 lqr, 2 rhc, 3 full_ff, 4 full_fb"),
        _f("flags", "u8", "bit0 cold_start (RHC guess = roll-out of the reference inputs "
           "instead of the shifted previous solution), bit1 streamed_reference (use "
           "REFERENCE_POINT instead of the built-in superellipse); other bits 0"),
        _f("horizon", "u16", "RHC window N (steps)"),
        _f("max_iterations", "u16", "optimizer iteration cap per tick, 0 = no cap"),
        _f("rate_hz", "f64", "control rate (Hz)"),
        _f("budget_us", "u32", "optimizer time budget per tick, counted from the MEASUREMENT's arrival (us); "
           "0 = 80 % of the period"),
        _f("tolerance", "f64", "RHC stops when abs(dcost) < tolerance"),
        _f("duration_s", "f64", "length of the run / of the full-horizon trajectory (s)"),
        _a("q_diag", NX, "state cost weights, diagonal (state order xm, ym, xr, r, p_xm, "
           "p_ym, v_xr, v_r)"),
        _a("r_diag", NU, "input cost weights, diagonal (xr, r)"),
        _a("p_diag", NX, "terminal cost weights, diagonal"),
        _a("limits", NUM_LIMITS, "xr_min, xr_max, r_min, r_max (m), v_xr_max, v_r_max (m/s)"),
        _a("reference", NUM_REFERENCE, "superellipse rx, ry (m), n, tper (s), r0 (m)"),
        _a("meas_std", NQ, "EKF measurement noise std of xm, ym, xr, r (m)"),
        _a("proc_std", NX, "EKF process noise std per state and step, in the state's units (m for "
           "xm, ym, xr, r; kg m/s for p_xm, p_ym; m/s for v_xr, v_r)"),
        _f("watchdog_s", "f64", "measurement silence that trips the watchdog (s)"),
    )
    controller: int = 0
    flags: int = 0
    horizon: int = 0
    max_iterations: int = 0
    rate_hz: float = 0.0
    budget_us: int = 0
    tolerance: float = 0.0
    duration_s: float = 0.0
    q_diag: Floats = _zeros(NX)
    r_diag: Floats = _zeros(NU)
    p_diag: Floats = _zeros(NX)
    limits: Floats = _zeros(NUM_LIMITS)
    reference: Floats = _zeros(NUM_REFERENCE)
    meas_std: Floats = _zeros(NQ)
    proc_std: Floats = _zeros(NX)
    watchdog_s: float = 0.0


@dataclass
class Started:
    """STARTED: reply to START once the controller is ready."""

    TYPE: ClassVar[MsgType] = MsgType.STARTED
    LAYOUT: ClassVar[tuple[FieldSpec, ...]] = (
        _f("controller", "u8", "the controller that is now running"),
        _f("status", "u8", "0 ok, else a solver status code (see TELEMETRY)"),
        _f("iterations", "u16", "optimizer iterations spent preparing"),
        _f("cost", "f64", "cost of the prepared trajectory"),
        _f("dcost", "f64", "last cost change of that optimization"),
        _f("compute_us", "u32", "time spent preparing (us), e.g. the full-horizon optimization"),
    )
    controller: int = 0
    status: int = 0
    iterations: int = 0
    cost: float = 0.0
    dcost: float = 0.0
    compute_us: int = 0


@dataclass
class Ack:
    """ACK: a request without a specific reply was accepted."""

    TYPE: ClassVar[MsgType] = MsgType.ACK
    LAYOUT: ClassVar[tuple[FieldSpec, ...]] = (
        _f("acked_type", "u8", "type of the accepted request"),
        _f("acked_seq", "u8", "seq of the accepted request"),
    )
    acked_type: int = 0
    acked_seq: int = 0


@dataclass
class Measurement:
    """MEASUREMENT: one sensor sample per control tick."""

    TYPE: ClassVar[MsgType] = MsgType.MEASUREMENT
    LAYOUT: ClassVar[tuple[FieldSpec, ...]] = (
        _f("tick", "u32", "control tick number"),
        _f("time", "f64", "sample time (s)"),
        _f("flags", "u8", "bit0 valid; 0 = measurement missing this tick (predict only)"),
        _a("q", NQ, "xm, ym, xr, r (m)"),
    )
    tick: int = 0
    time: float = 0.0
    flags: int = 0
    q: Floats = _zeros(NQ)


@dataclass
class ReferencePoint:
    """REFERENCE_POINT: one sample of a streamed reference."""

    TYPE: ClassVar[MsgType] = MsgType.REFERENCE_POINT
    LAYOUT: ClassVar[tuple[FieldSpec, ...]] = (
        _f("time", "f64", "time of the sample (s)"),
        _f("xm", "f64", "reference payload x (m)"),
        _f("ym", "f64", "reference payload y (m)"),
    )
    time: float = 0.0
    xm: float = 0.0
    ym: float = 0.0


@dataclass
class Command:
    """COMMAND: the velocity command for one tick."""

    TYPE: ClassVar[MsgType] = MsgType.COMMAND
    LAYOUT: ClassVar[tuple[FieldSpec, ...]] = (
        _f("tick", "u32", "tick of the MEASUREMENT this answers"),
        _f("mode", "u8", "0 idle, 1 run, 2 stop, 3 estop"),
        _f("flags", "u8", "bit0 clamped by limits, bit1 watchdog (measurements stopped), "
           "bit2 safe command (no estimate or the solver failed), bit3 this command stopped the run "
           "for a fault (FAULTS.stop_reason)"),
        _a("velocity", NU, "v_xr, v_r (m/s)"),
        _a("target", NU, "xr, r expected at the next tick (m)"),
    )
    tick: int = 0
    mode: int = 0
    flags: int = 0
    velocity: Floats = _zeros(NU)
    target: Floats = _zeros(NU)


@dataclass
class Telemetry:
    """TELEMETRY: what the controller did this tick (sent after the COMMAND)."""

    TYPE: ClassVar[MsgType] = MsgType.TELEMETRY
    LAYOUT: ClassVar[tuple[FieldSpec, ...]] = (
        _f("tick", "u32", "tick of the MEASUREMENT this reports on"),
        _a("estimate", NX, "EKF state estimate (xm, ym, xr, r, p_xm, p_ym, v_xr, v_r)"),
        _f("iterations", "u16", "optimizer iterations this tick"),
        _f("cost", "f64", "cost after the iterations"),
        _f("dcost", "f64", "last cost change"),
        _f("solver_status", "u8", "0 none/not run, 1 converged, 2 budget, 3 fallback, 4 failed"),
        _f("measurement_status", "u8", "0 fused, 1 missing/predicted, 2 rejected, 3 resynced"),
        _f("compute_us", "u32", "optimizer time this tick (us)"),
        _f("tick_us", "u32", "whole handling time of this measurement (us)"),
        _f("budget_us", "u32", "budget that applied (us)"),
        _f("deadline_missed", "u8", "1 if tick_us exceeded the period"),
    )
    tick: int = 0
    estimate: Floats = _zeros(NX)
    iterations: int = 0
    cost: float = 0.0
    dcost: float = 0.0
    solver_status: int = 0
    measurement_status: int = 0
    compute_us: int = 0
    tick_us: int = 0
    budget_us: int = 0
    deadline_missed: int = 0


FAULT_COUNTERS: tuple[tuple[str, str], ...] = (
    ("frames_ok", "CRC-good packets received"),
    ("cobs_errors", "frames that are not canonical COBS"),
    ("crc_errors", "packets with a CRC mismatch"),
    ("short_frames", "packets shorter than 5 bytes"),
    ("oversize_frames", "frames over 515 COBS bytes or packets over 512 bytes"),
    ("version_errors", "CRC-good packets with version != 1"),
    ("unknown_type", "CRC-good packets with a type the firmware does not accept"),
    ("bad_length", "requests with a payload length wrong for the type"),
    ("bad_value", "requests refused with bad_value or over_capacity"),
    ("bad_mode", "requests refused with bad_mode"),
    ("rejected_measurements", "measurements rejected (TELEMETRY measurement_status 2)"),
    ("missing_measurements", "measurements flagged missing (predict only)"),
    ("watchdog_trips", "times the measurement watchdog fired"),
    ("vi_failures", "VI steps whose Newton solve failed"),
    ("solver_failures", "optimizer runs that failed (a safe command was sent)"),
    ("deadline_misses", "ticks whose handling exceeded the period"),
    ("reference_overflow", "reference points dropped because the buffer was full"),
    ("stack_high_water_bytes", "deepest stack use seen (bytes; 0 = unknown)"),
    ("stack_size_bytes", "stack size (bytes; 0 = unknown)"),
    ("estimator_resets", "estimates re-initialized from a plausible measurement after being lost"),
    ("nonfinite_faults", "non-finite estimates or predictions caught (a safe command was sent)"),
    ("stop_reason", "why the last run left RUN (StopReason)"),
    ("input_gap_max_us", "longest time the busy firmware did not look at its input (us)"),
)


@dataclass
class Faults:
    """FAULTS: reply to GET_FAULTS; all counters since power-up."""

    TYPE: ClassVar[MsgType] = MsgType.FAULTS
    LAYOUT: ClassVar[tuple[FieldSpec, ...]] = tuple(_f(n, "u32", d) for n, d in FAULT_COUNTERS)
    frames_ok: int = 0
    cobs_errors: int = 0
    crc_errors: int = 0
    short_frames: int = 0
    oversize_frames: int = 0
    version_errors: int = 0
    unknown_type: int = 0
    bad_length: int = 0
    bad_value: int = 0
    bad_mode: int = 0
    rejected_measurements: int = 0
    missing_measurements: int = 0
    watchdog_trips: int = 0
    vi_failures: int = 0
    solver_failures: int = 0
    deadline_misses: int = 0
    reference_overflow: int = 0
    stack_high_water_bytes: int = 0
    stack_size_bytes: int = 0
    estimator_resets: int = 0
    nonfinite_faults: int = 0
    stop_reason: int = 0
    input_gap_max_us: int = 0


@dataclass
class Log:
    """LOG: one line of text from the device (seq 0). Variable length."""

    TYPE: ClassVar[MsgType] = MsgType.LOG
    # text is variable: its layout entry documents the maximum.
    LAYOUT: ClassVar[tuple[FieldSpec, ...]] = (
        _f("level", "u8", "0 info, 1 warning, 2 fault"),
        _c("text", LOG_MAX_TEXT, "ASCII, 0..120 bytes = payload length - 1; no NUL needed "
           "(a receiver stops at the first NUL if there is one)"),
    )
    level: int = 0
    text: str = ""


@dataclass
class Error:
    """ERROR: a request was refused."""

    TYPE: ClassVar[MsgType] = MsgType.ERROR
    LAYOUT: ClassVar[tuple[FieldSpec, ...]] = (
        _f("request_type", "u8", "type of the refused request"),
        _f("request_seq", "u8", "seq of the refused request"),
        _f("code", "u8", "error code (table below)"),
        _f("field", "u8", "for bad_value/over_capacity: CONFIGURE field index, else 255"),
        _c("message", 48, "short fixed text naming what was wrong, NUL-padded ASCII"),
    )
    request_type: int = 0
    request_seq: int = 0
    code: int = 0
    field: int = NO_FIELD
    message: str = ""


Message = Union[Hello, Info, Configure, Start, Started, Stop, Estop, GetFaults, Reset, Ack,
                Measurement, ReferencePoint, Command, Telemetry, Faults, Log, Error]

MESSAGE_CLASSES: tuple[type, ...] = (
    Hello, Info, Configure, Start, Started, Stop, Estop, GetFaults, Reset, Ack,
    Measurement, ReferencePoint, Command, Telemetry, Faults, Log, Error)

#: type byte -> message dataclass
MSG_TYPES: dict[int, type] = {int(cls.TYPE): cls for cls in MESSAGE_CLASSES}
#: catalog name ("CONFIGURE") -> message dataclass
MSG_NAMES: dict[str, type] = {cls.TYPE.name: cls for cls in MESSAGE_CLASSES}


def payload_size(cls: type) -> int:
    """Payload size of a fixed-size message (for LOG: the maximum, 121)."""
    return sum(spec.size for spec in cls.LAYOUT)


def _check_layouts() -> None:
    # The dataclass fields and the wire layout must name the same fields in the same order.
    for cls in MESSAGE_CLASSES:
        names = [f.name for f in dataclasses.fields(cls)]
        if names != [spec.name for spec in cls.LAYOUT]:
            raise AssertionError(f"{cls.__name__}: dataclass fields {names} != layout")
        if payload_size(cls) > MAX_PAYLOAD:
            raise AssertionError(f"{cls.__name__}: payload too large")


_check_layouts()

_STRUCTS: dict[type, struct.Struct] = {
    cls: struct.Struct("<" + "".join(
        f"{spec.count}s" if spec.kind == "char" else f"{spec.count}{_KIND_FMT[spec.kind]}"
        for spec in cls.LAYOUT))
    for cls in MESSAGE_CLASSES if cls is not Log
}


# --- validation --------------------------------------------------------------------------
def _int(where: str, value: Any, bits: int) -> int:
    if isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{where}: expected an integer, got a bool")
    try:
        v = operator.index(value)
    except TypeError:
        raise ValueError(f"{where}: expected an integer, got {type(value).__name__}") from None
    if not 0 <= v < (1 << bits):
        raise ValueError(f"{where}: {v} out of range for u{bits} [0, {(1 << bits) - 1}]")
    return v


def _float(where: str, value: Any) -> float:
    if isinstance(value, (str, bytes)):
        raise ValueError(f"{where}: expected a number, got {type(value).__name__}")
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{where}: expected a number, got {type(value).__name__}") from None


def _floats(where: str, value: Any, count: int) -> list[float]:
    if isinstance(value, (str, bytes)):
        raise ValueError(f"{where}: expected {count} numbers, got {type(value).__name__}")
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{where}: expected {count} numbers") from None
    if arr.shape != (count,):
        raise ValueError(f"{where}: expected {count} values, got shape {arr.shape}")
    return [float(v) for v in arr]


def _text(where: str, value: Any, max_len: int) -> bytes:
    if not isinstance(value, str):
        raise ValueError(f"{where}: expected a str, got {type(value).__name__}")
    try:
        raw = value.encode("ascii")
    except UnicodeEncodeError:
        raise ValueError(f"{where}: not ASCII: {value!r}") from None
    if b"\x00" in raw:
        raise ValueError(f"{where}: contains NUL")
    if len(raw) > max_len:
        raise ValueError(f"{where}: {len(raw)} bytes, at most {max_len}")
    return raw


def _wire_values(msg: Any) -> list[Any]:
    cls = type(msg)
    out: list[Any] = []
    for spec in cls.LAYOUT:
        where = f"{cls.__name__}.{spec.name}"
        value = getattr(msg, spec.name)
        if spec.kind == "char":
            out.append(_text(where, value, spec.count))
        elif spec.array:
            out.extend(_floats(where, value, spec.count))
        elif spec.kind == "f64":
            out.append(_float(where, value))
        else:
            out.append(_int(where, value, _KIND_BITS[spec.kind]))
    return out


# --- payloads ----------------------------------------------------------------------------
class ProtocolError(ValueError):
    """A packet that cannot be used; ``kind`` names the counter it belongs to:
    short_frames, oversize_frames, crc_errors (link level), or version_errors,
    unknown_type, bad_length (message level)."""

    def __init__(self, kind: str, message: str) -> None:
        super().__init__(message)
        self.kind = kind


def encode_payload(msg: Any) -> bytes:
    """The payload bytes of a message dataclass (validated; ``ValueError`` names the field)."""
    cls = type(msg)
    if cls not in MSG_TYPES.values():
        raise ValueError(f"not a protocol message: {cls.__name__}")
    values = _wire_values(msg)
    if cls is Log:
        return bytes([values[0]]) + values[1]
    return _STRUCTS[cls].pack(*values)


def _decode_text(raw: bytes) -> str:
    # A receiver stops at the first NUL; bytes that are not ASCII become U+FFFD.
    return raw.split(b"\x00", 1)[0].decode("ascii", errors="replace")


def decode_payload(type_: int, payload: bytes) -> Any:
    """Decode a payload of message type ``type_``; ``ProtocolError`` (unknown_type or
    bad_length) if it cannot be."""
    cls = MSG_TYPES.get(type_)
    if cls is None:
        raise ProtocolError("unknown_type", f"unknown message type 0x{type_:02x}")
    n = len(payload)
    if cls is Log:
        if not 1 <= n <= 1 + LOG_MAX_TEXT:
            raise ProtocolError("bad_length", f"LOG payload is {n} bytes, expected 1..121")
        return Log(level=payload[0], text=_decode_text(bytes(payload[1:])))
    st = _STRUCTS[cls]
    if n != st.size:
        raise ProtocolError("bad_length",
                            f"{cls.TYPE.name} payload is {n} bytes, expected {st.size}")
    flat = st.unpack(bytes(payload))
    kwargs: dict[str, Any] = {}
    i = 0
    for spec in cls.LAYOUT:
        if spec.kind == "char":
            kwargs[spec.name] = _decode_text(flat[i])
            i += 1
        elif spec.array:
            kwargs[spec.name] = tuple(flat[i:i + spec.count])
            i += spec.count
        else:
            kwargs[spec.name] = flat[i]
            i += 1
    return cls(**kwargs)


# --- packets and frames ------------------------------------------------------------------
def encode_packet_raw(type_: int, seq: int, payload: bytes, version: int = VERSION) -> bytes:
    """Header + payload + CRC (unencoded) from raw parts; for tests and tools."""
    _int("version", version, 8)
    _int("type", type_, 8)
    _int("seq", seq, 8)
    if len(payload) > MAX_PAYLOAD:
        raise ValueError(f"payload: {len(payload)} bytes, at most {MAX_PAYLOAD}")
    body = bytes([version, type_, seq]) + bytes(payload)
    return body + crc16(body).to_bytes(2, "little")


def encode_frame_raw(type_: int, seq: int, payload: bytes, version: int = VERSION) -> bytes:
    """COBS(packet) + 0x00 from raw parts; for tests and tools."""
    return cobs_encode(encode_packet_raw(type_, seq, payload, version)) + b"\x00"


def encode_packet(msg: Any, seq: int) -> bytes:
    """The unencoded packet (header, payload, CRC) of a message."""
    payload = encode_payload(msg)
    return encode_packet_raw(int(type(msg).TYPE), _int("seq", seq, 8), payload)


def encode_frame(msg: Any, seq: int) -> bytes:
    """The complete on-wire frame of a message: COBS(packet) followed by 0x00."""
    return cobs_encode(encode_packet(msg, seq)) + b"\x00"


@dataclass(frozen=True)
class Header:
    version: int
    type: int
    seq: int


def _split_packet(packet: bytes) -> tuple[Header, bytes]:
    n = len(packet)
    if n < MIN_PACKET:
        raise ProtocolError("short_frames", f"packet is {n} bytes, at least {MIN_PACKET}")
    if n > MAX_PACKET:
        raise ProtocolError("oversize_frames", f"packet is {n} bytes, at most {MAX_PACKET}")
    body, wire_crc = packet[:-CRC_SIZE], int.from_bytes(packet[-CRC_SIZE:], "little")
    if crc16(body) != wire_crc:
        raise ProtocolError("crc_errors",
                            f"CRC 0x{wire_crc:04x} != computed 0x{crc16(body):04x}")
    return Header(body[0], body[1], body[2]), bytes(body[HEADER_SIZE:])


def decode_packet(packet: bytes) -> tuple[Header, Any]:
    """Check and decode one unencoded packet; ``ProtocolError`` whose ``kind`` is the
    counter to increment if it is not a valid v1 message."""
    header, payload = _split_packet(packet)
    if header.version != VERSION:
        raise ProtocolError("version_errors", f"packet version {header.version}, expected 1")
    return header, decode_payload(header.type, payload)


@dataclass
class Packet:
    """A CRC-good packet from :class:`FrameDecoder`.

    ``message`` is the decoded dataclass, or None when ``error`` names why it could not be
    decoded ("version_errors", "unknown_type" or "bad_length"; ``detail`` says more).
    """

    version: int
    type: int
    seq: int
    payload: bytes
    message: Any = None
    error: str | None = None
    detail: str = ""

    @property
    def ok(self) -> bool:
        return self.error is None

    @property
    def error_code(self) -> ErrorCode | None:
        """The ERROR code a receiver replies with, or None."""
        return _ERROR_CODES.get(self.error) if self.error else None


_ERROR_CODES = {"version_errors": ErrorCode.BAD_VERSION, "unknown_type": ErrorCode.UNKNOWN_TYPE,
                "bad_length": ErrorCode.BAD_LENGTH}


@dataclass
class LinkCounters:
    """Link-level counters; the same names as the C++ struct and the FAULTS fields."""

    frames_ok: int = 0
    cobs_errors: int = 0
    crc_errors: int = 0
    short_frames: int = 0
    oversize_frames: int = 0


class FrameDecoder:
    """Streaming decoder: ``feed`` any chunk of received bytes, get the CRC-good packets.

    Same rules as the firmware's ``virhc::proto::FrameDecoder``: lone delimiters are
    ignored; every discarded byte run increments exactly one counter; a frame longer than
    MAX_ENCODED bytes counts once as oversize and everything up to the next 0x00 is dropped.
    """

    def __init__(self) -> None:
        self.counters = LinkCounters()
        self._buf = bytearray()
        self._discarding = False

    def feed(self, data: bytes) -> list[Packet]:
        out: list[Packet] = []
        data = bytes(data)
        pos, n = 0, len(data)
        while pos < n:
            zero = data.find(0, pos)
            end = n if zero < 0 else zero
            if not self._discarding and end > pos:
                if len(self._buf) + (end - pos) > MAX_ENCODED:
                    self.counters.oversize_frames += 1
                    self._discarding = True
                    self._buf.clear()
                else:
                    self._buf += data[pos:end]
            if zero < 0:
                break
            if self._discarding:
                self._discarding = False
            elif self._buf:
                packet = self._end_of_frame()
                if packet is not None:
                    out.append(packet)
            pos = zero + 1
        return out

    def _end_of_frame(self) -> Packet | None:
        frame = bytes(self._buf)
        self._buf.clear()
        try:
            raw = cobs_decode(frame)
        except ValueError:
            self.counters.cobs_errors += 1
            return None
        try:
            header, payload = _split_packet(raw)
        except ProtocolError as e:
            setattr(self.counters, e.kind, getattr(self.counters, e.kind) + 1)
            return None
        self.counters.frames_ok += 1
        packet = Packet(header.version, header.type, header.seq, payload)
        if header.version != VERSION:
            packet.error, packet.detail = "version_errors", f"packet version {header.version}"
            return packet
        try:
            packet.message = decode_payload(header.type, payload)
        except ProtocolError as e:
            packet.error, packet.detail = e.kind, str(e)
        return packet


# --- dict form (JSON logs, test vectors) ---------------------------------------------
def message_to_dict(msg: Any) -> dict[str, Any]:
    """Field values of a message as plain JSON-able Python values (arrays as lists)."""
    out: dict[str, Any] = {}
    for spec in type(msg).LAYOUT:
        v = getattr(msg, spec.name)
        out[spec.name] = [float(x) for x in v] if spec.array else v
    return out


def message_from_dict(name: str, fields: dict[str, Any]) -> Any:
    """Build the message named ``name`` ("CONFIGURE") from a dict; arrays become tuples."""
    cls = MSG_NAMES.get(name)
    if cls is None:
        raise ValueError(f"unknown message name {name!r}")
    kwargs: dict[str, Any] = {}
    for spec in cls.LAYOUT:
        if spec.name in fields:
            v = fields[spec.name]
            kwargs[spec.name] = tuple(float(x) for x in v) if spec.array else v
    unknown = set(fields) - set(kwargs)
    if unknown:
        raise ValueError(f"{cls.__name__}: unknown fields {sorted(unknown)}")
    return cls(**kwargs)


def iter_layout(cls: type) -> Iterable[tuple[int, FieldSpec]]:
    """(offset, spec) for each field of a payload, in wire order."""
    offset = 0
    for spec in cls.LAYOUT:
        yield offset, spec
        offset += spec.size

