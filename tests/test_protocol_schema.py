"""The protocol is one description: growing it is one schema edit, and everything generated
from the schema follows it.

* On a copy of ``virhc.codegen.protocol.SCHEMA`` with one more CONFIGURE field (``with_field``)
  and one more message, the Python codec (``virhc.host.protocol.build_codec``) and the C++ codec
  generated from the copy (``emit_protocol_cpp``, compiled here with the hand-written
  framing sources) carry the new field, agree on its bytes and its text form, and both
  refuse it outside its range, naming its index.
* Every enum member, message code, field, range and default of the checked-in schema is in
  the generated C++ (or, for the defaults, which the C++ does not carry, accepted by the
  generated validators and the Python codec's defaults).
* ``python -m virhc codegen --check`` passes on the checked-in tree and names an altered
  generated protocol file.
"""
from __future__ import annotations

import dataclasses
import math
import re
import shutil
import struct
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from virhc.models import CRANE
from virhc.codegen.protocol import MODEL_DEFAULT, SCHEMA, Field, Message, Range, Schema, model_defaults, model_dims, with_field
from virhc.codegen.protocol.emit_cpp import OUT_DIR, emit_protocol_cpp
from virhc.codegen.protocol.schema import WIRE_TYPES, snake_to_camel
from virhc.host import protocol as p

ROOT = Path(__file__).resolve().parent.parent
GENERATED = ROOT / OUT_DIR
CXX = shutil.which("c++") or shutil.which("g++") or shutil.which("clang++")

# The new CONFIGURE field: a settling time, half-open range, after watchdog_s (the last
# field), so its index is the old field count.
SETTLE = Field("settle_s", "f64", "time the payload may take to settle after START", unit="s",
               range=Range(0.0, 5.0, hi_open=True), default=0.5)
# The new message: a request with a ranged array and a flags field.
TUNE = Message("TUNE", 0x12, True, "adjusts a running controller", reply="ACK or ERROR", fields=(
    Field("scale", "f64", "gain scale per input", unit="-", count="nu", range=Range(0.1, 10.0),
          default=1.0),
    Field("options", "u8", "options", flags="ConfigureFlags", default=0),
))
OLD_CONFIGURE = SCHEMA.message("CONFIGURE")
SETTLE_INDEX = len(OLD_CONFIGURE.fields)


def grown_schema() -> Schema:
    s = with_field(SCHEMA, "CONFIGURE", SETTLE)
    return Schema(s.version, s.max_packet, s.header, s.enums, s.messages + (TUNE,), s.dims, s.no_field)


NEW = grown_schema()
CODEC = p.build_codec(NEW)


# --- a minimal codec over any Codec: the same generic helpers virhc.host.protocol uses -------------
def encode(codec: p.Codec, msg: Any) -> bytes:
    return codec.encode_payload(msg)


def decode(codec: p.Codec, cls: type, payload: bytes) -> Any:
    return codec.decode_payload(int(cls.TYPE), payload)


# --- (a) Python --------------------------------------------------------------------------------
def test_the_copy_changes_only_what_was_added() -> None:
    assert [f.name for f in NEW.message("CONFIGURE").fields] == [f.name for f in OLD_CONFIGURE.fields] + ["settle_s"]
    assert NEW.message("CONFIGURE").index("settle_s") == SETTLE_INDEX == 23  # after substeps (22)
    # The checked-in schema and codec are untouched.
    assert "settle_s" not in [f.name for f in SCHEMA.message("CONFIGURE").fields]
    assert "settle_s" not in [s.name for s in p.Configure.LAYOUT]
    for m in SCHEMA.messages:
        if m.name != "CONFIGURE":
            assert NEW.message(m.name) == m


def test_python_codec_of_the_copy_round_trips_the_new_field() -> None:
    Configure = CODEC.classes["Configure"]
    assert CODEC.payload_size(Configure) == p.payload_size(p.Configure) + WIRE_TYPES["f64"][0]
    assert CODEC.payload_size(Configure) == NEW.message("CONFIGURE").size(p.DIMS) == 475 + 8
    # The field index enum has it, at the end; the old indices are unchanged.
    Field_ = CODEC.field_ids["ConfigureField"]
    assert int(Field_.SETTLE_S) == SETTLE_INDEX
    assert {k: int(v) for k, v in Field_.__members__.items() if k != "SETTLE_S"} == \
        {k: int(v) for k, v in p.ConfigureField.__members__.items()}
    # Default from the schema, and a round trip with a non-default value.
    assert Configure().settle_s == 0.5
    msg = Configure(rate_hz=20.0, settle_s=1.25)
    payload = encode(CODEC, msg)
    assert payload[:-8] == p.encode_payload(p.Configure(rate_hz=20.0))  # the old layout, then the new field
    assert payload[-8:] == struct.pack("<d", 1.25)
    got = decode(CODEC, Configure, payload)
    assert got == msg and got.settle_s == 1.25
    assert p.message_text(got).endswith(" settle_s=1.25")


def test_python_refusal_honours_the_new_range() -> None:
    Configure = CODEC.classes["Configure"]
    assert p.refusal(Configure(), CODEC) is None
    for ok in (0.0, 4.999):
        assert p.refusal(Configure(settle_s=ok), CODEC) is None
    for bad in (-1e-9, 5.0, math.nan, math.inf):  # 5 itself: the range is open there
        assert p.refusal(Configure(settle_s=bad), CODEC) == (SETTLE_INDEX, "settle_s")
    # An earlier field is still named first.
    assert p.refusal(Configure(rate_hz=0.0, settle_s=9.0), CODEC) == (4, "rate_hz")


def test_python_codec_of_the_copy_has_the_new_message() -> None:
    Tune = CODEC.classes["Tune"]
    assert int(Tune.TYPE) == 0x12 and CODEC.msg_type.TUNE == 0x12 and CODEC.by_type[0x12] is Tune
    assert CODEC.payload_size(Tune) == 8 * p.NU + 1
    assert [m.name for m in CODEC.field_ids["TuneField"]] == ["SCALE", "OPTIONS"]
    msg = Tune(scale=(0.5, 2.0), options=p.CFG_COLD_START)
    assert decode(CODEC, Tune, encode(CODEC, msg)) == msg
    assert Tune().scale == (1.0,) * p.NU
    assert p.refusal(msg, CODEC) is None
    assert p.refusal(Tune(scale=(0.5, 10.5)), CODEC) == (0, "scale")
    assert p.refusal(Tune(options=0x80), CODEC) == (1, "options")
    assert 0x12 not in p.MSG_TYPES  # the real catalog does not have it


# --- (b) C++ generated from the copy ---------------------------------------------------------
MAIN = r"""
// Decodes a payload given in hex with the generated decoder, prints to_text, validate()'s
// verdict and the re-encoded payload in hex.
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "message_text.hpp"
#include "messages.hpp"

using namespace virhc::proto;

namespace {
std::size_t from_hex(const char* hex, std::uint8_t* out, std::size_t cap) {
  const std::size_t n = std::strlen(hex) / 2;
  if (n > cap) std::exit(3);
  for (std::size_t i = 0; i < n; ++i) {
    char byte[3] = {hex[2 * i], hex[2 * i + 1], 0};
    out[i] = static_cast<std::uint8_t>(std::strtoul(byte, nullptr, 16));
  }
  return n;
}

template <class T>
int run(const char* hex) {
  static std::uint8_t payload[kMaxPayload + 64];
  const std::size_t len = from_hex(hex, payload, sizeof payload);
  static T msg;
  if (!decode(payload, len, &msg)) {
    std::printf("DECODE FAILED len=%zu size=%zu\n", len, static_cast<std::size_t>(T::kSize));
    return 1;
  }
  static char text[8192];
  to_text(msg, text, sizeof text);
  std::printf("TEXT %s\n", text);
  Refusal why;
  if (validate(msg, &why)) {
    std::printf("VALID\n");
  } else {
    std::printf("REFUSED %u %s\n", static_cast<unsigned>(why.field), why.message);
  }
  static std::uint8_t again[kMaxPayload];
  const std::size_t n = encode(msg, again);
  std::printf("HEX ");
  for (std::size_t i = 0; i < n; ++i) std::printf("%02x", again[i]);
  std::printf("\nSIZE %zu\n", static_cast<std::size_t>(T::kSize));
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) return 2;
  if (std::strcmp(argv[1], "CONFIGURE") == 0) return run<Configure>(argv[2]);
  if (std::strcmp(argv[1], "TUNE") == 0) return run<Tune>(argv[2]);
  if (std::strcmp(argv[1], "MEASUREMENT") == 0) return run<Measurement>(argv[2]);
  return 2;
}
"""


@pytest.fixture(scope="module")
def grown_cpp(tmp_path_factory) -> Path:
    """The C++ codec generated from the grown schema, compiled with a small test main."""
    if CXX is None:
        pytest.skip("no C++ compiler (c++, g++ or clang++) on PATH")
    out = tmp_path_factory.mktemp("grown_protocol")
    for rel, text in emit_protocol_cpp(NEW).items():
        (out / Path(rel).name).write_text(text)
    (out / "main.cpp").write_text(MAIN)
    # What CMake configures from cmake/virhc_model.h.in for VIRHC_MODEL=crane.
    template = (ROOT / "cmake" / "virhc_model.h.in").read_text()
    (out / "virhc_model.h").write_text(
        template.replace("@VIRHC_MODEL_UPPER@", "CRANE").replace("@VIRHC_MODEL@", "crane"))
    sources = [out / "main.cpp", out / "messages.cpp", out / "message_text.cpp",
               *(ROOT / "runtime" / "protocol" / f"{n}.cpp" for n in ("cobs", "crc16", "frame"))]
    exe = out / "grown_codec"
    cmd = [CXX, "-std=c++17", "-O0", "-Wall", "-Wextra", "-Werror", "-fno-exceptions",
           f"-I{out}", f"-I{ROOT / 'runtime' / 'protocol'}", f"-I{ROOT / 'generated_c'}",
           *map(str, sources), "-o", str(exe)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, f"the generated C++ of the grown schema does not compile:\n{proc.stderr[-4000:]}"
    return exe


def run_cpp(exe: Path, name: str, payload: bytes) -> dict[str, str]:
    proc = subprocess.run([str(exe), name, payload.hex()], capture_output=True, text=True, timeout=30)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    out: dict[str, str] = {}
    for line in proc.stdout.splitlines():
        key, _, rest = line.partition(" ")
        out[key] = rest
    return out


def test_generated_cpp_of_the_copy_has_the_new_field(grown_cpp: Path) -> None:
    src = {Path(rel).name: text for rel, text in emit_protocol_cpp(NEW).items()}
    assert "  double settle_s;" in src["messages.hpp"]
    assert "SettleS = 23," in src["protocol_enums.hpp"]
    assert "Tune = 0x12," in src["protocol_enums.hpp"] and "struct Tune {" in src["messages.hpp"]
    assert "kConfigureSettleSMax = 5.0;" in src["protocol_enums.hpp"]
    assert "kConfigureSettleSMaxOpen = true;" in src["protocol_enums.hpp"]


@pytest.mark.parametrize("settle", [0.5, 0.0, 4.75, 1.0 / 3.0])
def test_cpp_and_python_codecs_of_the_copy_agree(grown_cpp: Path, settle: float) -> None:
    Configure = CODEC.classes["Configure"]
    msg = Configure(controller=1, flags=3, horizon=300, rate_hz=12.5, tolerance=1e-9,
                    q_diag=tuple(0.5 * i for i in range(p.NX)), settle_s=settle)
    payload = encode(CODEC, msg)
    out = run_cpp(grown_cpp, "CONFIGURE", payload)
    assert int(out["SIZE"]) == len(payload) == CODEC.payload_size(Configure)
    assert out["TEXT"] == p.message_text(msg)
    assert bytes.fromhex(out["HEX"]) == payload
    assert out["VALID"] == ""


@pytest.mark.parametrize("settle", [-0.001, 5.0, 1e300, math.nan, -math.inf])
def test_cpp_validate_refuses_the_new_field_naming_its_index(grown_cpp: Path, settle: float) -> None:
    Configure = CODEC.classes["Configure"]
    msg = Configure(settle_s=settle)
    assert p.refusal(msg, CODEC) == (SETTLE_INDEX, "settle_s")
    out = run_cpp(grown_cpp, "CONFIGURE", encode(CODEC, msg))
    field, _, text = out["REFUSED"].partition(" ")
    assert int(field) == SETTLE_INDEX and "settle_s" in text
    assert out["TEXT"] == p.message_text(msg)
    assert bytes.fromhex(out["HEX"]) == encode(CODEC, msg)  # NaN bit pattern kept


def test_cpp_of_the_copy_still_refuses_the_old_fields(grown_cpp: Path) -> None:
    Configure = CODEC.classes["Configure"]
    out = run_cpp(grown_cpp, "CONFIGURE", encode(CODEC, Configure(watchdog_s=0.0, settle_s=9.0)))
    assert int(out["REFUSED"].split()[0]) == int(p.ConfigureField.WATCHDOG_S)
    # The old CONFIGURE length is now the wrong length.
    proc = subprocess.run([str(grown_cpp), "CONFIGURE", p.encode_payload(p.Configure()).hex()],
                          capture_output=True, text=True, timeout=30)
    assert proc.returncode == 1 and "DECODE FAILED" in proc.stdout


def test_cpp_and_python_agree_on_the_new_message(grown_cpp: Path) -> None:
    Tune = CODEC.classes["Tune"]
    for msg, refused in ((Tune(scale=(0.25, 7.5), options=2), None), (Tune(scale=(0.25, 0.0)), 0),
                         (Tune(options=0x40), 1)):
        out = run_cpp(grown_cpp, "TUNE", encode(CODEC, msg))
        assert out["TEXT"] == p.message_text(msg)
        assert bytes.fromhex(out["HEX"]) == encode(CODEC, msg)
        if refused is None:
            assert "VALID" in out and p.refusal(msg, CODEC) is None
        else:
            assert int(out["REFUSED"].split()[0]) == refused == p.refusal(msg, CODEC)[0]


@pytest.mark.parametrize("flags", [0, 1, 2, 0x80, 0xFE])
def test_cpp_measurement_flags_match_python(grown_cpp: Path, flags: int) -> None:
    msg = p.Measurement(tick=3, time=0.3, flags=flags, q=(0.0, -0.5, 0.125, 1.0))
    out = run_cpp(grown_cpp, "MEASUREMENT", p.encode_payload(msg))
    assert out["TEXT"] == p.message_text(msg)
    want = p.refusal(msg)
    if want is None:
        assert "VALID" in out and flags in (0, 1)
    else:
        assert want == (2, "flags") and int(out["REFUSED"].split()[0]) == 2


# --- the checked-in generated C++ reflects every part of the schema ---------------------------
def _generated(name: str) -> str:
    return (GENERATED / name).read_text()


def _double(x: float) -> str:
    text = repr(float(x))
    return text if ("e" in text or "." in text) else text + ".0"


def test_checked_in_cpp_is_what_the_schema_generates() -> None:
    for rel, text in emit_protocol_cpp(SCHEMA).items():
        assert (ROOT / rel).read_text() == text, f"{rel} is stale: run python -m virhc codegen"


def test_every_enum_member_and_message_code_is_in_protocol_enums() -> None:
    enums = _generated("protocol_enums.hpp")
    assert f"constexpr std::uint8_t kVersion = {SCHEMA.version};" in enums
    assert f"constexpr std::size_t kMaxPacket = {SCHEMA.max_packet};" in enums
    assert f"constexpr std::uint8_t kNoField = {SCHEMA.no_field};" in enums
    for m in SCHEMA.messages:
        assert f"  {m.cls} = 0x{m.code:02X}," in enums, m.name
        assert f'case MsgType::{m.cls}: return "{m.name}";' in enums
    for e in SCHEMA.enums:
        if e.flags:
            for mem in e.members:
                assert (f"constexpr std::uint8_t k{snake_to_camel(e.prefix)}{snake_to_camel(mem.name)} = "
                        f"0x{mem.value:02X};") in enums, (e.name, mem.name)
            assert f"constexpr std::uint8_t k{e.name}Mask = 0x{e.mask:02X};" in enums
            continue
        block = re.search(rf"enum class {e.name} : std::uint8_t \{{(.*?)\n\}};", enums, re.S)
        assert block, e.name
        got = dict(re.findall(r"^\s+(\w+) = (\d+),", block.group(1), re.M))
        assert got == {snake_to_camel(mem.name): str(mem.value) for mem in e.members}, e.name
        for mem in e.members:
            assert f'case {e.name}::{snake_to_camel(mem.name)}: return "{mem.name}";' in enums


def test_every_field_is_in_the_structs_and_field_indices() -> None:
    header, enums = _generated("messages.hpp"), _generated("protocol_enums.hpp")
    for m in SCHEMA.messages:
        body = re.search(rf"struct {m.cls} \{{(.*?)\n\}};", header, re.S)
        assert body, m.name
        assert f"kFieldCount = {len(m.fields)};" in body.group(1)
        members = re.findall(r"^  (?:std::)?\w+ (\w+)(?:\[[^\]]+\])?;", body.group(1), re.M)
        assert members == [f.name for f in m.fields], m.name
        size = "kMaxSize" if m.variable else "kSize"
        assert re.search(rf"{size} = [^;]+;", body.group(1))
        if m.to_device and m.fields:
            block = re.search(rf"enum class {m.cls}Field : std::uint8_t \{{(.*?)\n\}};", enums, re.S)
            assert block, m.name
            got = re.findall(r"^\s+(\w+) = (\d+),", block.group(1), re.M)
            assert got == [(snake_to_camel(f.name), str(i)) for i, f in enumerate(m.fields)]


def test_every_range_code_and_flag_check_is_in_the_validators() -> None:
    source = _generated("messages.cpp")
    for m in SCHEMA.messages:
        if not (m.to_device and m.fields):
            assert f"bool validate(const {m.cls}&" not in source
            continue
        body = re.search(rf"bool validate\(const {m.cls}& m, Refusal\* why\) \{{(.*?)\n\}}", source, re.S)
        assert body, m.name
        text = body.group(1)
        for f in m.fields:
            fid = f"{m.cls}Field::{snake_to_camel(f.name)}"
            if f.enum:
                snake = re.sub(r"(?<!^)([A-Z])", r"_\1", f.enum).lower()
                assert f"is_{snake}(m.{f.name})" in text and fid in text, (m.name, f.name)
            if f.flags:
                assert f"(m.{f.name} & ~k{f.flags}Mask) != 0" in text, (m.name, f.name)
            ranges = [r for _, r in f.segments] if f.segments else ([f.range] if f.range else [])
            for r in ranges:
                value = f"m.{f.name}[i]" if f.is_array else f"m.{f.name}"
                call = (f"within({value}, {_double(r.lo)}, {_double(r.hi)}, {str(r.lo_open).lower()}, "
                        f"{str(r.hi_open).lower()})")
                assert call in text, (m.name, f.name, call)
            checked = bool(f.enum or f.flags or ranges)
            assert (fid in text) == checked, (m.name, f.name)


def test_scalar_range_constants_are_in_protocol_enums() -> None:
    enums = _generated("protocol_enums.hpp")
    for m in SCHEMA.messages:
        for f in m.fields:
            if f.range and not f.is_array:
                name = f"k{m.cls}{snake_to_camel(f.name)}"
                assert f"constexpr double {name}Min = {_double(f.range.lo)};" in enums
                assert f"constexpr double {name}Max = {_double(f.range.hi)};" in enums
                assert f"constexpr bool {name}MinOpen = {str(f.range.lo_open).lower()};" in enums
                assert f"constexpr bool {name}MaxOpen = {str(f.range.hi_open).lower()};" in enums


def test_defaults_are_accepted_by_the_generated_validators(grown_cpp: Path) -> None:
    """The C++ codec carries no defaults (a client's business); what the schema's defaults
    must satisfy is every own-range check, in both codecs. (The grown copy contains every
    checked-in field and check unchanged, so its binary stands for the checked-in code.)"""
    Configure = CODEC.classes["Configure"]
    default = Configure()
    for spec in Configure.LAYOUT:
        d = spec.field.default
        if d == MODEL_DEFAULT:  # the model description's (params, limits, tuning, rate, ...)
            want = model_defaults(CRANE)[spec.name]
            if not spec.array:  # a scalar the model gives as a 1-tuple
                want = type(getattr(default, spec.name))(want[0])
        else:
            want = (tuple(map(float, d)) if isinstance(d, tuple) else (float(d),) * spec.count) if spec.array else d
        assert getattr(default, spec.name) == want, spec.name
    out = run_cpp(grown_cpp, "CONFIGURE", encode(CODEC, default))
    assert "VALID" in out and out["TEXT"] == p.message_text(default)
    out = run_cpp(grown_cpp, "MEASUREMENT", p.encode_payload(p.Measurement()))
    assert "VALID" in out and "flags=1" in out["TEXT"]


# --- python -m virhc codegen --check ------------------------------------------------------------------
def _check(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "virhc", "codegen", "--check", *args], capture_output=True,
                          text=True, cwd=ROOT, timeout=600)


def test_codegen_check_passes_and_names_an_altered_protocol_file(monkeypatch, capsys) -> None:
    proc = _check()
    assert proc.returncode == 0, proc.stderr
    assert "protocol files up to date" in proc.stdout
    # The generator wants one file to differ from the checked-in one (the tree is not touched).
    import virhc.codegen.__main__ as cli
    from virhc.codegen.protocol import generate

    real = generate.protocol_files
    target = GENERATED / "protocol_enums.hpp"

    def altered() -> dict:
        files = real()
        files[target] = files[target].replace("kVersion = ", "kVersion =  ", 1)
        return files

    monkeypatch.setattr(generate, "protocol_files", altered)
    assert cli.main(["--check", "--model", "crane"]) == 1  # protocol files are checked whatever the models
    err = capsys.readouterr().err
    assert f"{OUT_DIR}/protocol_enums.hpp" in err
    assert "messages.hpp" not in err and "protocol_vectors.txt" not in err


NEGATIVE_NAN = struct.unpack("<d", struct.pack("<Q", 0xFFF8000000000000))[0]


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, -0.0, 5e-324, 1.7976931348623157e308])
def test_cpp_and_python_texts_agree_on_special_doubles(grown_cpp: Path, value: float) -> None:
    msg = p.Measurement(tick=1, time=value, flags=1, q=(value, 0.0, 0.0, 1.0))  # (-nan: below)
    out = run_cpp(grown_cpp, "MEASUREMENT", p.encode_payload(msg))
    assert out["TEXT"] == p.message_text(msg)
    assert bytes.fromhex(out["HEX"]) == p.encode_payload(msg)


def test_cpp_and_python_texts_agree_on_a_negative_nan(grown_cpp: Path) -> None:
    msg = p.Measurement(tick=1, time=NEGATIVE_NAN, flags=1, q=(0.0, 0.0, 0.0, 1.0))
    out = run_cpp(grown_cpp, "MEASUREMENT", p.encode_payload(msg))
    assert bytes.fromhex(out["HEX"]) == p.encode_payload(msg)  # the bits agree; only the text differs
    assert out["TEXT"] == p.message_text(msg)


# --- another model: the codec follows its dimensions and defaults ------------------------------
def test_the_codec_of_another_model_has_its_sizes_and_defaults() -> None:
    """pendcart (nq 2, nx 4, nu 1, np 4): every array, length and default from its description."""
    from virhc.models import PENDCART
    from virhc.codegen.protocol import model_dims

    dims, defaults = model_dims(PENDCART), model_defaults(PENDCART)
    codec = p.build_codec(SCHEMA, dims, defaults)
    Configure, Measurement = codec.classes["Configure"], codec.classes["Measurement"]
    msg = Configure()
    assert len(msg.q_diag) == 4 and len(msg.r_diag) == 1 and len(msg.limits) == 3 and len(msg.meas_std) == 2
    assert msg.params == tuple(PENDCART.params.values())
    assert msg.limits == (PENDCART.limit("xc").min, PENDCART.limit("xc").max, PENDCART.limit("xc").speed)
    assert p.refusal(msg, codec) is None  # the model's defaults are within every range
    back = codec.decode_payload(int(Configure.TYPE), codec.encode_payload(msg))
    assert back == msg
    assert codec.payload_size(Configure) == SCHEMA.message("CONFIGURE").size(dims) < p.payload_size(p.Configure)
    assert codec.payload_size(Measurement) == 4 + 8 + 1 + 8 * 2


def test_an_info_of_other_sizes_decodes_with_the_sizes_it_reports() -> None:
    """INFO's arrays follow the sizes it carries before them, so a host with another model's
    codec still reads who the firmware is (and can refuse it by name); any other message of
    the wrong length stays bad_length."""
    from virhc.models import get_model

    pendcart = p.build_codec(SCHEMA, model_dims(get_model("pendcart")), model_defaults(get_model("pendcart")))
    crane_info = p.Info(model_name="crane", nq=4, nx=8, nu=2, ny=2, nr=5, param_names="m,g,c,h0",
                        input_min=(-1.0, 0.3), input_max=(1.0, 1.5), input_speed_max=(3.0, 2.0))
    got = pendcart.decode_payload(int(p.MsgType.INFO), p.encode_payload(crane_info))
    assert type(got) is pendcart.classes["Info"]
    assert dataclasses.asdict(got) == dataclasses.asdict(crane_info)
    with pytest.raises(p.ProtocolError, match="bad_length|payload is"):
        pendcart.decode_payload(int(p.MsgType.INFO), p.encode_payload(crane_info)[:-1])
    with pytest.raises(p.ProtocolError):
        pendcart.decode_payload(int(p.MsgType.COMMAND), p.encode_payload(p.Command()))
