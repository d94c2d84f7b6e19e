"""The host side of the virhc serial protocol: framing, CRC, COBS and every message.

Nothing here is written per message: the message classes, enums, sizes and validation
are built at import from the one protocol description, ``virhc/codegen/protocol/catalog.py``,
for the crane's dimensions (:func:`build_codec` gives the codec of any other model).
The firmware's C++ codec is generated from the same description; both are checked against
``runtime/protocol/protocol_vectors.txt``. The normative text is ``runtime/protocol.md``.

Conventions:

* Messages are dataclasses with the field names of the schema (and of the C++ structs).
  Integer fields are ``int``; text fields are ``str`` (ASCII). Arrays are **tuples of
  float** when decoded; on encode any 1-D sequence of the right length is accepted.
* Encoding validates what the wire cannot carry (wrong array length, integer out of the
  wire type, non-ASCII or too long text, non-numbers) and raises ``ValueError`` naming
  ``Class.field``. Values outside the schema's ranges are encoded as they are (the firmware
  refuses them; :func:`refusal` predicts how).
* Decoding checks lengths only. A CRC-good packet that cannot be decoded is still returned
  by :class:`FrameDecoder`, with ``Packet.error`` set to the FAULTS counter it belongs to
  (``"version_errors"``, ``"unknown_type"`` or ``"bad_length"``).
"""
from __future__ import annotations

import binascii
import dataclasses
import enum
import math
import operator
import struct
from dataclasses import dataclass
from typing import Any, Iterable, Mapping

import numpy as np

from virhc.models import CRANE
from virhc.codegen.protocol import SCHEMA, Field, Message, Schema, model_defaults, model_dims
from virhc.codegen.protocol.schema import MODEL_DEFAULT, WIRE_TYPES

# --- sizes -------------------------------------------------------------------------------
VERSION = SCHEMA.version
HEADER_SIZE = SCHEMA.header_size  # version, type, seq
CRC_SIZE = SCHEMA.crc_size
MIN_PACKET = SCHEMA.min_packet
MAX_PACKET = SCHEMA.max_packet
MAX_PAYLOAD = SCHEMA.max_payload  # MAX_PACKET - MIN_PACKET
NO_FIELD = SCHEMA.no_field
# The schema's shared numbers (WORKSPACE_M, MAX_TIME_S, ...).
for _c in SCHEMA.constants:
    globals()[_c.name.upper()] = _c.value


def cobs_max_encoded(n: int) -> int:
    """Worst-case COBS size of ``n`` bytes (one code byte per started 254-byte run)."""
    return n + n // 254 + 1


MAX_ENCODED = cobs_max_encoded(MAX_PACKET)  # longest frame before its delimiter
MAX_FRAME = MAX_ENCODED + 1  # with the 0x00 delimiter

DIMS: dict[str, int] = model_dims(CRANE)
MODEL_DEFAULTS = model_defaults(CRANE)
NQ, NX, NU = DIMS["nq"], DIMS["nx"], DIMS["nu"]
LOG_MAX_TEXT = SCHEMA.message("LOG").field("text").length(DIMS)


# --- CRC-16/CCITT-FALSE and COBS ---------------------------------------------------------
def crc16(data: bytes, crc: int = 0xFFFF) -> int:
    """CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, xorout 0)."""
    return binascii.crc_hqx(bytes(data), crc)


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
    """Decode one COBS frame (no delimiter); ``ValueError`` unless it is canonical COBS.

    Kept by hand: the decoders on PyPI accept the non-canonical ``FF <254 bytes> 01`` form,
    which the firmware refuses, and the two sides must agree byte for byte.
    """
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


# --- the codec, built from the schema ---------------------------------------------------
@dataclass(frozen=True)
class FieldSpec:
    """One field of a payload for a given model: the schema's field with its count resolved."""

    field: Field
    count: int

    @property
    def name(self) -> str:
        return self.field.name

    @property
    def kind(self) -> str:
        return self.field.type

    @property
    def array(self) -> bool:
        return self.field.is_array

    @property
    def doc(self) -> str:
        return self.field.doc

    @property
    def size(self) -> int:
        return struct.calcsize("<" + self.fmt)

    @property
    def fmt(self) -> str:
        if self.kind == "char":
            return f"{self.count}s"
        return f"{self.count}{WIRE_TYPES[self.kind][2]}"

    @property
    def type_name(self) -> str:
        if self.kind == "char":
            return f"char[0..{self.count}]" if self.field.variable else f"char[{self.count}]"
        return f"{self.kind}[{self.count}]" if self.array else self.kind


def _enum_class(e, flags_base=enum.IntFlag, enum_base=enum.IntEnum) -> type:
    base = flags_base if e.flags else enum_base
    cls = base(e.name, {m.name.upper(): m.value for m in e.members})
    cls.__doc__ = e.doc
    return cls


class Codec:
    """Message classes, enums and sizes of one schema for one model's dimensions."""

    def __init__(self, schema: Schema, dims: Mapping[str, int],
                 model_defaults: Mapping[str, Any] | None = None) -> None:
        schema.check_sizes(dims)
        self.schema = schema
        self.dims = dict(dims)
        self.model_defaults = dict(model_defaults or {})
        self.enums: dict[str, type] = {e.name: _enum_class(e) for e in schema.enums}
        self.msg_type = enum.IntEnum("MsgType", {m.name: m.code for m in schema.messages})
        self.msg_type.__doc__ = "Message type byte: host -> device 0x01..0x7F, device -> host 0x80..0xFF."
        self.field_ids: dict[str, type] = {
            f"{m.cls}Field": enum.IntEnum(f"{m.cls}Field", {f.name.upper(): i for i, f in enumerate(m.fields)})
            for m in schema.messages if m.to_device and m.fields}
        self.classes: dict[str, type] = {}
        for m in schema.messages:
            self.classes[m.cls] = self._message_class(m)
        self.by_type = {int(c.TYPE): c for c in self.classes.values()}
        self.by_name = {c.TYPE.name: c for c in self.classes.values()}
        self.structs = {c: struct.Struct("<" + "".join(s.fmt for s in c.LAYOUT))
                        for c in self.classes.values() if not c.SPEC.variable}

    def _message_class(self, m: Message) -> type:
        layout = tuple(FieldSpec(f, f.length(self.dims)) for f in m.fields)
        fields = [(s.name, Any, dataclasses.field(default=s.field.default_for(self.dims, self.model_defaults)))
                  for s in layout]
        cls = dataclasses.make_dataclass(m.cls, fields, namespace={
            "TYPE": self.msg_type[m.name], "LAYOUT": layout, "SPEC": m})
        cls.__doc__ = f"{m.name}: {m.doc}."
        cls.__module__ = __name__
        return cls

    def payload_size(self, cls: type) -> int:
        """Payload size of a message (for a variable one, LOG: the maximum)."""
        return sum(spec.size for spec in cls.LAYOUT)

    def encode_payload(self, msg: Any) -> bytes:
        """The payload bytes of one of this codec's messages (``ValueError`` names a bad field)."""
        cls = type(msg)
        if self.by_type.get(int(getattr(cls, "TYPE", -1))) is not cls:
            raise ValueError(f"not a protocol message of this codec: {cls.__name__}")
        values = _wire_values(msg)
        if cls.SPEC.variable:
            fixed = struct.pack("<" + "".join(s.fmt for s in cls.LAYOUT[:-1]), *values[:-1])
            return fixed + values[-1]
        return self.structs[cls].pack(*values)

    def decode_payload(self, type_: int, payload: bytes) -> Any:
        """Decode a payload of message type ``type_``; ``ProtocolError`` (unknown_type or
        bad_length) if it cannot be."""
        cls = self.by_type.get(type_)
        if cls is None:
            raise ProtocolError("unknown_type", f"unknown message type 0x{type_:02x}")
        n, payload = len(payload), bytes(payload)
        if cls.SPEC.variable:
            lo, hi = cls.SPEC.min_size(self.dims), self.payload_size(cls)
            if not lo <= n <= hi:
                raise ProtocolError("bad_length", f"{cls.TYPE.name} payload is {n} bytes, expected {lo}..{hi}")
            head = struct.Struct("<" + "".join(s.fmt for s in cls.LAYOUT[:-1]))
            return _from_flat(cls, [*head.unpack(payload[:lo]), payload[lo:]])
        st = self.structs[cls]
        if n != st.size:
            other = self._info_of_another_model(cls, payload)
            if other is not None:
                return other
            raise ProtocolError("bad_length", f"{cls.TYPE.name} payload is {n} bytes, expected {st.size}")
        return _from_flat(cls, st.unpack(payload))

    _SIZES = ("nq", "nx", "nu", "ny", "nr", "nyc")

    def _info_of_another_model(self, cls: type, payload: bytes) -> Any | None:
        """INFO of a firmware of other sizes, decoded with the sizes it reports itself (they come
        before its model-sized arrays), as this codec's Info: the host can then name the model
        it refuses. None if this is no INFO or it does not decode that way either."""
        if cls.TYPE.name != "INFO":
            return None
        names = [spec.name for spec in cls.LAYOUT]
        head = cls.LAYOUT[:max(names.index(k) for k in self._SIZES) + 1]
        head_struct = struct.Struct("<" + "".join(spec.fmt for spec in head))
        if len(payload) < head_struct.size:
            return None
        reported = dict(zip((spec.name for spec in head), head_struct.unpack(payload[:head_struct.size])))
        dims = {**self.dims, **{k: reported[k] for k in self._SIZES}}
        if dims == self.dims:
            return None
        try:  # decoding only: the model defaults of their codec do not matter, zeros will do
            zeros = {f.name: (0.0,) * f.length(dims) for m in self.schema.messages for f in m.fields
                     if f.default == MODEL_DEFAULT}
            theirs = Codec(self.schema, dims, zeros)
            msg = theirs.decode_payload(int(cls.TYPE), payload)
        except (ProtocolError, ValueError):
            return None
        return cls(**{spec.name: getattr(msg, spec.name) for spec in cls.LAYOUT})

    def field_name(self, request_type: int, field: int) -> str:
        """The name ERROR.field gives for a refused request of ``request_type`` ("" if none)."""
        cls = self.by_type.get(request_type)
        if cls is None or not 0 <= field < len(cls.LAYOUT):
            return ""
        return cls.LAYOUT[field].name


def build_codec(schema: Schema = SCHEMA, dims: Mapping[str, int] | None = None,
                model_defaults: Mapping[str, Any] | None = None) -> Codec:
    """The codec of ``schema`` for a model's dimensions and defaults (default: the crane's)."""
    if dims is None:
        dims, model_defaults = DIMS, MODEL_DEFAULTS if model_defaults is None else model_defaults
    return Codec(schema, dims, model_defaults)


CODEC = build_codec()

MsgType = CODEC.msg_type
ErrorCode = CODEC.enums["ErrorCode"]
Controller = CODEC.enums["Controller"]
Mode = CODEC.enums["Mode"]
SolverStatus = CODEC.enums["SolverStatus"]
MeasurementStatus = CODEC.enums["MeasurementStatus"]
StopReason = CODEC.enums["StopReason"]
LogLevel = CODEC.enums["LogLevel"]
Target = CODEC.enums["Target"]
ConfigureFlags = CODEC.enums["ConfigureFlags"]
MeasurementFlags = CODEC.enums["MeasurementFlags"]
CommandFlags = CODEC.enums["CommandFlags"]
ConfigureField = CODEC.field_ids["ConfigureField"]
MeasurementField = CODEC.field_ids["MeasurementField"]
ReferencePointField = CODEC.field_ids["ReferencePointField"]

# Flag bits by their short names (CFG_COLD_START, MEAS_VALID, CMD_CLAMPED, ...).
for _e in SCHEMA.enums:
    if _e.flags:
        for _m in _e.members:
            globals()[f"{_e.prefix.upper()}_{_m.name.upper()}"] = _m.value

Hello = CODEC.classes["Hello"]
Configure = CODEC.classes["Configure"]
Start = CODEC.classes["Start"]
Stop = CODEC.classes["Stop"]
Estop = CODEC.classes["Estop"]
GetFaults = CODEC.classes["GetFaults"]
Reset = CODEC.classes["Reset"]
Measurement = CODEC.classes["Measurement"]
ReferencePoint = CODEC.classes["ReferencePoint"]
Ack = CODEC.classes["Ack"]
Info = CODEC.classes["Info"]
Started = CODEC.classes["Started"]
Command = CODEC.classes["Command"]
Telemetry = CODEC.classes["Telemetry"]
Faults = CODEC.classes["Faults"]
Log = CODEC.classes["Log"]
Error = CODEC.classes["Error"]

MESSAGE_CLASSES: tuple[type, ...] = tuple(CODEC.classes.values())
#: type byte -> message dataclass
MSG_TYPES: dict[int, type] = CODEC.by_type
#: catalog name ("CONFIGURE") -> message dataclass
MSG_NAMES: dict[str, type] = CODEC.by_name
#: FAULTS field names in wire order
FAULT_COUNTERS: tuple[str, ...] = tuple(s.name for s in Faults.LAYOUT)


def payload_size(cls: type) -> int:
    """Payload size of a message (for LOG: the maximum, 121)."""
    return CODEC.payload_size(cls)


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


_BITS = {kind: 8 * size for kind, (size, _, code) in WIRE_TYPES.items() if code in "BHIQ"}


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
            out.append(_int(where, value, _BITS[spec.kind]))
    return out


def refusal(msg: Any, codec: Codec = CODEC) -> tuple[int, str] | None:
    """(field index, field name) of the first field a receiver refuses with bad_value for its
    own range, code or reserved bits (the generated C++ ``validate`` checks the same), or None.
    Relations between fields (protocol.md section 9) are not checked here."""
    for index, spec in enumerate(type(msg).LAYOUT):
        f, value = spec.field, getattr(msg, spec.name)
        values = list(value) if spec.array else [value]
        if f.enum and int(value) not in codec.schema.enum(f.enum).values():
            return index, f.name
        if f.flags and int(value) & ~codec.schema.enum(f.flags).mask:
            return index, f.name
        for v, rng in zip(values, f.element_ranges(codec.dims)):
            if rng is not None and not rng.contains(float(v)):
                return index, f.name
    return None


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
    return CODEC.encode_payload(msg)


def _decode_text(raw: bytes) -> str:
    # A receiver stops at the first NUL; bytes that are not ASCII become U+FFFD.
    return raw.split(b"\x00", 1)[0].decode("ascii", errors="replace")


def _from_flat(cls: type, flat: Iterable[Any]) -> Any:
    flat = list(flat)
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


def decode_payload(type_: int, payload: bytes) -> Any:
    """Decode a payload of message type ``type_``; ``ProtocolError`` (unknown_type or
    bad_length) if it cannot be."""
    return CODEC.decode_payload(type_, payload)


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
        raise ProtocolError("crc_errors", f"CRC 0x{wire_crc:04x} != computed 0x{crc16(body):04x}")
    return Header(body[0], body[1], body[2]), bytes(body[HEADER_SIZE:])


def decode_packet(packet: bytes) -> tuple[Header, Any]:
    """Check and decode one unencoded packet; ``ProtocolError`` whose ``kind`` is the
    counter to increment if it is not a valid message of this version."""
    header, payload = _split_packet(packet)
    if header.version != VERSION:
        raise ProtocolError("version_errors", f"packet version {header.version}, expected {VERSION}")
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
    def error_code(self) -> Any:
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


# --- dict and text forms (JSON logs, test vectors) ---------------------------------------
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


def _g17(x: Any) -> str:
    # printf("%.17g") as the C library writes it: a NaN keeps its sign ("-nan").
    x = float(x)
    if x != x:
        return "-nan" if math.copysign(1.0, x) < 0 else "nan"
    return f"{x:.17g}"


def message_text(msg: Any) -> str:
    """``name=value ...`` in wire order: integers in decimal, floats as ``%.17g``, arrays
    comma-separated, texts as their hex bytes. The generated C++ ``to_text`` writes exactly
    the same, so the two codecs compare decoded values without retyping them."""
    parts = []
    for spec in type(msg).LAYOUT:
        v = getattr(msg, spec.name)
        if spec.kind == "char":
            text = v.encode("ascii").hex()
        elif spec.array:
            text = ",".join(_g17(x) for x in v)
        elif spec.kind == "f64":
            text = _g17(v)
        else:
            text = str(int(v))
        parts.append(f"{spec.name}={text}")
    return " ".join(parts)


def iter_layout(cls: type) -> Iterable[tuple[int, FieldSpec]]:
    """(offset, spec) for each field of a payload, in wire order."""
    offset = 0
    for spec in cls.LAYOUT:
        yield offset, spec
        offset += spec.size
