"""The vocabulary a protocol is described in: enums, fields, messages, ranges.

A :class:`Schema` is data only. ``catalog.py`` writes the virhc protocol in it; the C++
codec, the Python codec, protocol.md's tables and the test vectors are all derived from
that one description. Array lengths may name model dimensions (``"nx"``, ``"3*nu"``), so
the same schema yields the wire layout of any model: a payload's size follows from the
dimensions the firmware reports in INFO.
"""
from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass, field
from typing import Mapping, Sequence, Union

#: Wire types: byte size and C++ / struct-module spelling.
WIRE_TYPES: dict[str, tuple[int, str, str]] = {
    "u8": (1, "std::uint8_t", "B"),
    "u16": (2, "std::uint16_t", "H"),
    "u32": (4, "std::uint32_t", "I"),
    "u64": (8, "std::uint64_t", "Q"),
    "f64": (8, "double", "d"),
    "char": (1, "char", "s"),
}

Count = Union[int, str]
#: Field.default of a value the model description gives (see Field.default_for).
MODEL_DEFAULT = "<model>"
_COUNT = re.compile(r"^(?:(\d+)\*)?([a-z_]+)$")


def resolve(count: Count, dims: Mapping[str, int]) -> int:
    """The length an array count stands for: ``3``, ``"nx"`` or ``"3*nu"``."""
    if isinstance(count, int):
        return count
    m = _COUNT.match(count)
    if not m or m.group(2) not in dims:
        raise ValueError(f"array count {count!r}: expected N, a dimension ({', '.join(dims)}) or N*dimension")
    return int(m.group(1) or 1) * dims[m.group(2)]


def _named(items, name: str, missing: str):
    """The item whose ``name`` is ``name``; KeyError ``"<missing> 'name'"`` otherwise."""
    for item in items:
        if item.name == name:
            return item
    raise KeyError(f"{missing} {name!r}")


def snake_to_camel(name: str) -> str:
    return "".join(part.capitalize() for part in name.lower().split("_"))


@dataclass(frozen=True)
class Member:
    """One value of an enum, or one bit of a flags set (``value`` is then the mask)."""

    name: str  # snake_case
    value: int
    doc: str = ""


@dataclass(frozen=True)
class EnumDef:
    """Named integer codes. ``flags``: members are bit masks and unnamed bits are reserved
    (must be 0). ``prefix``: flag constants are also spelled ``<prefix><Member>`` in C++
    (``kCmdClamped``) and ``<PREFIX>_<MEMBER>`` in Python (``CMD_CLAMPED``)."""

    name: str  # CamelCase
    doc: str
    members: tuple[Member, ...]
    flags: bool = False
    prefix: str = ""

    def __post_init__(self) -> None:
        values = [m.value for m in self.members]
        if len(set(values)) != len(values) or len({m.name for m in self.members}) != len(values):
            raise ValueError(f"enum {self.name}: duplicate member names or values")
        if self.flags and any(v <= 0 or v & (v - 1) for v in values):
            raise ValueError(f"flags {self.name}: every member must be one bit")

    @property
    def mask(self) -> int:
        """Bits a flags field may carry."""
        out = 0
        for m in self.members:
            out |= m.value
        return out

    def values(self) -> list[int]:
        return [m.value for m in self.members]


@dataclass(frozen=True)
class Range:
    """A closed or half-open interval of accepted values (NaN is in none)."""

    lo: float
    hi: float
    lo_open: bool = False
    hi_open: bool = False

    def contains(self, v: float) -> bool:
        if not (v == v):  # NaN
            return False
        above = v > self.lo if self.lo_open else v >= self.lo
        below = v < self.hi if self.hi_open else v <= self.hi
        return above and below

    def text(self) -> str:
        """``[1, 200]``, ``(0, 1e6]``: as the document and the ERROR texts write it."""
        return f"{'(' if self.lo_open else '['}{number_text(self.lo)}, {number_text(self.hi)}{')' if self.hi_open else ']'}"


def number_text(x: object) -> str:
    """A number as the document writes it: ``0.1``, ``1e6``, ``1e-9``, ``inf``."""
    if isinstance(x, float):
        if not math.isfinite(x):
            return "inf" if x > 0 else ("-inf" if x < 0 else "nan")
        text = f"{x:g}"
        if "e" in text:
            mant, exp = text.split("e")
            text = f"{mant}e{int(exp)}"
        return text
    return str(x)


@dataclass(frozen=True)
class Constant:
    """A named number of the protocol that several fields or checks share (a bound, a limit)."""

    name: str  # snake_case
    value: float
    unit: str
    doc: str


#: Per-element ranges of an array: consecutive runs of (count, range).
Segments = tuple[tuple[Count, Range], ...]


@dataclass(frozen=True)
class Field:
    """One payload field.

    ``count`` > 1 (or a dimension) makes it an array; for ``char`` it is the byte length of
    a NUL-padded text. ``range`` is what a receiver accepts (refused with bad_value naming
    the field); ``segments`` the same per run of array elements; ``enum`` a code that must be
    one of the enum's members; ``flags`` a bit set whose unnamed bits must be 0. ``accepts``
    documents what the machine check cannot (relations to other fields), ``default`` is
    what a client sends when it has no better value.
    """

    name: str
    type: str
    doc: str
    unit: str = ""
    count: Count = 1
    range: Range | None = None
    segments: Segments = ()
    enum: str = ""
    flags: str = ""
    accepts: str = ""
    default: object = 0
    variable: bool = False  # char field whose length is the rest of the payload (LOG)

    def __post_init__(self) -> None:
        # Refuse here what a generator could not emit, with the field's name in the message.
        where = f"field {self.name}"
        if self.type not in WIRE_TYPES:
            raise ValueError(f"{where}: unknown wire type {self.type!r}")
        if self.range and self.segments:
            raise ValueError(f"{where}: give range or segments, not both")
        if (self.range or self.segments) and self.type == "char":
            raise ValueError(f"{where}: a range needs a numeric type, not char")
        if (self.enum or self.flags) and (self.type in ("f64", "char") or self.count != 1):
            raise ValueError(f"{where}: enum / flags need an unsigned integer scalar")
        if self.enum and self.flags:
            raise ValueError(f"{where}: give enum or flags, not both")
        if self.variable and self.type != "char":
            raise ValueError(f"{where}: only a char field can be variable")
        if self.is_array and self.type != "f64":
            raise ValueError(f"{where}: arrays are f64 only (the codecs' text form and validators assume it)")

    @property
    def is_text(self) -> bool:
        return self.type == "char"

    @property
    def is_array(self) -> bool:
        return not self.is_text and self.count != 1

    def length(self, dims: Mapping[str, int]) -> int:
        return resolve(self.count, dims)

    def size(self, dims: Mapping[str, int]) -> int:
        return WIRE_TYPES[self.type][0] * self.length(dims)

    def default_for(self, dims: Mapping[str, int], model_defaults: Mapping[str, Sequence[float]] | None = None):
        """What a codec puts in this field when nobody set it: the schema's default, or for
        MODEL_DEFAULT the model's value (``model_defaults[name]``)."""
        d = self.default
        if d == MODEL_DEFAULT:
            if not model_defaults or self.name not in model_defaults:
                raise ValueError(f"field {self.name}: its default is the model's; none was given")
            d = tuple(model_defaults[self.name])
        if self.is_text:
            return d if isinstance(d, str) else ""
        if self.is_array:
            n = self.length(dims)
            out = tuple(float(v) for v in d) if isinstance(d, tuple) else (float(d),) * n
            if len(out) != n:
                raise ValueError(f"field {self.name}: {len(out)} default values for {n} elements")
            return out
        if isinstance(d, tuple):  # a scalar the model gives as a 1-tuple
            if len(d) != 1:
                raise ValueError(f"field {self.name}: {len(d)} default values for a scalar")
            d = d[0]
        return float(d) if self.type == "f64" else int(d)

    def element_ranges(self, dims: Mapping[str, int]) -> list[Range | None]:
        """The accepted range of each element (None: any value of the wire type)."""
        n = self.length(dims) if self.is_array else 1
        if self.segments:
            out: list[Range | None] = []
            for count, rng in self.segments:
                out += [rng] * resolve(count, dims)
            if len(out) != n:
                raise ValueError(f"field {self.name}: segments cover {len(out)} of {n} elements")
            return out
        return [self.range] * n

    def type_text(self) -> str:
        if self.is_text:
            return f"char[{self.count}]" if not self.variable else f"char[0..{self.count}]"
        return f"{self.type}[{self.count}]" if self.is_array else self.type


@dataclass(frozen=True)
class Message:
    """A message type: its one-byte code, its direction and its payload fields."""

    name: str  # catalog name, UPPER_SNAKE
    code: int
    to_device: bool
    doc: str
    fields: tuple[Field, ...] = ()
    reply: str = ""  # what answers it (documentation)

    @property
    def cls(self) -> str:
        return snake_to_camel(self.name)

    @property
    def variable(self) -> bool:
        return any(f.variable for f in self.fields)

    def size(self, dims: Mapping[str, int]) -> int:
        """Payload bytes (for a variable message: the maximum)."""
        return sum(f.size(dims) for f in self.fields)

    def min_size(self, dims: Mapping[str, int]) -> int:
        return sum(0 if f.variable else f.size(dims) for f in self.fields)

    def field(self, name: str) -> Field:
        return _named(self.fields, name, f"{self.name} has no field")

    def index(self, name: str) -> int:
        """Position of a field in wire order: what ERROR.field names."""
        return [f.name for f in self.fields].index(name)


@dataclass(frozen=True)
class Schema:
    version: int
    max_packet: int
    header: tuple[str, ...]
    enums: tuple[EnumDef, ...]
    messages: tuple[Message, ...]
    dims: tuple[tuple[str, str], ...] = field(default=())  # (name, meaning) of the model sizes
    no_field: int = 255
    constants: tuple[Constant, ...] = ()
    crc_size: int = 2  # CRC-16 behind the payload

    def __post_init__(self) -> None:
        codes = [m.code for m in self.messages]
        if len(set(codes)) != len(codes) or len({m.name for m in self.messages}) != len(codes):
            raise ValueError("duplicate message codes or names")
        for m in self.messages:
            if m.to_device != (m.code < 0x80):
                raise ValueError(f"{m.name}: host -> device codes are 0x01..0x7F, device -> host 0x80..0xFF")
            if sum(f.variable for f in m.fields) > 1 or (m.variable and not m.fields[-1].variable):
                raise ValueError(f"{m.name}: only the last field may be variable")
            for f in m.fields:
                if f.enum and f.enum not in self.enum_names():
                    raise ValueError(f"{m.name}.{f.name}: unknown enum {f.enum}")
                if f.flags and not self.enum(f.flags).flags:
                    raise ValueError(f"{m.name}.{f.name}: {f.flags} is not a flags set")
                counts = [f.count] + [c for c, _ in f.segments]
                for c in counts:
                    try:
                        resolve(c, {d: 1 for d, _ in self.dims})  # names a declared dimension
                    except ValueError as err:
                        raise ValueError(f"{m.name}.{f.name}: {err}") from None
                top = 1 << (8 * WIRE_TYPES[f.type][0])
                for e in ([self.enum(f.enum)] if f.enum else []) + ([self.enum(f.flags)] if f.flags else []):
                    if any(v >= top for v in e.values()):
                        raise ValueError(f"{m.name}.{f.name}: {e.name} has a value that {f.type} cannot carry")
            if len(m.fields) >= self.no_field:
                raise ValueError(f"{m.name}: too many fields for ERROR.field")

    @property
    def header_size(self) -> int:
        return len(self.header)

    @property
    def min_packet(self) -> int:
        return self.header_size + self.crc_size

    @property
    def max_payload(self) -> int:
        return self.max_packet - self.min_packet

    def enum_names(self) -> list[str]:
        return [e.name for e in self.enums]

    def enum(self, name: str) -> EnumDef:
        return _named(self.enums, name, "unknown enum")

    def message(self, name: str) -> Message:
        return _named(self.messages, name, "unknown message")

    def check_sizes(self, dims: Mapping[str, int]) -> None:
        """Every payload fits a packet for these model dimensions (ValueError otherwise)."""
        for m in self.messages:
            if m.size(dims) > self.max_payload:
                raise ValueError(f"{m.name}: {m.size(dims)} payload bytes for {dict(dims)}, "
                                 f"at most {self.max_payload}")


def with_field(schema: Schema, message: str, new: Field, after: str | None = None) -> Schema:
    """A copy of ``schema`` whose ``message`` has ``new`` appended (or inserted after a field):
    how a protocol grows, used by the tests that show it is one edit."""
    def grow(m: Message) -> Message:
        if m.name != message:
            return m
        names = [f.name for f in m.fields]
        at = len(names) if after is None else names.index(after) + 1
        fields: Sequence[Field] = list(m.fields[:at]) + [new] + list(m.fields[at:])
        return Message(m.name, m.code, m.to_device, m.doc, tuple(fields), m.reply)
    return dataclasses.replace(schema, messages=tuple(grow(m) for m in schema.messages))
