"""C++ from the protocol schema: the enums the core uses, the message structs, their
encoders, exact-length decoders and range validators, and a text form for the tests.

The output is freestanding C++17 (no heap, no exceptions, no RTTI) like the rest of the
firmware. Array lengths stay symbolic (``kNx``), bound to the build's model through
``virhc_model.h`` (CMake ``VIRHC_MODEL``), so the same text serves any model whose sizes fit
a packet.
"""
from __future__ import annotations

import math

from ..version import GENERATOR_VERSION
from .schema import WIRE_TYPES, EnumDef, Field, Message, Range, Schema, snake_to_camel

OUT_DIR = "runtime/protocol/generated"
_MAX_REFUSAL_TEXT = 48  # ERROR.message
_SHORT_UNITS = ("m", "s", "Hz", "us", "m/s")  # named in refusal texts


def _banner(what: str) -> str:
    return (f"// GENERATED FILE - DO NOT EDIT. {what}\n"
            f"// Written by `python -m virhc codegen` (generator version {GENERATOR_VERSION}) from\n"
            "// virhc/codegen/protocol/catalog.py; `python -m virhc codegen --check` tells if it is stale.\n")


def _camel(name: str) -> str:
    return snake_to_camel(name)


def _count_expr(count) -> str:
    if isinstance(count, int):
        return str(count)
    factor, _, dim = count.rpartition("*")
    sym = f"k{dim.capitalize()}"
    return f"{factor} * {sym}" if factor else sym


def _double(x: float) -> str:
    if not math.isfinite(x):
        raise ValueError(f"range bound {x}: the C++ validator needs finite bounds")
    text = repr(float(x))
    return text if ("e" in text or "." in text) else text + ".0"


def _doc(text: str) -> str:
    return text.replace("*/", "* /")


# --- protocol_enums.hpp -------------------------------------------------------------------
def _enum_block(e: EnumDef) -> list[str]:
    out = [f"/** {_doc(e.doc)}. */"]
    if e.flags:
        for m in e.members:
            out.append(f"constexpr std::uint8_t k{_camel(e.prefix)}{_camel(m.name)} = 0x{m.value:02X};  ///< {_doc(m.doc)}")
        out.append(f"/** Every bit {e.name} defines; the others are reserved and must be 0. */")
        out.append(f"constexpr std::uint8_t k{e.name}Mask = 0x{e.mask:02X};")
        return out + [""]
    out.append(f"enum class {e.name} : std::uint8_t {{")
    for m in e.members:
        note = f"  ///< {_doc(m.doc)}" if m.doc else ""
        out.append(f"  {_camel(m.name)} = {m.value},{note}")
    out += ["};", ""]
    snake = "".join("_" + c.lower() if c.isupper() else c for c in e.name).lstrip("_")
    cond = " || ".join(f"v == {m.value}" for m in e.members)
    out.append(f"/** @brief True iff @p v is one of the {e.name} codes. */")
    out.append(f"constexpr bool is_{snake}(std::uint32_t v) {{ return {cond}; }}")
    out.append(f"/** @brief The snake_case name of a {e.name} code, \"unknown\" otherwise. */")
    out.append(f"constexpr const char* to_string({e.name} v) {{")
    out.append("  switch (v) {")
    for m in e.members:
        out.append(f"    case {e.name}::{_camel(m.name)}: return \"{m.name}\";")
    out += ["  }", "  return \"unknown\";", "}", ""]
    return out


def emit_enums(schema: Schema) -> str:
    out = [_banner("Protocol constants and every code on the wire."), "#pragma once", "",
           "#include <cstddef>", "#include <cstdint>", "", "namespace virhc::proto {", "",
           "/** Protocol version carried in the first byte of every packet. */",
           f"constexpr std::uint8_t kVersion = {schema.version};",
           "/** Largest packet before COBS: header, payload and CRC. */",
           f"constexpr std::size_t kMaxPacket = {schema.max_packet};",
           f"/** Bytes of header ({', '.join(schema.header)}) in front of the payload. */",
           f"constexpr std::size_t kHeaderSize = {schema.header_size};",
           "/** Bytes of CRC-16 behind the payload. */",
           f"constexpr std::size_t kCrcSize = {schema.crc_size};",
           "/** Smallest valid packet: header and CRC around an empty payload. */",
           "constexpr std::size_t kMinPacket = kHeaderSize + kCrcSize;",
           "/** Largest payload that fits in kMaxPacket. */",
           "constexpr std::size_t kMaxPayload = kMaxPacket - kMinPacket;",
           "/** Error::field when no field is to blame. */",
           f"constexpr std::uint8_t kNoField = {schema.no_field};", ""]
    for c in schema.constants:
        out.append(f"/** {_doc(c.doc)} [{c.unit}]. */")
        out.append(f"constexpr double k{_camel(c.name)} = {_double(c.value)};")
    out += ["",
           "/** Message type byte: host -> device 0x01..0x7F, device -> host 0x80..0xFF. */",
           "enum class MsgType : std::uint8_t {"]
    for m in schema.messages:
        out.append(f"  {m.cls} = 0x{m.code:02X},  ///< {_doc(m.doc)}")
    out += ["};", "",
            "/** @brief The catalog name of a message type (\"CONFIGURE\"), \"UNKNOWN\" otherwise. */",
            "constexpr const char* to_string(MsgType v) {", "  switch (v) {"]
    for m in schema.messages:
        out.append(f"    case MsgType::{m.cls}: return \"{m.name}\";")
    out += ["  }", "  return \"UNKNOWN\";", "}", "",
            "/** @brief True iff the device accepts @p v (a host -> device type of the catalog). */",
            "constexpr bool is_request(MsgType v) {",
            "  return " + " || ".join(f"v == MsgType::{m.cls}" for m in schema.messages if m.to_device) + ";",
            "}", ""]
    for e in schema.enums:
        out += _enum_block(e)
    for m in schema.messages:
        ranged = [f for f in m.fields if f.range and not f.is_array]
        if ranged:
            out.append(f"/** Accepted ranges of the scalar {m.name} fields (validate() checks them). */")
        for f in ranged:
            for side, bound, is_open in (("Min", f.range.lo, f.range.lo_open), ("Max", f.range.hi, f.range.hi_open)):
                out.append(f"constexpr double k{m.cls}{_camel(f.name)}{side} = {_double(bound)};")
                out.append(f"constexpr bool k{m.cls}{_camel(f.name)}{side}Open = {'true' if is_open else 'false'};"
                           "  ///< true: the bound itself is refused")
        if ranged:
            out.append("")
    for m in schema.messages:
        if not (m.to_device and m.fields):
            continue
        out.append(f"/** Index of each {m.name} field in wire order: what Error::field names. */")
        out.append(f"enum class {m.cls}Field : std::uint8_t {{")
        out += [f"  {_camel(f.name)} = {i}," for i, f in enumerate(m.fields)]
        out += ["};", ""]
    out += ["}  // namespace virhc::proto", ""]
    return "\n".join(out)


# --- messages.hpp -------------------------------------------------------------------------
def _size_expr(fields: tuple[Field, ...]) -> str:
    terms = []
    for f in fields:
        width = WIRE_TYPES[f.type][0]
        count = _count_expr(f.count)
        terms.append(str(width) if count == "1" else (f"{width} * {count}" if width > 1 else count))
    return " + ".join(terms) if terms else "0"


def _member(f: Field) -> str:
    ctype = WIRE_TYPES[f.type][1]
    unit = f" [{f.unit}]" if f.unit and f.unit != "-" else ""
    note = f"  ///< {_doc(f.doc)}{unit}"
    if f.is_text:
        return f"  char {f.name}[k{_camel(f.name)}Len + 1];{note} (NUL-terminated)"
    if f.is_array:
        return f"  {ctype} {f.name}[{_count_expr(f.count)}];{note}"
    return f"  {ctype} {f.name};{note}"


def _struct(m: Message) -> list[str]:
    direction = "host -> device" if m.to_device else "device -> host"
    out = [f"/** {m.name} ({direction}): {_doc(m.doc)}{'; answered by ' + m.reply if m.reply else ''}. */",
           f"struct {m.cls} {{", f"  static constexpr MsgType kType = MsgType::{m.cls};",
           f"  static constexpr std::size_t kFieldCount = {len(m.fields)};  ///< fields in wire order"]
    for f in m.fields:
        if f.is_text:
            out.append(f"  static constexpr std::size_t k{_camel(f.name)}Len = {f.count};")
    if m.variable:
        out.append(f"  static constexpr std::size_t kMinSize = {_size_expr(m.fields[:-1])};")
        out.append(f"  static constexpr std::size_t kMaxSize = {_size_expr(m.fields)};")
    else:
        out.append(f"  static constexpr std::size_t kSize = {_size_expr(m.fields)};")
        out.append("  static constexpr std::size_t kMinSize = kSize, kMaxSize = kSize;  ///< accepted lengths")
    validated = "true" if m.to_device and m.fields else "false"
    out.append(f"  static constexpr bool kValidated = {validated};  ///< validate() exists for it")
    out += [_member(f) for f in m.fields]
    out += ["};", f"static_assert({m.cls}::{'kMaxSize' if m.variable else 'kSize'} <= kMaxPayload, "
            f"\"{m.name} must fit a packet for this model\");", ""]
    return out


def emit_header(schema: Schema) -> str:
    out = [_banner("The message catalog: structs, codecs, validators."), "#pragma once", "",
           "#include <algorithm>", "#include <cstddef>", "#include <cstdint>", "",
           "#include \"frame.hpp\"", "#include \"protocol_enums.hpp\"",
           "#include \"virhc_model.h\"  // the build's model (CMake VIRHC_MODEL)", "",
           "namespace virhc::proto {", "",
           "/** Model dimensions the array fields are sized by (INFO reports them). */"]
    for dim, meaning in schema.dims:
        out.append(f"constexpr std::size_t k{dim.capitalize()} = VIRHC_{dim.upper()};  ///< {meaning}")
    out.append("")
    for m in schema.messages:
        out += _struct(m)
    device_sizes = ", ".join(f"{m.cls}::kMaxSize" for m in schema.messages if not m.to_device)
    out += ["/** The longest payload a device sends, for this model: a transmit buffer of",
            " * kMaxFrame bytes is mostly unused on a device (the 1024-byte limit is CONFIGURE's",
            " * room to grow with the model), so the firmware's is sized by this. */",
            f"constexpr std::size_t kMaxDevicePayload = std::max({{{device_sizes}}});", ""]
    out += ["/** Why validate() refused a message: the field (its wire index) and a short text. */",
            "struct Refusal {", "  std::uint8_t field = kNoField;", "  const char* message = \"\";", "};", "",
            "/**",
            " * @brief encode(): write the payload of @p msg (at least kMaxPayload bytes) and return its",
            " * length; values are written as they are (NaN included). decode(): false (and @p out",
            " * untouched) unless @p len is exactly the message's size; text fields come out",
            " * NUL-terminated and zero-filled after the text.",
            " * @{", " */"]
    for m in schema.messages:
        out.append(f"std::size_t encode(const {m.cls}& msg, std::uint8_t* payload);")
        out.append(f"bool decode(const std::uint8_t* payload, std::size_t len, {m.cls}* out);")
    out += ["/** @} */", "",
            "/**",
            " * @brief validate(): true if every field of a request is within its own range, code",
            " * set and flag bits (protocol.md section 9); else false and @p why names the first",
            " * field in wire order that is not. Relations between fields are the core's to check.",
            " * @{", " */"]
    for m in schema.messages:
        if m.to_device and m.fields:
            out.append(f"bool validate(const {m.cls}& msg, Refusal* why);")
    out += ["/** @} */", "",
            "/**",
            " * @brief Encode @p msg as a complete frame (COBS and the trailing 0x00) into @p out.",
            " * @return bytes written, or 0 if they do not fit in @p cap (kMaxFrame always suffices).",
            " */",
            "template <class T>",
            "std::size_t encode_message(const T& msg, std::uint8_t seq, std::uint8_t* out, std::size_t cap) {",
            "  std::uint8_t payload[kMaxPayload];",
            "  const std::size_t len = encode(msg, payload);",
            "  return encode_frame(T::kType, seq, payload, len, out, cap);",
            "}", "",
            "/** X-macro over every message struct, for code that treats them all alike (tests, fuzzers). */",
            "#define VIRHC_PROTO_MESSAGES(X) \\"]
    out += [f"  X({m.cls}) \\" for m in schema.messages]
    out[-1] = out[-1][:-2]
    out += ["",
            "/** A message struct as a value: what for_each_message() and visit_message() pass. */",
            "template <class T>",
            "struct MessageTag {",
            "  using type = T;",
            "};", "",
            "/** @brief Call @p f with MessageTag<T>{} for every message struct T of the catalog. */",
            "template <class F>",
            "void for_each_message(F&& f) {",
            "#define VIRHC_PROTO_EACH(T) f(MessageTag<T>{});",
            "  VIRHC_PROTO_MESSAGES(VIRHC_PROTO_EACH)",
            "#undef VIRHC_PROTO_EACH",
            "}", "",
            "/** @brief Call @p f with MessageTag<T>{} for the struct of @p type; false if it is not in the catalog. */",
            "template <class F>",
            "bool visit_message(MsgType type, F&& f) {",
            "  switch (type) {",
            "#define VIRHC_PROTO_CASE(T) \\",
            "  case T::kType:            \\",
            "    f(MessageTag<T>{});      \\",
            "    return true;",
            "    VIRHC_PROTO_MESSAGES(VIRHC_PROTO_CASE)",
            "#undef VIRHC_PROTO_CASE",
            "  }",
            "  return false;",
            "}", "",
            "}  // namespace virhc::proto", ""]
    return "\n".join(out)


# --- messages.cpp -------------------------------------------------------------------------
def _io(m: Message, f: Field, write: bool) -> list[str]:
    fn = f.type
    if f.is_text:
        length = f"{m.cls}::k{_camel(f.name)}Len"
        return [f"  w.chars(m.{f.name}, {length});" if write else f"  r.chars(out->{f.name}, {length});"]
    if f.is_array:
        n = _count_expr(f.count)
        body = f"w.{fn}(m.{f.name}[i]);" if write else f"out->{f.name}[i] = r.{fn}();"
        return [f"  for (std::size_t i = 0; i < {n}; ++i) {body}"]
    return [f"  w.{fn}(m.{f.name});" if write else f"  out->{f.name} = r.{fn}();"]


def _codec(m: Message) -> list[str]:
    out = [f"// --- {m.name} " + "-" * max(3, 80 - 8 - len(m.name))]
    arg = "m" if m.fields else ""
    out.append(f"std::size_t encode(const {m.cls}&{' ' + arg if arg else ''}, std::uint8_t*{' payload' if arg else ''}) {{")
    if not m.fields:
        out += ["  return 0;", "}", ""]
    else:
        out.append("  Writer w(payload, kMaxPayload);")
        for f in m.fields:
            if f.variable:
                # No NUL and no padding: the payload length carries the text length.
                out.append(f"  const std::size_t n = text_length(m.{f.name}, {m.cls}::k{_camel(f.name)}Len);")
                out.append(f"  w.bytes(reinterpret_cast<const std::uint8_t*>(m.{f.name}), n);")
            else:
                out += _io(m, f, write=True)
        size = f"{m.cls}::kMinSize + n" if m.variable else f"{m.cls}::kSize"
        out += [f"  return finish(w, {size});", "}", ""]
    out.append(f"bool decode(const std::uint8_t*{' payload' if m.fields else ''}, std::size_t len, "
               f"{m.cls}*{' out' if m.fields else ''}) {{")
    if not m.fields:
        out += ["  return len == 0;", "}", ""]
        return out
    if m.variable:
        out.append(f"  if (len < {m.cls}::kMinSize || len > {m.cls}::kMaxSize) return false;")
    else:
        out.append(f"  if (len != {m.cls}::kSize) return false;")
    out.append("  Reader r(payload, len);")
    for f in m.fields:
        if f.variable:
            length = f"{m.cls}::k{_camel(f.name)}Len"
            out.append(f"  const std::size_t n = len - {m.cls}::kMinSize;")
            out.append(f"  r.chars(out->{f.name}, n);")
            out.append(f"  std::memset(out->{f.name} + n, 0, {length} + 1 - n);")
        else:
            out += _io(m, f, write=False)
    out += ["  return r.ok() && r.remaining() == 0;", "}", ""]
    return out


def _range_check(value: str, rng: Range) -> str:
    return (f"within({value}, {_double(rng.lo)}, {_double(rng.hi)}, "
            f"{'true' if rng.lo_open else 'false'}, {'true' if rng.hi_open else 'false'})")


def _refusal_text(text: str) -> str:
    if len(text) > _MAX_REFUSAL_TEXT:
        raise ValueError(f"refusal text {text!r} is over {_MAX_REFUSAL_TEXT} characters (ERROR.message)")
    return text


def _validator(schema: Schema, m: Message) -> list[str]:
    out = [f"bool validate(const {m.cls}& m, Refusal* why) {{"]
    checks = 0
    for f in m.fields:
        fid = f"{m.cls}Field::{_camel(f.name)}"
        unit = f" {f.unit}" if f.unit in _SHORT_UNITS else ""
        if f.enum:
            snake = "".join("_" + c.lower() if c.isupper() else c for c in f.enum).lstrip("_")
            text = _refusal_text(f"{f.name}: unknown code")
            out.append(f"  if (!is_{snake}(m.{f.name})) return refuse(why, {fid}, \"{text}\");")
            checks += 1
        if f.flags:
            text = _refusal_text(f"{f.name}: reserved bits set")
            out.append(f"  if ((m.{f.name} & ~k{f.flags}Mask) != 0) return refuse(why, {fid}, \"{text}\");")
            checks += 1
        if f.range and not f.is_array:
            text = _refusal_text(f"{f.name} must be in {f.range.text()}{unit}")
            out.append(f"  if (!{_range_check('m.' + f.name, f.range)}) return refuse(why, {fid}, \"{text}\");")
            checks += 1
        elif f.range or f.segments:
            segments = f.segments or ((f.count, f.range),)
            fixed, symbolic = 0, []  # the running start index, folded where it is a number
            for count, rng in segments:
                start = " + ".join(symbolic + ([str(fixed)] if fixed or not symbolic else []))
                if isinstance(count, int):
                    fixed += count
                else:
                    symbolic.append(_count_expr(count))
                end = " + ".join(symbolic + ([str(fixed)] if fixed or not symbolic else []))
                text = _refusal_text(f"{f.name}: a value is outside {rng.text()}" if f.segments
                                     else f"{f.name} must be in {rng.text()}{unit}")
                out.append(f"  for (std::size_t i = {start}; i < {end}; ++i)")
                out.append(f"    if (!{_range_check(f'm.{f.name}[i]', rng)}) return refuse(why, {fid}, \"{text}\");")
                checks += 1
    if not checks:
        out.append("  (void)m;")
        out.append("  (void)why;")
    out += ["  return true;", "}", ""]
    return out


def emit_source(schema: Schema) -> str:
    out = [_banner("Encoders, decoders and validators of every message."),
           "#include \"messages.hpp\"", "", "#include <cstring>", "", "#include \"wire.hpp\"", "",
           "namespace virhc::proto {", "namespace {", "",
           "// A size mismatch is a generator bug; report an empty payload rather than a malformed one.",
           "std::size_t finish(const Writer& w, std::size_t expected) {",
           "  return (w.ok() && w.size() == expected) ? w.size() : 0;", "}", "",
           "[[maybe_unused]] std::size_t text_length(const char* s, std::size_t cap) {",
           "  std::size_t n = 0;", "  while (n < cap && s[n] != '\\0') ++n;", "  return n;", "}", "",
           "// NaN fails every comparison, so it is outside every range.",
           "[[maybe_unused]] bool within(double v, double lo, double hi, bool lo_open, bool hi_open) {",
           "  const bool above = lo_open ? v > lo : v >= lo;",
           "  const bool below = hi_open ? v < hi : v <= hi;",
           "  return above && below;", "}", "",
           "template <class FieldId>",
           "bool refuse(Refusal* why, FieldId field, const char* message) {",
           "  why->field = static_cast<std::uint8_t>(field);",
           "  why->message = message;",
           "  return false;", "}", "",
           "}  // namespace", ""]
    for m in schema.messages:
        out += _codec(m)
    out.append("// --- validators " + "-" * 64)
    for m in schema.messages:
        if m.to_device and m.fields:
            out += _validator(schema, m)
    out += ["}  // namespace virhc::proto", ""]
    return "\n".join(out)


# --- message_text.{hpp,cpp}: the text form the vector tests compare -----------------------
def emit_text_header(schema: Schema) -> str:
    out = [_banner("A text form of every message, for tests (not built into firmware)."),
           "#pragma once", "", "#include <cstddef>", "", "#include \"messages.hpp\"", "",
           "namespace virhc::proto {", "",
           "/**",
           " * @brief `name=value ...` in wire order into @p out (NUL-terminated, cut at @p cap):",
           " * integers in decimal, doubles as %.17g, arrays comma-separated, texts as hex bytes.",
           " * virhc/host/protocol.py message_text() writes the same, so the codecs compare decoded values.",
           " * @{", " */"]
    out += [f"void to_text(const {m.cls}& msg, char* out, std::size_t cap);" for m in schema.messages]
    out += ["/** @} */", "", "}  // namespace virhc::proto", ""]
    return "\n".join(out)


def emit_text_source(schema: Schema) -> str:
    out = [_banner("A text form of every message, for tests."), "#include \"message_text.hpp\"", "",
           "#include <cinttypes>", "#include <cstdarg>", "#include <cstdio>", "#include <cstring>", "",
           "namespace virhc::proto {", "namespace {", "",
           "struct Text {", "  char* out;", "  std::size_t cap;", "  std::size_t len = 0;",
           "  void add(const char* fmt, ...) {",
           "    if (len + 1 >= cap) return;",
           "    va_list args;", "    va_start(args, fmt);",
           "    const int n = std::vsnprintf(out + len, cap - len, fmt, args);",
           "    va_end(args);",
           "    if (n > 0) len = len + static_cast<std::size_t>(n) < cap ? len + static_cast<std::size_t>(n) : cap - 1;",
           "  }", "};", "", "}  // namespace", ""]
    for m in schema.messages:
        out.append(f"void to_text(const {m.cls}&{' m' if m.fields else ''}, char* out, std::size_t cap) {{")
        out += ["  out[0] = '\\0';"] + (["  Text t{out, cap};"] if m.fields else ["  (void)cap;"])
        for i, f in enumerate(m.fields):
            sep = " " if i else ""
            out.append(f"  t.add(\"{sep}{f.name}=\");")
            if f.is_text:
                out.append(f"  for (std::size_t i = 0; m.{f.name}[i] != '\\0'; ++i) "
                           f"t.add(\"%02x\", static_cast<unsigned>(static_cast<unsigned char>(m.{f.name}[i])));")
            elif f.is_array:
                out.append(f"  for (std::size_t i = 0; i < {_count_expr(f.count)}; ++i) "
                           f"t.add(i ? \",%.17g\" : \"%.17g\", m.{f.name}[i]);")
            elif f.type == "f64":
                out.append(f"  t.add(\"%.17g\", m.{f.name});")
            else:
                out.append(f"  t.add(\"%\" PRIu64, static_cast<std::uint64_t>(m.{f.name}));")
        out += ["}", ""]
    out += ["}  // namespace virhc::proto", ""]
    return "\n".join(out)


def emit_protocol_cpp(schema: Schema) -> dict[str, str]:
    """Relative path -> content of every generated C++ file."""
    return {
        f"{OUT_DIR}/protocol_enums.hpp": emit_enums(schema),
        f"{OUT_DIR}/messages.hpp": emit_header(schema),
        f"{OUT_DIR}/messages.cpp": emit_source(schema),
        f"{OUT_DIR}/message_text.hpp": emit_text_header(schema),
        f"{OUT_DIR}/message_text.cpp": emit_text_source(schema),
    }
