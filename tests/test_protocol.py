"""The host protocol codec (virhc/host/protocol.py) against runtime/protocol.md and the shared
test vectors (runtime/protocol/protocol_vectors.txt); the C++ codec is checked against the
same vectors by tests/cpp/test_protocol.cpp."""
from __future__ import annotations

import dataclasses
import json
import math
import random
import re
import struct
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from virhc.models import CRANE
from virhc.codegen.protocol import MODEL_DEFAULT, model_defaults
from virhc.host import protocol as p
from virhc.host import protocol_vectors

ROOT = Path(__file__).resolve().parent.parent
VECTORS = ROOT / "runtime" / "protocol" / "protocol_vectors.txt"
SPEC = ROOT / "runtime" / "protocol.md"
LINK_COUNTERS = [f.name for f in dataclasses.fields(p.LinkCounters)]


def load_vectors() -> list[tuple[str, dict[str, Any], bytes]]:
    """(name, JSON comment, frame bytes) for every vector line of the file."""
    return [(name, meta, frame) for name, meta, frame, _ in _parse_vectors()]


def _parse_vectors() -> list[tuple[str, dict[str, Any], bytes, str | None]]:
    """(name, JSON comment, frame, text line) per vector; the text is what follows
    ``= name`` on the line after the frame (None when there is no such line)."""
    out: list[tuple[str, dict[str, Any], bytes, str | None]] = []
    meta: dict[str, Any] | None = None
    for line in VECTORS.read_text().splitlines():
        if line.startswith("# {"):
            meta = json.loads(line[2:])
        elif line.startswith("="):
            _, name, *text = line.split(" ", 2)
            assert out and out[-1][0] == name and out[-1][3] is None, f"text line {line[:40]!r} without its vector"
            out[-1] = (*out[-1][:3], text[0] if text else "")
        elif line and not line.startswith("#"):
            name, hexdata = line.split()
            assert meta is not None and meta["name"] == name, f"{name}: no JSON comment before it"
            out.append((name, meta, bytes.fromhex(hexdata), None))
            meta = None
    return out


PARSED = _parse_vectors()
ALL_VECTORS = load_vectors()
#: name -> the decoded message's text form (the `= name ...` line)
TEXTS = {name: text for name, _, _, text in PARSED if text is not None}
GOOD = [v for v in ALL_VECTORS if "message" in v[1] and "refuse" not in v[1]]
REFUSE = [v for v in ALL_VECTORS if v[0].startswith("refuse_")]
REJECT = [v for v in ALL_VECTORS if v[0].startswith("reject_")]
BAD = [v for v in ALL_VECTORS if v[0].startswith("bad_")]


def counts(dec: p.FrameDecoder) -> dict[str, int]:
    return dataclasses.asdict(dec.counters)


def error_total(dec: p.FrameDecoder) -> int:
    return sum(n for k, n in counts(dec).items() if k != "frames_ok")


def wire_bytes(msg: Any) -> bytes:
    """Payload bytes: compares messages bit for bit, NaN included."""
    return p.encode_payload(msg)


# --- CRC and COBS ---------------------------------------------------------------------
def test_crc_check_value() -> None:
    assert p.crc16(b"123456789") == 0x29B1
    assert p.crc16(b"") == 0xFFFF
    # Incremental use gives the same result.
    assert p.crc16(b"56789", p.crc16(b"1234")) == 0x29B1


@pytest.mark.parametrize("data, encoded", [
    # The examples of the COBS article (Cheshire & Baker, as listed on Wikipedia).
    ("00", "0101"),
    ("0000", "010101"),
    ("00110000", "0102110101"),
    ("11220033", "0311220233"),
    ("11223344", "0511223344"),
    ("11000000", "0211010101"),
    (bytes(range(1, 255)).hex(), "ff" + bytes(range(1, 255)).hex()),
    (bytes(range(0, 255)).hex(), "01ff" + bytes(range(1, 255)).hex()),
    (bytes(range(1, 256)).hex(), "ff" + bytes(range(1, 255)).hex() + "02ff"),
    (bytes(range(2, 256)).hex() + "00", "ff" + bytes(range(2, 256)).hex() + "0101"),
    (bytes(range(3, 256)).hex() + "0001", "fe" + bytes(range(3, 256)).hex() + "0201"),
    ("", "01"),
])
def test_cobs_known_encodings(data: str, encoded: str) -> None:
    assert p.cobs_encode(bytes.fromhex(data)).hex() == encoded
    assert p.cobs_decode(bytes.fromhex(encoded)) == bytes.fromhex(data)


@pytest.mark.parametrize("n", [0, 1, 2, 253, 254, 255, 256, 507, 508, 509, 512, 1000, 1016, 1017,
                               p.MAX_PAYLOAD, p.MAX_PAYLOAD + 1, p.MAX_PACKET - 1, p.MAX_PACKET,
                               p.MAX_PACKET + 1, p.MAX_ENCODED, 2000])
def test_cobs_round_trip(n: int) -> None:
    rng = random.Random(n)
    patterns = [
        bytes(rng.randrange(256) for _ in range(n)),                      # random
        bytes(rng.choice((0, 0, 0, rng.randrange(256))) for _ in range(n)),  # zero-heavy
        bytes(n),                                                          # all zeros
        bytes(rng.randrange(1, 256) for _ in range(n)),                    # no zeros
    ]
    for data in patterns:
        enc = p.cobs_encode(data)
        assert 0 not in enc
        assert len(enc) <= p.cobs_max_encoded(n)
        assert p.cobs_decode(enc) == data


@pytest.mark.parametrize("frame, why", [
    ("", "empty"),
    ("0501020300", "0x00"),
    ("05010203", "past the end"),
    ("ff" + "01" * 253, "past the end"),
    ("ff" + "01" * 254 + "01", "non-canonical"),
])
def test_cobs_decode_rejects(frame: str, why: str) -> None:
    with pytest.raises(ValueError, match=why):
        p.cobs_decode(bytes.fromhex(frame))


def test_max_sizes() -> None:
    assert (p.MAX_PACKET, p.MAX_PAYLOAD, p.MAX_ENCODED, p.MAX_FRAME) == (1024, 1019, 1029, 1030)
    # The worst case is reached: 1024 non-zero bytes need 5 code bytes (4 full blocks + 8 bytes).
    assert len(p.cobs_encode(b"\x01" * p.MAX_PACKET)) == p.MAX_ENCODED


# --- the shared vectors -----------------------------------------------------------------
def test_vectors_file_is_up_to_date() -> None:
    assert protocol_vectors.main(["--check"]) == 0, "run python -m virhc.protocol_vectors"


def test_vectors_cover_the_catalog() -> None:
    covered = {meta["message"] for _, meta, _ in GOOD}
    assert covered == {cls.TYPE.name for cls in p.MESSAGE_CLASSES}
    assert {meta["expect"] for _, meta, _ in BAD} == set(LINK_COUNTERS) - {"frames_ok"}
    assert {meta["expect"] for _, meta, _ in REJECT} == {"version_errors", "unknown_type",
                                                         "bad_length"}
    assert {meta["device"] for _, meta, _ in REJECT} == {"version_errors", "unknown_type",
                                                         "bad_length"}
    # At least one vector where the generic decoder and the firmware disagree (a
    # device -> host type sent to the firmware).
    assert any(meta["expect"] != meta["device"] for _, meta, _ in REJECT)
    # Every request with fields has a refusal vector.
    assert {meta["message"] for _, meta, _ in REFUSE} == {
        cls.TYPE.name for cls in p.MESSAGE_CLASSES if cls.SPEC.to_device and cls.LAYOUT}
    split = next(frame for name, _, frame in GOOD if name == "configure_cobs_split")
    assert split[0] == 0xFF  # the first COBS block is a full one


def test_every_decodable_vector_has_its_text_line() -> None:
    """Good and refuse_ vectors carry `= name text`; reject_ and bad_ ones do not."""
    for name, meta, _, text in PARSED:
        if "message" in meta:
            assert text is not None, f"{name}: no `= {name} ...` line"
        else:
            assert text is None, f"{name}: a text line for a vector that does not decode"
    assert TEXTS["hello"] == ""  # no fields: nothing after the name


def _decode_one(frame: bytes, meta: dict[str, Any]) -> Any:
    expected = p.message_from_dict(meta["message"], meta["fields"])
    dec = p.FrameDecoder()
    packets = dec.feed(frame)
    assert counts(dec) == {**dict.fromkeys(LINK_COUNTERS, 0), "frames_ok": 1}
    assert len(packets) == 1
    pkt = packets[0]
    assert pkt.ok and pkt.error is None
    assert (pkt.version, pkt.type, pkt.seq) == (p.VERSION, int(expected.TYPE), meta["seq"])
    assert pkt.message == expected
    assert p.encode_frame(pkt.message, pkt.seq) == frame
    assert p.encode_frame(expected, meta["seq"]) == frame
    header, msg = p.decode_packet(p.cobs_decode(frame[:-1]))
    assert header == p.Header(p.VERSION, int(expected.TYPE), meta["seq"]) and msg == expected
    return pkt.message


@pytest.mark.parametrize("name, meta, frame", GOOD, ids=[v[0] for v in GOOD])
def test_good_vector(name: str, meta: dict[str, Any], frame: bytes) -> None:
    msg = _decode_one(frame, meta)
    # The text form the C++ to_text writes (tests/cpp/test_protocol.cpp reads the same line).
    assert p.message_text(msg) == TEXTS[name]
    # A good request is within its own ranges.
    if type(msg).SPEC.to_device:
        assert p.refusal(msg) is None, name


@pytest.mark.parametrize("name, meta, frame", REFUSE, ids=[v[0] for v in REFUSE])
def test_refuse_vector(name: str, meta: dict[str, Any], frame: bytes) -> None:
    """Decodes like a good vector (the codec carries any value), but a receiver's validation
    refuses the field the vector names: ERROR bad_value with that field's index."""
    msg = _decode_one(frame, meta)
    assert p.message_text(msg) == TEXTS[name]
    cls = type(msg)
    assert cls.SPEC.to_device
    index, field_name = meta["refuse"]["field"], meta["refuse"]["field_name"]
    assert cls.SPEC.index(field_name) == index
    assert p.refusal(msg) == (index, field_name)
    # Only that field is wrong: with its default value the message is accepted.
    fixed = dataclasses.replace(msg, **{field_name: getattr(cls(), field_name)})
    assert p.refusal(fixed) is None


def _device_class(version: int, type_: int, payload: bytes) -> str:
    """How the firmware classifies a CRC-good packet (protocol.md section 5): it accepts
    only host -> device types, and answers any other type, at any length, unknown_type."""
    if version != p.VERSION:
        return "version_errors"
    cls = p.MSG_TYPES.get(type_)
    if cls is None or not cls.SPEC.to_device:
        return "unknown_type"
    return "ok" if len(payload) == p.payload_size(cls) else "bad_length"


@pytest.mark.parametrize("name, meta, frame", REJECT, ids=[v[0] for v in REJECT])
def test_reject_vector(name: str, meta: dict[str, Any], frame: bytes) -> None:
    dec = p.FrameDecoder()
    packets = dec.feed(frame)
    assert counts(dec) == {**dict.fromkeys(LINK_COUNTERS, 0), "frames_ok": 1}
    assert len(packets) == 1
    pkt = packets[0]
    assert (pkt.version, pkt.type, pkt.seq) == (meta["version"], meta["type"], meta["seq"])
    assert pkt.payload == bytes.fromhex(meta["payload"])
    # "expect": the generic decoder (a receiver that accepts the type).
    assert pkt.message is None and pkt.error == meta["expect"] and pkt.detail
    assert pkt.error_code is not None
    with pytest.raises(p.ProtocolError) as info:
        p.decode_packet(p.cobs_decode(frame[:-1]))
    assert info.value.kind == meta["expect"]
    # "device": the firmware's rule.
    assert _device_class(pkt.version, pkt.type, pkt.payload) == meta["device"]


@pytest.mark.parametrize("name, meta, frame", BAD, ids=[v[0] for v in BAD])
def test_bad_vector(name: str, meta: dict[str, Any], frame: bytes) -> None:
    dec = p.FrameDecoder()
    assert dec.feed(frame) == []
    assert counts(dec) == {**dict.fromkeys(LINK_COUNTERS, 0), meta["expect"]: 1}
    # The decoder is back in sync: the next good frame comes through.
    good = GOOD[1][2]
    assert len(dec.feed(good)) == 1 and dec.counters.frames_ok == 1


def test_spec_quotes_the_vectors_and_sizes() -> None:
    spec = SPEC.read_text()
    assert VECTORS.read_text() in spec
    # The catalog table of section 6 agrees with the codec.
    rows = re.findall(r"^\| 0x([0-9A-F]{2}) \| ([A-Z_]+) \| [^|]+ \| ([0-9.]+) \|", spec, re.M)
    assert len(rows) == len(p.MESSAGE_CLASSES)
    for type_hex, name, size in rows:
        cls = p.MSG_TYPES[int(type_hex, 16)]
        assert cls.TYPE.name == name
        assert size == ("1..121" if cls is p.Log else str(p.payload_size(cls)))


# --- streaming behaviour ----------------------------------------------------------------
def frames_of(vectors: list[tuple[str, dict[str, Any], bytes]]) -> list[bytes]:
    return [frame for _, _, frame in vectors]


def test_chunking_does_not_matter() -> None:
    stream = b"".join(frames_of(GOOD) + frames_of(BAD) + frames_of(REJECT))
    whole = p.FrameDecoder()
    expected = whole.feed(stream)
    for chunk in (1, 2, 7, 64, p.MAX_ENCODED, p.MAX_FRAME):
        dec = p.FrameDecoder()
        got = []
        for i in range(0, len(stream), chunk):
            got += dec.feed(stream[i:i + chunk])
        assert got == expected and dec.counters == whole.counters


def test_resync_after_garbage() -> None:
    rng = random.Random(7)
    frames = frames_of(GOOD)
    stream = bytearray(b"\x00\x00")  # lone delimiters are ignored
    runs = 0
    for frame in frames:
        garbage = bytes(rng.randrange(1, 256) for _ in range(rng.randrange(1, 40)))
        stream += garbage + b"\x00" + frame  # garbage is cut off by its own delimiter
        runs += 1
    stream += bytes(rng.randrange(1, 256) for _ in range(p.MAX_FRAME + 200)) + b"\x00" + frames[0]  # oversize
    runs += 1
    dec = p.FrameDecoder()
    packets = dec.feed(bytes(stream))
    assert [p.encode_frame(pk.message, pk.seq) for pk in packets] == frames + frames[:1]
    assert error_total(dec) == runs  # every garbage run counted exactly once
    assert dec.counters.oversize_frames == 1


def test_garbage_glued_to_a_frame_costs_only_that_frame() -> None:
    frames = frames_of(GOOD)
    dec = p.FrameDecoder()
    packets = dec.feed(b"\x13\x37" + frames[1] + frames[2])
    assert len(packets) == 1 and p.encode_frame(packets[0].message, packets[0].seq) == frames[2]
    assert error_total(dec) == 1


def test_every_single_bit_flip_is_rejected() -> None:
    for name, _, frame in GOOD + REJECT:
        for i in range(len(frame)):
            for bit in range(8):
                bad = bytearray(frame)
                bad[i] ^= 1 << bit
                dec = p.FrameDecoder()
                # The extra 0x00 ends the frame even if its delimiter was hit.
                packets = dec.feed(bytes(bad) + b"\x00" + frame)
                assert len(packets) == 1, (name, i, bit)
                assert p.cobs_encode(
                    p.encode_packet_raw(packets[0].type, packets[0].seq, packets[0].payload,
                                        packets[0].version)) + b"\x00" == frame, (name, i, bit)
                assert error_total(dec) >= 1, (name, i, bit)
                assert dec.counters.frames_ok == 1


def test_truncated_frames_are_rejected() -> None:
    for name, _, frame in GOOD + REJECT:
        for cut in range(1, len(frame) - 1):
            dec = p.FrameDecoder()
            assert dec.feed(frame[:cut] + b"\x00") == [], (name, cut)
            assert error_total(dec) == 1, (name, cut)


def test_oversize_stream() -> None:
    frame = GOOD[2][2]
    dec = p.FrameDecoder()
    assert dec.feed(b"\x55" * 5000) == []
    assert dec.counters.oversize_frames == 1  # counted once, however long
    assert dec.feed(b"\x55" * 100 + b"\x00") == []
    assert dec.counters.oversize_frames == 1
    assert len(dec.feed(frame)) == 1 and error_total(dec) == 1


def largest_zero_free_packet() -> bytes:
    """A MAX_PACKET-byte packet without any 0x00 (CRC included): its frame is the longest."""
    for last in range(1, 256):
        packet = p.encode_packet_raw(0x3E, 1, b"\x5a" * (p.MAX_PAYLOAD - 1) + bytes([last]))
        if 0 not in packet:
            return packet
    raise AssertionError("no zero-free packet")


def test_longest_frame_is_accepted_and_one_more_byte_is_not() -> None:
    packet = largest_zero_free_packet()
    frame = p.cobs_encode(packet) + b"\x00"
    assert len(frame) == p.MAX_FRAME
    dec = p.FrameDecoder()
    packets = dec.feed(frame)
    assert len(packets) == 1 and packets[0].error == "unknown_type"
    assert dec.feed(b"\x01" + frame) == []
    assert dec.counters.oversize_frames == 1


def test_max_payload_limits() -> None:
    assert len(p.encode_packet_raw(0x3E, 0, bytes(p.MAX_PAYLOAD))) == p.MAX_PACKET
    with pytest.raises(ValueError, match="payload"):
        p.encode_packet_raw(0x3E, 0, bytes(p.MAX_PAYLOAD + 1))
    dec = p.FrameDecoder()
    body = bytes([p.VERSION, 0x3E, 0]) + bytes(p.MAX_PAYLOAD + 1)
    assert dec.feed(p.cobs_encode(body + p.crc16(body).to_bytes(2, "little")) + b"\x00") == []
    assert dec.counters.oversize_frames == 1


# --- messages ---------------------------------------------------------------------------
def random_message(cls: type, rng: random.Random, specials: bool) -> Any:
    floats = [math.nan, math.inf, -math.inf, -0.0, 5e-324, 1.7976931348623157e308]
    kwargs: dict[str, Any] = {}
    for spec in cls.LAYOUT:
        if spec.kind == "char":
            n = rng.randrange(spec.count + 1)
            kwargs[spec.name] = "".join(chr(rng.randrange(32, 127)) for _ in range(n))
        elif spec.kind == "f64":
            vals = [rng.choice(floats) if specials and rng.random() < 0.3
                    else rng.uniform(-1e3, 1e3) for _ in range(spec.count)]
            kwargs[spec.name] = tuple(vals) if spec.array else vals[0]
        else:
            kwargs[spec.name] = rng.randrange(1 << (8 * spec.size))
    return cls(**kwargs)


@pytest.mark.parametrize("cls", p.MESSAGE_CLASSES, ids=lambda c: c.__name__)
def test_round_trip_every_type(cls: type) -> None:
    rng = random.Random(cls.__name__)
    for trial in range(50):
        msg = random_message(cls, rng, specials=trial % 2 == 1)
        seq = rng.randrange(256)
        frame = p.encode_frame(msg, seq)
        assert len(frame) <= p.MAX_FRAME and frame.count(0) == 1 and frame[-1] == 0
        packets = p.FrameDecoder().feed(frame)
        assert len(packets) == 1 and packets[0].seq == seq
        got = packets[0].message
        assert type(got) is cls
        assert wire_bytes(got) == wire_bytes(msg)  # bit-exact, NaN payloads included
        if trial % 2 == 0:
            assert got == msg


@pytest.mark.parametrize("cls", p.MESSAGE_CLASSES, ids=lambda c: c.__name__)
def test_wrong_lengths_are_bad_length(cls: type) -> None:
    good = len(p.encode_payload(cls()))
    lengths = [0, 122] if cls is p.Log else [good - 1, good + 1]
    for n in lengths:
        if n < 0:
            continue
        frame = p.encode_frame_raw(int(cls.TYPE), 3, bytes(n))
        packets = p.FrameDecoder().feed(frame)
        assert len(packets) == 1
        assert packets[0].error == "bad_length" and packets[0].error_code == p.ErrorCode.BAD_LENGTH
        assert packets[0].message is None and cls.TYPE.name in packets[0].detail


def test_log_lengths_and_text() -> None:
    for n in (0, 1, 119, 120):
        msg = p.Log(level=1, text="x" * n)
        payload = p.encode_payload(msg)
        assert len(payload) == 1 + n  # no NUL, no padding
        assert p.decode_payload(int(p.MsgType.LOG), payload) == msg
    # A receiver stops at a NUL if a sender pads.
    assert p.decode_payload(int(p.MsgType.LOG), b"\x02abc\x00\x00").text == "abc"
    with pytest.raises(ValueError, match="Log.text: 121 bytes"):
        p.encode_payload(p.Log(text="x" * 121))


def test_char_fields_are_nul_padded() -> None:
    payload = p.encode_payload(p.Error(request_type=2, request_seq=9, code=4, field=4,
                                       message="rate_hz must be in [1, 200]"))
    assert payload[4:] == b"rate_hz must be in [1, 200]".ljust(48, b"\x00")
    full = p.Info(model_name="x" * 16)
    assert p.decode_payload(int(p.MsgType.INFO), p.encode_payload(full)).model_name == "x" * 16


def test_numpy_arrays_are_accepted() -> None:
    msg = p.Measurement(tick=1, time=0.5, flags=1, q=np.array([1.0, 2.0, 3.0, 4.0]))
    got = p.decode_payload(int(p.MsgType.MEASUREMENT), p.encode_payload(msg))
    assert got.q == (1.0, 2.0, 3.0, 4.0) and all(type(v) is float for v in got.q)
    assert p.encode_payload(got) == p.encode_payload(msg)


def test_field_layout_bytes() -> None:
    """Spot-check the byte layout against a hand-built struct (offsets of protocol.md)."""
    msg = p.Command(tick=0x01020304, mode=3, flags=6, velocity=(1.5, -2.0), target=(0.25, 4.0))
    assert p.encode_payload(msg) == struct.pack("<IBB4d", 0x01020304, 3, 6, 1.5, -2.0, 0.25, 4.0)
    info = p.Info(protocol_version=5, generator_version=0x0102, model_name="crane",
                  model_hash=0x1122334455667788, nq=4, nx=8, nu=2, ny=2, nr=5, nyc=3, horizon_capacity=0x0304,
                  reference_capacity=0x0506, target=1, workspace_m=5.0, plausible_margin_m=0.25,
                  param_names="m,g", input_min=(-1.0, 0.3), input_max=(1.0, 1.5), input_speed_max=(3.0, 2.0),
                  max_substeps=8)
    assert p.encode_payload(info) == (b"\x05\x02\x01" + b"crane" + bytes(11)
                                      + bytes.fromhex("8877665544332211") + b"\x04\x08\x02\x02\x05\x03"
                                      + b"\x04\x03" + b"\x06\x05" + b"\x01"
                                      + struct.pack("<dd", 5.0, 0.25) + b"m,g" + bytes(45)
                                      + struct.pack("<6d", -1.0, 0.3, 1.0, 1.5, 3.0, 2.0) + b"vi" + bytes(6)
                                      + b"\x08")


@pytest.mark.parametrize("msg, field_name", [
    (p.Configure(q_diag=(1.0,) * 7), "Configure.q_diag"),
    (p.Configure(r_diag=np.zeros((2, 1))), "Configure.r_diag"),
    (p.Configure(limits="abcdef"), "Configure.limits"),
    (p.Configure(horizon=65536), "Configure.horizon"),
    (p.Configure(controller=-1), "Configure.controller"),
    (p.Configure(budget_us=1.5), "Configure.budget_us"),
    (p.Configure(flags=True), "Configure.flags"),
    (p.Configure(rate_hz="10"), "Configure.rate_hz"),
    (p.Measurement(tick=1 << 32), "Measurement.tick"),
    (p.Measurement(q=[0.0] * 5), "Measurement.q"),
    (p.Info(model_hash=1 << 64), "Info.model_hash"),
    (p.Info(model_name="x" * 17), "Info.model_name"),
    (p.Info(model_name="cr\u00e4ne"), "Info.model_name"),
    (p.Error(message="x" * 49), "Error.message"),
    (p.Error(field=256), "Error.field"),
    (p.Log(text="a\x00b"), "Log.text"),
    (p.Telemetry(estimate=(0.0,) * 9), "Telemetry.estimate"),
])
def test_encode_validation_names_the_field(msg: Any, field_name: str) -> None:
    with pytest.raises(ValueError, match=re.escape(field_name)):
        p.encode_frame(msg, 0)


def test_encode_validation_misc() -> None:
    with pytest.raises(ValueError, match="seq"):
        p.encode_frame(p.Hello(), 256)
    with pytest.raises(ValueError, match="not a protocol message"):
        p.encode_frame(object(), 0)
    # NaN and infinities pass the codec; the firmware rejects them.
    msg = p.Configure(rate_hz=math.nan, q_diag=(math.inf,) * 8)
    got = p.FrameDecoder().feed(p.encode_frame(msg, 1))[0].message
    assert math.isnan(got.rate_hz) and got.q_diag == (math.inf,) * 8
    # numpy integers are integers.
    assert p.encode_payload(p.Ack(acked_type=np.uint8(4), acked_seq=np.int64(7))) == b"\x04\x07"


def test_decode_packet_errors() -> None:
    good = p.encode_packet(p.Hello(), 1)
    cases = {
        "short_frames": good[:4],
        "crc_errors": good[:-1] + bytes([good[-1] ^ 1]),
        "oversize_frames": bytes(p.MAX_PACKET + 1),
        "version_errors": p.encode_packet_raw(1, 1, b"", version=0),
        "unknown_type": p.encode_packet_raw(0x7F, 1, b""),
        "bad_length": p.encode_packet_raw(int(p.MsgType.HELLO), 1, b"\x00"),
    }
    for kind, packet in cases.items():
        with pytest.raises(p.ProtocolError) as info:
            p.decode_packet(packet)
        assert info.value.kind == kind and isinstance(info.value, ValueError)


def test_catalog_matches_the_brief() -> None:
    assert {cls.__name__: int(cls.TYPE) for cls in p.MESSAGE_CLASSES} == {
        "Hello": 0x01, "Configure": 0x02, "Start": 0x03, "Stop": 0x04, "Estop": 0x05,
        "GetFaults": 0x06, "Reset": 0x07, "Measurement": 0x10, "ReferencePoint": 0x11,
        "Ack": 0x80, "Info": 0x81, "Started": 0x83, "Command": 0x90, "Telemetry": 0x91,
        "Faults": 0x92, "Log": 0x9F, "Error": 0xEE}
    sizes = {cls.__name__: p.payload_size(cls) for cls in p.MESSAGE_CLASSES}
    assert sizes == {"Hello": 0, "Configure": 475, "Start": 0, "Stop": 0, "Estop": 0,
                     "GetFaults": 0, "Reset": 0, "Measurement": 45, "ReferencePoint": 24,
                     "Ack": 2, "Info": 159, "Started": 25, "Command": 38, "Telemetry": 109,
                     "Faults": 96, "Log": 121, "Error": 52}
    assert [f.name for f in dataclasses.fields(p.Faults)][:5] == LINK_COUNTERS
    assert list(p.ConfigureField.__members__) == [
        spec.name.upper() for spec in p.Configure.LAYOUT]


# --- protocol version 5: what the schema says a receiver accepts ---------------------------
def test_version_8_header_info_configure_and_telemetry() -> None:
    assert p.VERSION == 8
    assert p.encode_packet(p.Hello(), 1)[0] == 8
    # v8: the output cost's weights, last in CONFIGURE, sized by INFO's nyc (the crane's: its output).
    assert [s.name for s in p.Configure.LAYOUT][-3:-1] == ["y_weight", "y_weight_terminal"]
    assert p.Configure().y_weight == p.Configure().y_weight_terminal == (0.0, 0.0)
    assert p.DIMS["nyc"] == 2 and [s.name for s in p.Info.LAYOUT][8:10] == ["nr", "nyc"]
    # v8: VI substeps per control interval, asked in CONFIGURE, bounded in INFO, confirmed in STARTED.
    assert [s.name for s in p.Configure.LAYOUT][-1] == "substeps" and p.Configure().substeps == 1
    assert [s.name for s in p.Info.LAYOUT][-1] == "max_substeps"
    assert [s.name for s in p.Started.LAYOUT][-1] == "substeps"
    # v7: RHC's terminal cost may be the LQR's cost-to-go; TELEMETRY reports the filter's NIS.
    assert p.CFG_TERMINAL_LQR == 0x08
    assert [s.name for s in p.Telemetry.LAYOUT][6:8] == ["measurement_status", "nis"]
    # v6: the prediction's actuators and latency, the planning bound, last in CONFIGURE.
    assert [s.name for s in p.Configure.LAYOUT][-6:-3] == ["servo_tau", "latency_s", "accel_max"]
    assert p.CFG_INPUT_BOUNDS == 0x04
    assert [s.name for s in p.Info.LAYOUT][-10:-1] == ["reference_capacity", "target", "workspace_m",
                                                     "plausible_margin_m", "param_names", "input_min",
                                                     "input_max", "input_speed_max", "discretization"]
    assert p.Info().protocol_version == 8 and p.Info().discretization == "vi"
    assert [s.name for s in p.Faults.LAYOUT][-1] == "clamped_commands"
    assert len(p.encode_payload(p.Info())) == 102 + 3 * 8 * p.DIMS["nu"] + 8 + 1
    assert [s.name for s in p.Info.LAYOUT][4:9] == ["nq", "nx", "nu", "ny", "nr"]
    assert p.FAULT_COUNTERS == tuple(f.name for f in dataclasses.fields(p.Faults))
    assert all(isinstance(name, str) for name in p.FAULT_COUNTERS)


def test_defaults_are_the_schemas_and_accepted() -> None:
    # A MEASUREMENT is valid unless flagged otherwise.
    assert p.Measurement().flags == p.MEAS_VALID == 1
    for cls in (p.Configure, p.Measurement, p.ReferencePoint):
        msg = cls()
        for spec in cls.LAYOUT:
            default = spec.field.default
            if default == MODEL_DEFAULT:  # the model description's (params, limits, tuning, rate, ...)
                want = model_defaults(CRANE)[spec.name]
                if not spec.array:  # a scalar the model gives as a 1-tuple
                    want = type(getattr(msg, spec.name))(want[0])
            elif spec.array:  # a tuple per element, or one value for all
                want = tuple(map(float, default)) if isinstance(default, tuple) else (float(default),) * spec.count
            else:
                want = default
            assert getattr(msg, spec.name) == want, f"{cls.__name__}.{spec.name}"
        assert p.refusal(msg) is None, cls.__name__
    assert p.Error().field == p.NO_FIELD == 255


@pytest.mark.parametrize("bit", range(8))
def test_measurement_reserved_flag_bits_are_refused(bit: int) -> None:
    msg = p.Measurement(tick=1, time=0.1, flags=1 << bit, q=(0.0, 0.0, 0.0, 1.0))
    if (1 << bit) == p.MEAS_VALID:
        assert p.refusal(msg) is None
    else:
        assert p.refusal(msg) == (2, "flags") == (int(p.MeasurementField.FLAGS), "flags")
    assert p.refusal(p.Measurement(flags=0)) is None  # missing, not refused


@pytest.mark.parametrize("field, value, refused", [
    ("time", 0.0, False), ("time", 1e6, False), ("time", -1e-9, True), ("time", 1e6 * (1 + 1e-15), True),
    ("time", math.nan, True), ("y0", 5.0, False), ("y0", -5.0, False), ("y0", 5.0000001, True),
    ("y0", math.inf, True), ("y1", -5.0000001, True), ("y1", math.nan, True), ("y1", 5.0, False),
])
def test_reference_point_ranges(field: str, value: float, refused: bool) -> None:
    if field == "time":
        msg = p.ReferencePoint(time=value)
    else:  # one element of the tracked output y
        y = [0.0] * p.DIMS["ny"]
        y[int(field[1:])] = value
        msg = p.ReferencePoint(time=1.0, y=tuple(y))
    name = "time" if field == "time" else "y"
    index = {"time": 0, "y": 1}[name]
    assert int(getattr(p.ReferencePointField, name.upper())) == index
    assert p.refusal(msg) == ((index, name) if refused else None)


def test_configure_refusal_is_the_first_field_in_wire_order() -> None:
    msg = p.Configure(rate_hz=0.5, watchdog_s=0.0, controller=9)
    assert p.refusal(msg) == (0, "controller")
    msg.controller = 2
    assert p.refusal(msg) == (int(p.ConfigureField.RATE_HZ), "rate_hz")
    msg.rate_hz = 10.0
    assert p.refusal(msg) == (int(p.ConfigureField.WATCHDOG_S), "watchdog_s")


def test_message_text_format() -> None:
    """The text form the generated C++ to_text writes: name=value in wire order, integers
    in decimal, doubles as %.17g, arrays comma-separated, texts as hex bytes."""
    assert p.message_text(p.Hello()) == ""
    assert p.message_text(p.Ack(acked_type=4, acked_seq=255)) == "acked_type=4 acked_seq=255"
    assert p.message_text(p.ReferencePoint(time=0.1, y=(-0.0, math.inf))) == \
        "time=0.10000000000000001 y=-0,inf"
    assert p.message_text(p.Log(level=2, text="ok")) == "level=2 text=6f6b"
    text = p.message_text(p.Command(tick=7, mode=1, flags=5, velocity=(1e-300, 2.5), target=(1.0, -1.0)))
    assert text == "tick=7 mode=1 flags=5 velocity=1e-300,2.5 target=1,-1"
    # Every good vector's text lists every field once, in wire order.
    for name, meta, _ in GOOD:
        names = [part.split("=", 1)[0] for part in TEXTS[name].split(" ")] if TEXTS[name] else []
        assert names == [s.name for s in p.MSG_NAMES[meta["message"]].LAYOUT], name
