"""Write the seed corpora of the fuzz harnesses (reproducibly) from the Python codec.

    .venv/bin/python tests/fuzz/make_seeds.py          # rewrites tests/fuzz/corpus/*/seeds/
    .venv/bin/python tests/fuzz/make_seeds.py --check  # fails if the checked-in seeds differ

fuzz_decoders seeds are byte streams of frames: every vector of
runtime/protocol/protocol_vectors.txt (virhc.host.protocol_vectors), one stream of all of them,
and corrupted variants. fuzz_firmware seeds are programs in the format of
tests/fuzz/program.hpp: one valid session per controller (CONFIGURE encoded by
virhc.host.protocol, START, measurements, STOP / ESTOP / RESET), plus sessions that reach the
watchdog, the streamed reference and the refusals (validate() ranges, reserved MEASUREMENT
flag bits, REFERENCE_POINT out of range, CONFIGURE relations). Version bytes come from
virhc.host.protocol.VERSION, so the seeds follow the protocol version.
"""
from __future__ import annotations

import argparse
import struct
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from virhc.host import protocol as p  # noqa: E402
from virhc.host import protocol_vectors as pv  # noqa: E402
from virhc.host.settings import RunSettings  # noqa: E402

CORPUS = Path(__file__).resolve().parent / "corpus"

# Opcodes of program.hpp.
(CFG_T, CFG_RAW, START, STOP, ESTOP, RESET, HELLO, GET_FAULTS, MEAS, REFPT, WAIT, RAW, FRAME, CHUNK, CLOCK,
 BATCH) = range(16)


class Program:
    def __init__(self, call_us_code: int = 4, byte_us: int = 87, chunk: int = 64):
        self.b = bytearray([call_us_code, byte_us, chunk - 1])

    def op(self, code: int, *parts: bytes) -> "Program":
        self.b.append(code)
        for part in parts:
            self.b += part
        return self

    def cfg_raw(self, msg: p.Configure) -> "Program":
        payload = p.encode_payload(msg)
        assert len(payload) == p.payload_size(p.Configure)
        return self.op(CFG_RAW, payload)

    def cfg_t(self, tmpl: int, patches: list[tuple[int, bytes]] = ()) -> "Program":
        body = bytes([tmpl, len(patches)])
        for slot, value in patches:
            assert len(value) == 8
            body += bytes([slot, 0xFF]) + value  # kind 0xFF: the raw 8 bytes
        return self.op(CFG_T, body)

    def meas(self, n: int, valid: bool = True, pert: int = 128) -> "Program":
        for _ in range(n):
            self.op(MEAS, bytes([1 if valid else 0, pert]))
        return self

    def meas_explicit(self, tick: int | None, time: float | None, q, valid: bool = True) -> "Program":
        ctl = (1 if valid else 0) | (2 if tick is not None else 0) | (4 if time is not None else 0) | 8
        body = bytes([ctl])
        if tick is not None:
            body += struct.pack("<I", tick)
        if time is not None:
            body += struct.pack("<d", time)
        body += struct.pack("<4d", *q)
        return self.op(MEAS, body)

    def wait_ms(self, ms: int) -> "Program":
        return self.op(WAIT, struct.pack("<H", ms))

    def frame(self, version: int, type_: int, payload: bytes) -> "Program":
        return self.op(FRAME, bytes([version, type_]) + struct.pack("<H", len(payload)) + payload)

    def message(self, msg) -> "Program":
        """Any message of this protocol version as it is, through a FRAME op (no checks)."""
        return self.frame(p.VERSION, int(type(msg).TYPE), p.encode_payload(msg))

    def bytes(self) -> bytes:
        return bytes(self.b)


def f64(v: float) -> bytes:
    return struct.pack("<d", v)


def settings_for(controller: str, **kw) -> p.Configure:
    # Small, fast runs: 10 Hz, short windows and plans (the harness bounds them anyway).
    base = dict(controller=controller, rate_hz=10.0, horizon=4, duration_s=1.5)
    base.update(kw)
    return RunSettings(**base).configure_message()


def firmware_seeds() -> dict[str, bytes]:
    seeds: dict[str, bytes] = {}
    for name in ("ik", "lqr", "rhc", "full-ff", "full-fb"):
        prog = Program().op(HELLO).cfg_raw(settings_for(name)).op(START).meas(12).op(GET_FAULTS).op(STOP).op(RESET)
        seeds[f"session_{name}"] = prog.bytes()
    for tmpl in range(8):
        prog = Program(call_us_code=10, chunk=7).cfg_t(tmpl).op(START).meas(8).meas(2, valid=False).meas(4, pert=200)
        seeds[f"template_{tmpl}"] = prog.op(ESTOP).op(RESET).bytes()
    # Templates with patches that change nothing (kind 0x98: times 2^0) on the fields whose
    # extreme values matter (noise, limits, rate, horizon, duration): one mutated byte away.
    for tmpl in (0, 1, 2, 3):
        patches = bytes([tmpl, 3, 41, 0x98, 37, 0x98, 26 + tmpl, 0x98])
        seeds[f"template_{tmpl}_patched"] = Program().op(CFG_T, patches).op(START).meas(6).op(STOP).bytes()
    # The watchdog: RUN, then silence longer than watchdog_s.
    seeds["watchdog_rhc"] = Program().cfg_t(2).op(START).meas(3).wait_ms(1500).meas(2).op(RESET).bytes()
    # Streamed reference: points first, then the run.
    prog = Program().cfg_raw(settings_for("rhc", reference="stream"))
    for _ in range(20):
        prog.op(REFPT, bytes([0]))
    seeds["streamed_rhc"] = prog.op(START).meas(8).op(STOP).bytes()
    prog = Program().cfg_t(7)
    for _ in range(20):
        prog.op(REFPT, bytes([0x10]))
    seeds["streamed_full_fb"] = prog.op(START).meas(8).op(STOP).bytes()
    # Refusals: START before CONFIGURE, CONFIGURE in RUN, a bad field, bad frames.
    seeds["refusals"] = (Program().op(START).cfg_t(1).op(START).cfg_t(2).op(RESET).op(STOP).op(RESET)
                         .cfg_t(2, [(2, struct.pack("<Q", 400))])      # horizon over capacity
                         .cfg_t(0, [(4, f64(0.5))])                    # rate_hz below 1
                         .cfg_t(0, [(1, bytes([4]) + bytes(7))])       # reserved flag bit
                         .frame(p.VERSION + 1, p.MsgType.HELLO, b"")    # bad version
                         .frame(p.VERSION, 0x3E, b"\x01\x02")           # unknown type
                         .frame(p.VERSION, p.MsgType.MEASUREMENT, bytes(10))  # MEASUREMENT of bad length
                         .op(RAW, bytes([3, 1, 2, 3]))                  # a bad COBS frame
                         .op(GET_FAULTS).bytes())
    # CONFIGURE: validate() names the first bad field in wire order; then the relations of
    # runtime/core/config.cpp (limits out of order, reference outside the limits).
    seeds["configure_refusals"] = (Program().cfg_t(0, [(4, f64(0.5)), (49, f64(float("nan")))])
                                   .cfg_t(0, [(49, f64(0.0)), (37, f64(-1.0))])
                                   .cfg_t(0, [(26, f64(2.0))])
                                   .cfg_t(1, [(28, f64(2.0))])
                                   .cfg_t(2, [(32, f64(4.0))])
                                   .cfg_t(2).op(START).meas(2).op(STOP).bytes())
    # Requests validate() refuses: MEASUREMENTs with each reserved flag bit (ERROR bad_value
    # field 2, then the COMMAND of a missing sample), in IDLE and in RUN, and
    # REFERENCE_POINTs out of range (field time / y) or not later than the last (time).
    prog = Program().cfg_raw(settings_for("lqr")).message(p.Measurement(tick=0, time=0.0, flags=0x81,
                                                                       q=[0.0, 0.0, 0.0, 1.0]))
    prog.op(START).meas(2)
    for bit in range(1, 8):
        prog.message(p.Measurement(tick=1 + bit, time=0.1 * (1 + bit), flags=1 | (1 << bit), q=[0.0, 0.0, 0.0, 1.0]))
        prog.meas(1)
    seeds["refused_measurements"] = prog.op(GET_FAULTS).op(STOP).bytes()
    prog = Program().cfg_raw(settings_for("rhc", reference="stream"))
    for point in ((1.0, 5.5, 0.0), (-1.0, 0.0, 0.0), (1.0, 0.0, float("nan")), (1e7, 0.0, 0.0),
                  (2.0, 0.1, 0.0), (2.0, 0.2, 0.0), (1.5, 0.2, 0.0)):
        prog.message(p.ReferencePoint(time=point[0], y=tuple(point[1:])))
    seeds["refused_reference_points"] = prog.op(GET_FAULTS).op(RESET).bytes()
    # Measurements the estimator has to reject: NaN, far away, missing.
    seeds["odd_measurements"] = (Program().cfg_t(1).op(START).meas(3)
                                 .meas_explicit(None, None, (float("nan"), 0.0, 0.0, 1.0))
                                 .meas_explicit(None, None, (3.0, 0.0, 3.0, 1.0))
                                 .meas_explicit(None, None, (3.0, 0.0, 3.0, 1.0))
                                 .meas_explicit(None, None, (3.0, 0.0, 3.0, 1.0))
                                 .meas(3, valid=False).meas(2).op(STOP).bytes())
    seeds["full_ff_ticks"] = (Program().cfg_t(3).op(START).meas_explicit(0, 0.0, (0.0, 0.0, 0.0, 1.0))
                              .meas_explicit(19, 1.9, (0.0, 0.0, 0.0, 1.0))
                              .meas_explicit(25, 2.5, (0.0, 0.0, 0.0, 1.0)).op(STOP).bytes())
    # ESTOP read ahead: queued behind a START (full-horizon plan) and behind measurements.
    seeds["estop_preempts_start"] = (Program().cfg_t(4).op(BATCH, bytes([2])).op(START).op(ESTOP)
                                     .meas(2).op(RESET).bytes())
    seeds["estop_preempts_rhc"] = (Program().cfg_t(2).op(START).meas(2).op(BATCH, bytes([3])).meas(2).op(ESTOP)
                                   .meas(1).op(RESET).bytes())
    return seeds


def decoder_seeds() -> dict[str, bytes]:
    vectors = pv.build_vectors()
    seeds = {f"vector_{v.name}": v.frame for v in vectors}
    seeds["all_vectors"] = b"".join(v.frame for v in vectors)
    # A stream with leading garbage, lone delimiters and a frame cut in the middle.
    good = [v.frame for v in vectors if not v.name.startswith(("bad_", "reject_"))]
    seeds["resync"] = b"\x00\x00\x41\x42" + good[0] + b"\x00" + good[1][: len(good[1]) // 2] + b"\x00" + good[2]
    cfg = p.encode_frame(settings_for("rhc"), 3)
    seeds["configure_rhc"] = cfg
    seeds["configure_flipped"] = cfg[:40] + bytes([cfg[40] ^ 0x10]) + cfg[41:]
    return seeds


def write(check: bool) -> int:
    stale = 0
    for harness, seeds in (("fuzz_decoders", decoder_seeds()), ("fuzz_firmware", firmware_seeds())):
        out = CORPUS / harness / "seeds"
        out.mkdir(parents=True, exist_ok=True)
        for name, data in sorted(seeds.items()):
            path = out / name
            if check:
                if not path.is_file() or path.read_bytes() != data:
                    print(f"stale seed: {path.relative_to(ROOT)}")
                    stale += 1
            else:
                path.write_bytes(data)
        known = set(seeds)
        for path in out.iterdir():
            if path.name not in known:
                if check:
                    print(f"seed not written by make_seeds.py: {path.relative_to(ROOT)}")
                    stale += 1
                else:
                    path.unlink()
    return 1 if stale else 0


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="compare instead of writing")
    sys.exit(write(ap.parse_args().check))
