"""protocol.md's tables, rendered from the protocol schema alone.

Every function takes the :class:`Schema` (and, where sizes or array lengths matter, the
model dimensions, e.g. ``model_dims(virhc.models.CRANE)``) and returns Markdown ending in
a newline. ``virhc.host.protocol_vectors.render_spec`` puts them between the
``<!-- BEGIN GENERATED: key -->`` / ``<!-- END GENERATED: key -->`` markers of
runtime/protocol.md; the blocks that need the codec (the worked example, the vectors) are
rendered there. Nothing here reads a file, so the output depends on the schema only.
"""
from __future__ import annotations

from typing import Callable, Mapping

from .schema import MODEL_DEFAULT, WIRE_TYPES, EnumDef, Field, Message, Schema, number_text, resolve

Dims = Mapping[str, int]
Defaults = Mapping[str, tuple]  # the model's values of MODEL_DEFAULT fields

#: The enum ERROR `code` takes its values from: rendered by :func:`error_table`, not with
#: the other codes.
ERROR_ENUM = "ErrorCode"


# --- small helpers ---------------------------------------------------------------------------
def _cell(text: str) -> str:
    """A table cell: pipes escaped, never empty."""
    text = str(text).replace("|", "\\|").strip()
    return text or "-"


def _row(*cells: object) -> str:
    return "| " + " | ".join(_cell(str(c)) for c in cells) + " |"


_num = number_text


def _direction(m: Message) -> str:
    return "host -> device" if m.to_device else "device -> host"


def _size_text(m: Message, dims: Dims) -> str:
    """Payload bytes as the catalog gives them: ``N``, or ``min..max`` for a variable message."""
    return f"{m.min_size(dims)}..{m.size(dims)}" if m.variable else str(m.size(dims))


def _wire_range(f: Field) -> str:
    """Every value the wire type can carry."""
    if f.is_text:
        n = f"0..{f.count}" if f.variable else f"at most {f.count}"
        return f"ASCII, {n} characters"
    if f.type == "f64":
        return "any f64"
    bits = 8 * WIRE_TYPES[f.type][0]
    return f"0..{(1 << bits) - 1}"


def _flag_bits(schema: Schema, name: str) -> int:
    """Width in bits of the fields that carry the flags set ``name``."""
    widths = {8 * WIRE_TYPES[f.type][0] for m in schema.messages for f in m.fields if f.flags == name}
    return max(widths) if widths else 8


def _flags_to_device(schema: Schema, name: str) -> bool:
    return any(f.flags == name and m.to_device for m in schema.messages for f in m.fields)


def _reserved_runs(mask: int, bits: int) -> list[tuple[int, int]]:
    """Runs (first, last) of the bits below ``bits`` that are not in ``mask``."""
    runs: list[tuple[int, int]] = []
    for b in range(bits):
        if mask & (1 << b):
            continue
        if runs and runs[-1][1] == b - 1:
            runs[-1] = (runs[-1][0], b)
        else:
            runs.append((b, b))
    return runs


def _bits_text(first: int, last: int) -> str:
    return str(first) if first == last else f"{first}..{last}"


def _segments_text(f: Field, dims: Dims) -> str:
    parts, at = [], 0
    for count, rng in f.segments:
        n = resolve(count, dims)
        parts.append(f"[{at}..{at + n - 1}] in {rng.text()}" if n > 1 else f"[{at}] in {rng.text()}")
        at += n
    return "; ".join(parts)


def checked_text(schema: Schema, f: Field, dims: Dims) -> str:
    """What the receiver's machine check (generated ``validate()``, ``refusal()``) accepts
    for a field, or "" when it checks nothing."""
    if f.enum:
        e = schema.enum(f.enum)
        return "one of " + ", ".join(f"{m.value} {m.name}" for m in e.members)
    if f.flags:
        e = schema.enum(f.flags)
        return f"bits in 0x{e.mask:02X} only ({f.flags}); any other bit set is refused"
    if f.segments:
        return "element " + _segments_text(f, dims)
    if f.range is not None:
        return ("each element in " if f.is_array else "") + f.range.text()
    return ""


def accepted_text(schema: Schema, m: Message, f: Field, dims: Dims) -> str:
    """The "range / accepted values" cell of a layout table."""
    if not m.to_device:
        if f.enum:
            return "codes of " + f.enum + ": " + ", ".join(str(v) for v in schema.enum(f.enum).values())
        if f.flags:
            return f"bits of {f.flags} (0x{schema.enum(f.flags).mask:02X}), others 0"
        return _wire_range(f)
    checked = checked_text(schema, f, dims)
    if not checked and not f.accepts:
        return _wire_range(f)
    return "; ".join(t for t in (checked, f.accepts) if t)


def default_value(f: Field, dims: Dims, defaults: Defaults | None = None) -> object:
    """What the codecs put in a field nobody set (virhc/host/protocol.py's dataclass default); a
    field whose default is the model's has one only with that model's ``defaults``."""
    if f.default == MODEL_DEFAULT and defaults is None:
        return None
    return f.default_for(dims, defaults)


def default_text(schema: Schema, f: Field, dims: Dims, defaults: Defaults | None = None) -> str:
    v = default_value(f, dims, defaults)
    if v is None:
        return "the model description's"
    if f.default == MODEL_DEFAULT:
        values = v if isinstance(v, tuple) else (v,)
        return "the model's: " + ("(" + ", ".join(_num(x) for x in values) + ")" if f.is_array else _num(v))
    if f.is_text:
        return f'"{v}"'
    if isinstance(v, tuple):
        return "(" + ", ".join(_num(x) for x in v) + ")"
    if f.enum:
        names = {m.value: m.name for m in schema.enum(f.enum).members}
        return f"{v} ({names[v]})" if v in names else str(v)
    if f.flags:
        e = schema.enum(f.flags)
        set_ = [m.name for m in e.members if int(v) & m.value]  # type: ignore[arg-type]
        return f"0x{int(v):02X}" + (f" ({', '.join(set_)})" if set_ else "")  # type: ignore[arg-type]
    return _num(v)


def _type_cell(f: Field, dims: Dims) -> str:
    """Wire type with the count resolved for these dims: ``f64[8]`` (``nx``)."""
    if f.is_text:
        return f.type_text()
    if not f.is_array:
        return f.type
    n = f.length(dims)
    return f"{f.type}[{n}]" if isinstance(f.count, int) else f"{f.type}[{n}] ({f.count})"


# --- the blocks ------------------------------------------------------------------------------
def render_summary(schema: Schema, dims: Dims) -> str:
    """The version and the sizes the rest of the document assumes."""
    dim_text = ", ".join(f"`{name}` = {dims[name]} {meaning}" for name, meaning in schema.dims)
    return (f"This document describes protocol **version {schema.version}**: the `version` byte of "
            f"every packet and INFO `protocol_version` carry it. Packets are at most "
            f"{schema.max_packet} bytes ({schema.header_size}-byte header, "
            f"at most {schema.max_payload} payload bytes, {schema.crc_size}-byte CRC). Array lengths follow the "
            f"model dimensions INFO reports; the sizes given here are the crane's: {dim_text}.\n"
            + "".join(f"\n- `{c.name}` = {_num(c.value)} {c.unit}: {c.doc}." for c in schema.constants)
            + ("\n" if schema.constants else ""))


def render_packet(schema: Schema) -> str:
    """Section 2: the packet header, payload and CRC."""
    docs = {"version": f"protocol version, {schema.version}",
            "type": "message type (section 6)",
            "seq": "sequence number (section 5)"}
    rows = ["| offset | size | field | type | meaning |", "|---:|---:|---|---|---|"]
    for i, name in enumerate(schema.header):
        rows.append(_row(i, 1, name, "u8", docs.get(name, "")))
    h = schema.header_size
    rows.append(_row(h, "L", "payload", "bytes",
                     f"0..{schema.max_payload} bytes, layout given by `type` (section 7)"))
    rows.append(_row(f"{h}+L", schema.crc_size, "crc", "u16",
                     f"CRC-16/CCITT-FALSE of bytes 0..{h - 1}+L, little-endian"))
    return "\n".join(rows) + "\n"


def _answers(schema: Schema, reply: Message) -> str:
    """The requests a device -> host message answers, from the requests' `reply` texts."""
    if any(f.enum == ERROR_ENUM for f in reply.fields):
        return "any refused request (section 5)"
    asked = [m.name for m in schema.messages
             if m.to_device and reply.name in m.reply.replace(",", " ").replace("(", " ").split()]
    return ", ".join(asked) if asked else "unsolicited (seq 0)"


def render_catalog(schema: Schema, dims: Dims) -> str:
    """Section 6: every message type."""
    rows = ["| type | name | direction | payload bytes | reply / answers |",
            "|---|---|---|---:|---|"]
    for m in sorted(schema.messages, key=lambda m: m.code):
        reply = m.reply if m.to_device else _answers(schema, m)
        rows.append(_row(f"0x{m.code:02X}", m.name, _direction(m), _size_text(m, dims), reply))
    return "\n".join(rows) + "\n"


def _sentence(text: str) -> str:
    text = text.strip()
    return (text[:1].upper() + text[1:] + ("" if text.endswith(".") else ".")) if text else ""


def render_layouts(schema: Schema, dims: Dims, defaults: Defaults | None = None) -> str:
    """Section 7: one byte table per payload, with unit, accepted range and default (a model's
    defaults, from virhc.codegen.protocol.model_defaults, where the schema leaves them to the model)."""
    out: list[str] = []
    for m in sorted(schema.messages, key=lambda m: m.code):
        size = m.size(dims)
        if m.variable:
            size_text = f"{_size_text(m, dims)} bytes (variable)"
        else:
            size_text = f"{size} bytes" if size else "empty (0 bytes)"
        out.append(f"#### 0x{m.code:02X} {m.name} (`{m.cls}`), {_direction(m)}, payload {size_text}")
        out.append("")
        doc = _sentence(m.doc)
        if m.reply:
            doc += f" Reply: {m.reply}."
        out.append(doc)
        out.append("")
        if not m.fields:
            continue
        out.append("| offset | size | field | type | unit | range / accepted values | default | meaning |")
        out.append("|---:|---:|---|---|---|---|---|---|")
        offset = 0
        for index, f in enumerate(m.fields):
            label = f"{f.name} (field {index})" if m.to_device else f.name
            size_cell = f"0..{f.size(dims)}" if f.variable else str(f.size(dims))
            out.append(_row(offset, size_cell, label, _type_cell(f, dims), f.unit or "-",
                            accepted_text(schema, m, f, dims), default_text(schema, f, dims, defaults), f.doc))
            offset += f.size(dims)
        out.append("")
    return "\n".join(out).rstrip() + "\n"


def _enum_table(schema: Schema, e: EnumDef) -> list[str]:
    out = [f"#### `{e.name}`: {e.doc}", ""]
    if not e.flags:
        out += ["| value | name | meaning |", "|---:|---|---|"]
        out += [_row(m.value, m.name, m.doc) for m in e.members]
        return out + [""]
    bits = _flag_bits(schema, e.name)
    out += ["| bit | mask | name | meaning |", "|---:|---|---|---|"]
    rows: list[tuple[int, str]] = []
    for m in e.members:
        bit = m.value.bit_length() - 1
        rows.append((bit, _row(bit, f"0x{m.value:02X}", m.name, m.doc)))
    reserved = ("must be 0; a request with any of them set is refused with ERROR bad_value naming "
                "the field" if _flags_to_device(schema, e.name) else "always 0 in what the firmware sends")
    for first, last in _reserved_runs(e.mask, bits):
        mask = sum(1 << b for b in range(first, last + 1))
        rows.append((first, _row(_bits_text(first, last), f"0x{mask:02X}", "reserved", reserved)))
    out += [r for _, r in sorted(rows)]
    return out + [""]


def render_enums(schema: Schema, exclude: tuple[str, ...] = (ERROR_ENUM,)) -> str:
    """Section 8: every code and flags set (flags tables list the reserved bits)."""
    out: list[str] = []
    for e in schema.enums:
        if e.name not in exclude:
            out += _enum_table(schema, e)
    return "\n".join(out).rstrip() + "\n"


def render_errors(schema: Schema, name: str = ERROR_ENUM) -> str:
    """Section 8: ERROR `code`."""
    e = schema.enum(name)
    rows = ["| code | name | meaning |", "|---:|---|---|"]
    rows += [_row(m.value, m.name, m.doc) for m in e.members]
    return "\n".join(rows) + "\n"


def _camel(name: str) -> str:
    return "".join(part.capitalize() for part in name.split("_"))


def render_field_indices(schema: Schema) -> str:
    """Section 8: what ERROR `field` names, for every request that has fields."""
    out: list[str] = []
    for m in schema.messages:
        if not (m.to_device and m.fields):
            continue
        ids = f"{m.cls}Field"
        out += [f"#### {m.name} (C++ `proto::{ids}`, Python `protocol.{ids}`)", "",
                "| index | field | C++ | Python |", "|---:|---|---|---|"]
        out += [_row(i, f.name, f"`{ids}::{_camel(f.name)}`", f"`{ids}.{f.name.upper()}`")
                for i, f in enumerate(m.fields)]
        out.append("")
    out.append(f"Any other refusal carries `field` = {schema.no_field} (`kNoField`, `NO_FIELD`).")
    return "\n".join(out) + "\n"


def render_ranges(schema: Schema, dims: Dims) -> str:
    """Section 9: what a receiver accepts in every request field. "checked on the wire" is the
    schema's range / segments / enum / flags (generated validate(), Python refusal()); "also
    accepted only if" is the schema's `accepts` text, checked by the firmware after."""
    rows = ["| message | index | field | unit | own range, checked on the wire (bad_value) | "
            "further conditions, checked by the firmware after |",
            "|---|---:|---|---|---|---|"]
    for m in schema.messages:
        if not m.to_device:
            continue
        for i, f in enumerate(m.fields):
            checked = checked_text(schema, f, dims) or _wire_range(f)
            rows.append(_row(m.name, i, f.name, f.unit or "-", checked, f.accepts or "-"))
    return "\n".join(rows) + "\n"


def render_relations(schema: Schema, message: str = "CONFIGURE") -> str:
    """Section 9: the conditions beyond a field's own range (its ``accepts``), in the order the
    firmware checks them: wire order (runtime/core/config.cpp; tests/test_firmware_documented.py
    holds it). A request that fails several is refused naming the first of this list."""
    m = schema.message(message)
    rows = [f"{n}. `{f.name}` (field {i}): {f.accepts}"
            for n, (i, f) in enumerate(((i, f) for i, f in enumerate(m.fields) if f.accepts), start=1)]
    return "\n".join(rows) + "\n"


#: Block key -> renderer of (schema, dims), as protocol.md names them.
BLOCKS: dict[str, Callable[[Schema, Dims], str]] = {
    "summary": render_summary,
    "packet": lambda s, d: render_packet(s),
    "catalog": render_catalog,
    "layouts": render_layouts,
    "enums": lambda s, d: render_enums(s),
    "errors": lambda s, d: render_errors(s),
    "fields": lambda s, d: render_field_indices(s),
    "ranges": render_ranges,
    "relations": lambda s, d: render_relations(s),
}


__all__ = ["BLOCKS", "ERROR_ENUM", "accepted_text", "checked_text", "default_text",
           "default_value", "render_catalog", "render_enums", "render_errors",
           "render_field_indices", "render_layouts", "render_packet", "render_ranges", "render_relations",
           "render_summary"]
