"""The protocol test vectors and the generated parts of runtime/protocol.md.

``python -m virhc codegen`` writes both (with everything else the schema generates); this module
still runs alone:

    python -m virhc.host.protocol_vectors          # rewrite both
    python -m virhc.host.protocol_vectors --check  # exit 1 naming what is stale

The vectors (runtime/protocol/protocol_vectors.txt) are the contract between the Python
codec and the firmware's C++ codec: both test suites decode every good vector to the values
of its `=` line (the text form both codecs write), re-encode it to the same bytes, check the
refusals and that every bad vector increments exactly the counter it names. protocol.md
quotes the same file; its tables come from the schema (virhc/codegen/protocol/emit_doc.py).
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from virhc.codegen.protocol import emit_doc
from virhc.host import protocol as p

from ..paths import SOURCE_ROOT as ROOT
VECTORS_PATH = ROOT / "runtime" / "protocol" / "protocol_vectors.txt"
SPEC_PATH = ROOT / "runtime" / "protocol.md"

#: 120 characters, deterministic: the longest LOG text, for the "log_max" vector.
LOG_MAX_TEXT = "".join(chr(ord("A") + i % 26) if i % 10 else " " for i in range(p.LOG_MAX_TEXT))


@dataclass(frozen=True)
class Vector:
    name: str
    meta: dict[str, Any]  # written as the JSON comment before the vector
    frame: bytes


def _good(name: str, seq: int, msg: Any) -> Vector:
    meta = {"name": name, "message": type(msg).TYPE.name, "seq": seq,
            "fields": p.message_to_dict(msg)}
    return Vector(name, meta, p.encode_frame(msg, seq))


def good_messages() -> list[tuple[str, int, Any]]:
    """(name, seq, message): one or more per message type, non-trivial values."""
    split = p.Configure(
        controller=3, flags=3, horizon=257, max_iterations=258, rate_hz=12.3,
        budget_us=0x01010101, tolerance=0.11, duration_s=9.9,
        q_diag=(0.1, 0.2, 0.3, 0.4, 0.6, 0.7, 0.9, 1.1), r_diag=(1.3, 1.7),
        p_diag=(2.2, 2.3, 3.3, 4.4, 6.6, 7.7, 8.8, 9.9),
        limits=(0.13, 0.17, 0.19, 0.23, 0.29, 0.31),
        reference=(0.37, 0.41, 0.43, 0.47, 0.53), meas_std=(0.59, 0.61, 0.67, 0.71),
        proc_std=(0.73, 0.79, 0.83, 0.89, 0.97, 0.05, 0.15, 0.35), watchdog_s=0.45,
        y_weight=(1.9, 2.9), y_weight_terminal=(3.9, 4.9))
    return [
        ("hello", 1, p.Hello()),
        ("info", 1, p.Info(protocol_version=p.VERSION, generator_version=1, model_name="example",
                           model_hash=0xB94BB8712EC8D863, nq=4, nx=8, nu=2, ny=2, nr=5, nyc=2,
                           horizon_capacity=64, reference_capacity=1024, target=1,
                           workspace_m=5.0, plausible_margin_m=0.25, param_names="m,g,c,h0",
                           input_min=(-1.0, 0.3), input_max=(1.0, 1.5), input_speed_max=(3.0, 2.0),
                           discretization="rk4")),
        ("configure", 2, p.Configure(
            controller=2, flags=1, horizon=20, max_iterations=10, rate_hz=10.0,
            budget_us=80000, tolerance=1e-6, duration_s=30.0,
            q_diag=(100.0, 100.0, 1.0, 1.0, 0.1, 0.1, 0.01, 0.01), r_diag=(0.5, 0.5),
            p_diag=(1000.0, 1000.0, 10.0, 10.0, 1.0, 1.0, 0.1, 0.1),
            limits=(-0.6, 0.6, 0.3, 1.2, 0.4, 0.25), reference=(0.2, 0.15, 4.0, 12.0, 0.7),
            meas_std=(0.002, 0.002, 0.0005, 0.0005),
            proc_std=(1e-4, 1e-4, 1e-4, 1e-4, 1e-3, 1e-3, 1e-2, 1e-2), watchdog_s=0.5,
            y_weight=(50.0, 40.0), y_weight_terminal=(5.0, 4.0))),
        ("configure_cobs_split", 0x55, split),
        ("start", 3, p.Start()),
        ("started", 3, p.Started(controller=4, status=0, iterations=37, cost=12.5,
                                 dcost=-3.25e-7, compute_us=1234567)),
        ("stop", 4, p.Stop()),
        ("ack", 4, p.Ack(acked_type=int(p.MsgType.STOP), acked_seq=4)),
        ("estop", 5, p.Estop()),
        ("get_faults", 6, p.GetFaults()),
        ("faults", 6, p.Faults(
            frames_ok=4321, cobs_errors=1, crc_errors=2, short_frames=3, oversize_frames=4,
            version_errors=5, unknown_type=6, bad_length=7, bad_value=8, bad_mode=9,
            rejected_measurements=10, missing_measurements=11, watchdog_trips=12,
            vi_failures=13, solver_failures=14, deadline_misses=15, reference_overflow=16,
            stack_high_water_bytes=2048, stack_size_bytes=0xFFFFFFFF, clamped_commands=17)),
        ("reset", 7, p.Reset()),
        ("measurement", 9, p.Measurement(tick=123456, time=12.3456, flags=1,
                                         q=(0.1234, -0.5678, 0.25, 0.75))),
        ("measurement_missing", 10, p.Measurement(tick=123457, time=12.4456, flags=0,
                                                  q=(0.0, 0.0, 0.0, 0.0))),
        ("reference_point", 11, p.ReferencePoint(time=1.5, y=(0.125, -0.0625))),
        ("command", 9, p.Command(tick=123456, mode=1, flags=5, velocity=(0.1, -0.2),
                                 target=(0.31, 0.72))),
        ("telemetry", 9, p.Telemetry(
            tick=123456, estimate=(0.1234, -0.5678, 0.25, 0.75, 0.0125, -0.003, 0.1, -0.2),
            iterations=3, cost=0.0421, dcost=-1.5e-5, solver_status=2, measurement_status=0,
            compute_us=7500, tick_us=8125, budget_us=8000, deadline_missed=1)),
        ("log", 0, p.Log(level=1, text="solver hit the budget at tick 42")),
        ("log_max", 0, p.Log(level=2, text=LOG_MAX_TEXT)),
        ("log_empty", 0, p.Log(level=0, text="")),
        ("error", 2, p.Error(request_type=int(p.MsgType.CONFIGURE), request_seq=2,
                             code=int(p.ErrorCode.OVER_CAPACITY),
                             field=int(p.ConfigureField.HORIZON),
                             message="horizon over capacity")),
        ("error_no_field", 3, p.Error(request_type=int(p.MsgType.START), request_seq=3,
                                      code=int(p.ErrorCode.NOT_CONFIGURED), field=p.NO_FIELD,
                                      message="START before CONFIGURE")),
    ]


def _reject(name: str, version: int, type_: int, seq: int, payload: bytes, expect: str,
            note: str, device: str | None = None) -> Vector:
    """``expect``: the counter of a receiver that accepts the type (the host for device ->
    host types); ``device``: the firmware's, where it differs (it accepts only requests)."""
    meta = {"name": name, "version": version, "type": type_, "seq": seq,
            "payload": payload.hex(), "expect": expect, "device": device or expect, "note": note}
    return Vector(name, meta, p.encode_frame_raw(type_, seq, payload, version))


def _refuse(name: str, seq: int, msg: Any, note: str) -> Vector:
    """A request that decodes but whose own field values a receiver refuses (bad_value)."""
    index, field = p.refusal(msg)
    meta = {"name": name, "message": type(msg).TYPE.name, "seq": seq, "fields": p.message_to_dict(msg),
            "refuse": {"field": index, "field_name": field}, "note": note}
    return Vector(name, meta, p.encode_frame(msg, seq))


def _bad(name: str, frame: bytes, expect: str, note: str) -> Vector:
    return Vector(name, {"name": name, "expect": expect, "note": note}, frame)


def build_vectors() -> list[Vector]:
    vectors = [_good(name, seq, msg) for name, seq, msg in good_messages()]

    split = next(v for v in vectors if v.name == "configure_cobs_split")
    packet = p.cobs_decode(split.frame[:-1])
    # The point of this vector: a zero-free run longer than one COBS block.
    assert 0 not in packet[:255] and split.frame[0] == 0xFF, "configure_cobs_split has a zero"

    vectors += [
        _reject("reject_version", p.VERSION + 1, int(p.MsgType.HELLO), 1, b"", "version_errors",
                f"good CRC, version {p.VERSION + 1}: returned to the caller, which replies ERROR bad_version"),
        _reject("reject_unknown_type", p.VERSION, 0x3E, 1, b"\x01\x02", "unknown_type",
                "good CRC, type 0x3E is not in the catalog: ERROR unknown_type"),
        _reject("reject_bad_length", p.VERSION, int(p.MsgType.STOP), 8, b"\x00", "bad_length",
                "good CRC, STOP with 1 payload byte instead of 0: ERROR bad_length"),
        _reject("reject_bad_length_reply", p.VERSION, int(p.MsgType.ACK), 8, b"\x04\x08\x00",
                "bad_length", "good CRC, ACK with 3 payload bytes instead of 2: the host counts "
                "bad_length; the firmware accepts no ACK at any length: ERROR unknown_type",
                device="unknown_type"),
        _reject("reject_log_empty", p.VERSION, int(p.MsgType.LOG), 0, b"", "bad_length",
                "good CRC, LOG without its level byte: bad_length at the host, unknown_type at the firmware",
                device="unknown_type"),
        _refuse("refuse_measurement_flags", 12, p.Measurement(tick=7, time=0.7, flags=0x81,
                                                              q=(0.0, 0.5, 0.0, 0.5)),
                "reserved MEASUREMENT flag bit 7 set: ERROR bad_value, field 2 (flags)"),
        _refuse("refuse_configure_rate", 13, p.Configure(rate_hz=0.5),
                "CONFIGURE rate_hz 0.5 below [1, 200]: ERROR bad_value, field 4 (rate_hz)"),
        _refuse("refuse_reference_point_far", 14, p.ReferencePoint(time=1.0, y=(5.5, 0.0)),
                "REFERENCE_POINT y[0] 5.5 outside [-5, 5]: ERROR bad_value, field 1 (y)"),
    ]

    ack = p.encode_packet(p.Ack(acked_type=int(p.MsgType.STOP), acked_seq=4), 4)
    bad_crc = ack[:-2] + bytes([ack[-2] ^ 0x01, ack[-1]])
    meas = p.encode_packet(p.Measurement(tick=123456, time=12.3456, flags=1,
                                         q=(0.1234, -0.5678, 0.25, 0.75)), 9)
    flipped = bytearray(meas)
    flipped[20] ^= 0x10
    vectors += [
        _bad("bad_crc", p.cobs_encode(bad_crc) + b"\x00", "crc_errors",
             "the ack vector with bit 0 of the CRC's low byte flipped"),
        _bad("bad_payload_bit", p.cobs_encode(bytes(flipped)) + b"\x00", "crc_errors",
             "the measurement vector with bit 4 of packet byte 20 flipped, CRC unchanged"),
        _bad("bad_truncated", p.cobs_encode(meas[:-10]) + b"\x00", "crc_errors",
             "the measurement packet without its last 10 bytes, validly COBS-encoded"),
        _bad("bad_short", p.cobs_encode(b"\x01\x01\x07") + b"\x00", "short_frames",
             "a 3-byte packet: shorter than header + CRC"),
        _bad("bad_cobs_overrun", bytes.fromhex("05010203") + b"\x00", "cobs_errors",
             "code 0x05 announces 4 data bytes, 3 follow"),
        _bad("bad_cobs_noncanonical", p.cobs_encode(bytes(range(1, 255))) + b"\x01\x00",
             "cobs_errors", "a full 0xFF block followed by an empty final block (01): "
             "decodes like the canonical form without it, so it is rejected"),
        _bad("bad_oversize", b"\x41" * (3 * p.MAX_PACKET // 2) + b"\x00", "oversize_frames",
             f"{3 * p.MAX_PACKET // 2} non-zero bytes before the delimiter: longer than any frame "
             f"({p.MAX_ENCODED})"),
        _bad("bad_oversize_decoded", b"\x01" * p.MAX_ENCODED + b"\x00", "oversize_frames",
             f"{p.MAX_ENCODED} bytes of 0x01 decode to {p.MAX_ENCODED - 1} zeros: more than kMaxPacket "
             f"({p.MAX_PACKET})"),
    ]
    for v in vectors:
        _self_check(v)
    return vectors


def _self_check(v: Vector) -> None:
    """Refuse to write a vector that does not do what its comment says."""
    dec = p.FrameDecoder()
    packets = dec.feed(v.frame)
    counts = dataclasses.asdict(dec.counters)
    expect = v.meta.get("expect")
    if v.name.startswith("bad_"):
        others = {k: n for k, n in counts.items() if k != expect and n}
        assert not packets and counts[expect] == 1 and not others, (v.name, counts)
    else:
        assert len(packets) == 1 and counts["frames_ok"] == 1, (v.name, counts)
        assert packets[0].error == expect, (v.name, packets[0].error)
    if "fields" in v.meta:
        assert p.message_from_dict(v.meta["message"], v.meta["fields"]) == packets[0].message, v.name
        assert (p.refusal(packets[0].message) is None) == ("refuse" not in v.meta), v.name


def render_example() -> str:
    """Markdown: the reference_point vector taken apart byte by byte."""
    msg = p.ReferencePoint(time=1.5, y=(0.125, -0.0625))
    seq = 11
    packet = p.encode_packet(msg, seq)
    frame = p.encode_frame(msg, seq)
    crc = p.crc16(packet[:-2])
    meaning = [f"version = {p.VERSION}", f"type = 0x{int(msg.TYPE):02X} {msg.TYPE.name}", f"seq = {seq}"]
    for offset, spec in p.iter_layout(type(msg)):
        for k in range(spec.size):
            value = f" = {getattr(msg, spec.name)!r} as f64 LE" if k == 0 else ""
            meaning.append(f"{spec.name} byte {k}{value}")
    meaning += [f"crc low byte (CRC-16 of bytes 0..{len(packet) - 3} = 0x{crc:04X})",
                "crc high byte"]
    rows = [f"Vector `reference_point`: {msg} with seq {seq}.", "",
            "Packet (before COBS):", "",
            "| byte | value | meaning |", "|---:|---|---|"]
    rows += [f"| {i} | 0x{b:02X} | {m} |" for i, (b, m) in enumerate(zip(packet, meaning))]
    rows += ["", "Frame on the wire. Each COBS code byte says how many data bytes follow "
             "(code - 1) and whether a 0x00 of the packet comes after them:", "",
             "| byte | value | meaning |", "|---:|---|---|"]
    i, data_index = 0, 0
    body = frame[:-1]
    while i < len(body):
        code = body[i]
        more = code != 0xFF and i + code < len(body)
        tail = f"then packet byte {data_index + code - 1} = 0x00" if more else "end of packet"
        rows.append(f"| {i} | 0x{code:02X} | COBS code: {code - 1} data byte(s), {tail} |")
        for k in range(1, code):
            rows.append(f"| {i + k} | 0x{body[i + k]:02X} | packet byte {data_index} |")
            data_index += 1
        data_index += 1 if more else 0
        i += code
    rows.append(f"| {len(body)} | 0x00 | frame delimiter |")
    rows += ["", f"Hex: `{frame.hex()}`"]
    return "\n".join(rows) + "\n"


def render_vectors() -> str:
    lines = [
        f"# virhc protocol v{p.VERSION} test vectors. GENERATED by `python -m virhc codegen` from",
        "# virhc/codegen/protocol/catalog.py through virhc/host/protocol.py; do not edit.",
        "# Specification: runtime/protocol.md.",
        "#",
        "# Each vector is one line `name <hex of the complete on-wire frame incl. the",
        "# trailing 00>`, preceded by a `# {json}` comment line describing it:",
        "#   good vectors:   {\"name\", \"message\" (catalog name), \"seq\", \"fields\"}: decode to",
        "#                   exactly these values and re-encode to exactly these bytes; the",
        "#                   line `= name ...` after the frame is the decoded message in the",
        "#                   text form both codecs write (name=value, %.17g, texts in hex);",
        "#   refuse_*:       like good vectors, but the receiver's validation refuses the",
        "#                   field \"refuse\" names (ERROR bad_value, field = its index);",
        "#   reject_*:       a CRC-good packet the frame decoder returns (frames_ok + 1) but",
        "#                   the message layer refuses; \"expect\" is the FAULTS counter of a",
        "#                   receiver that accepts the type, \"device\" the firmware's;",
        "#   bad_*:          no packet comes out; \"expect\" is the link counter that goes up",
        "#                   by exactly one (all other counters unchanged).",
        "# Floats in the JSON are shortest round-trip decimal (Python repr).",
    ]
    for v in build_vectors():
        lines.append("#")
        lines.append("# " + json.dumps(v.meta, separators=(", ", ": ")))
        lines.append(f"{v.name} {v.frame.hex()}")
        if "fields" in v.meta:
            msg = p.message_from_dict(v.meta["message"], v.meta["fields"])
            lines.append(f"= {v.name} {p.message_text(msg)}".rstrip())
    return "\n".join(lines) + "\n"


def render_layouts() -> str:
    """Markdown: one byte table per message payload, from the schema (virhc/codegen/protocol/emit_doc.py)."""
    return emit_doc.render_layouts(p.SCHEMA, p.DIMS, p.MODEL_DEFAULTS)


def render_vectors_md() -> str:
    return "```\n" + render_vectors() + "```\n"


def _schema_block(render: Any) -> Any:
    return lambda: render(p.SCHEMA, p.DIMS)


#: protocol.md's generated blocks, by marker key. Those that need only the schema come from
def render_model_ranges() -> str:
    """Section 10: per shipped model, what CONFIGURE `reference` and `params` carry and accept
    (the model descriptions' reference parameters and physical parameters, the schema's range)."""
    from virhc.codegen.protocol.schema import number_text as num
    from virhc.models import MODELS

    params_range = p.SCHEMA.message("CONFIGURE").field("params").range
    out: list[str] = []
    for model in MODELS.values():
        out += [f"#### {model.name}", "",
                "| CONFIGURE field | index | name | unit | default | accepted | meaning |",
                "|---|---:|---|---|---|---|---|"]
        for i, (name, r) in enumerate(model.reference_defaults.items()):
            out.append(f"| reference | {i} | {name} | {r.unit or '-'} | {num(float(r.default))} | "
                       f"[{num(float(r.min))}, {num(float(r.max))}] | {r.meaning or '-'} |")
        for i, (name, value) in enumerate(model.params.items()):
            out.append(f"| params | {i} | {name} | {model.units.get(name, '-')} | {num(float(value))} | "
                       f"{params_range.text()} | {model.meanings.get(name, '-')} |")
        out.append("")
    return "\n".join(out).rstrip() + "\n"


#: virhc/codegen/protocol/emit_doc.py (for the crane's dims, p.DIMS = model_dims(CRANE)); the
#: worked example and the vectors go through the codec.
_BLOCKS = {
    **{key: _schema_block(render) for key, render in emit_doc.BLOCKS.items()},
    "layouts": render_layouts,
    "example": render_example,
    "vectors": render_vectors_md,
    "model_ranges": render_model_ranges,
}


def render_spec(text: str) -> str:
    """protocol.md with every `<!-- BEGIN GENERATED: x -->..<!-- END GENERATED: x -->`
    block of ``_BLOCKS`` replaced by its current content (each marker pair must be present)."""
    for key, render in _BLOCKS.items():
        begin, end = f"<!-- BEGIN GENERATED: {key} -->", f"<!-- END GENERATED: {key} -->"
        i, j = text.find(begin), text.find(end)
        if i < 0 or j < i:
            raise ValueError(f"{SPEC_PATH.name}: markers for the {key!r} block are missing")
        text = text[:i + len(begin)] + "\n" + render() + text[j:]
    return text


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m virhc.host.protocol_vectors", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--check", action="store_true", help="exit 1 if a file is stale")
    args = ap.parse_args(argv)
    wanted = {VECTORS_PATH: render_vectors(), SPEC_PATH: render_spec(SPEC_PATH.read_text())}
    stale = [path for path, text in wanted.items()
             if not path.is_file() or path.read_text() != text]
    if args.check:
        for path in stale:
            print(f"stale: {path.relative_to(ROOT)}", file=sys.stderr)
        return 1 if stale else 0
    for path in stale:
        path.write_text(wanted[path])
        print(f"wrote {path.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
