"""Injected link faults: whole frames corrupted or dropped, and nothing lost in the counting.

A corrupted frame has one bit of one COBS data byte flipped (never into 0x00): the firmware
must count exactly one link error for it, and a corrupted or dropped MEASUREMENT must be
exactly one lost tick (no COMMAND ever), never an aborted run.

Measured (RHC N = 15, 30 Hz, realtime, 10 s, nominal, fault seed 1, this 2-core machine).
The firmware carries its prediction over the ticks that never arrived, so on the nominal
plant tracking does not suffer from the losses at all (before that: 1.38 cm at 20 % dropped):

| MEASUREMENT frames | RMS     | max     | lost ticks = injected | firmware crc_errors | firmware missing |
|--------------------|---------|---------|-----------------------|---------------------|------------------|
| none               | 0.77 cm | 6.59 cm | 0                     | 0                   | 0                |
| 5 % dropped        | 0.76 cm | 6.59 cm | 16                    | 0                   | 16               |
| 5 % corrupted      | 0.76 cm | 6.59 cm | 16                    | 16                  | 16               |
| 20 % dropped       | 0.76 cm | 6.59 cm | 63                    | 0                   | 63               |
"""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from virhc.host import protocol as proto
from virhc.host.experiment import run_one
from virhc.host.link import FaultInjection, cobs_code_positions, flip_one_data_bit
from virhc.host.settings import RunSettings

ROOT = Path(__file__).resolve().parent.parent
LINK_ERRORS = ("cobs_errors", "crc_errors", "short_frames", "oversize_frames")


def _messages():
    rng = np.random.default_rng(7)
    yield proto.Hello()
    yield RunSettings().configure_message()  # the longest frame (about 380 bytes)
    yield proto.Start()
    for k in range(50):
        q = tuple(rng.normal(size=4) * rng.choice([0.0, 1e-3, 1.0]))  # zeros give long COBS runs
        yield proto.Measurement(tick=k, time=k / 30.0, flags=int(rng.integers(2)), q=q)
        yield proto.ReferencePoint(time=k / 30.0, y=(float(q[0]), float(q[1])))


def test_one_corrupted_frame_is_exactly_one_crc_error():
    """The decoder (the firmware's twin, same vectors) sees every damaged frame as one crc error."""
    rng = np.random.default_rng(0)
    frames = [proto.encode_frame(m, 1 + i % 255) for i, m in enumerate(_messages())]
    for trial in range(20):
        for frame in frames:
            bad = flip_one_data_bit(frame, rng)
            assert len(bad) == len(frame) and bad[-1] == 0 and 0 not in bad[:-1]
            assert sum(a != b for a, b in zip(bad, frame)) == 1
            assert cobs_code_positions(bad) == cobs_code_positions(frame)
            dec = proto.FrameDecoder()
            assert dec.feed(bad) == []
            c = dec.counters
            assert (c.crc_errors, c.cobs_errors, c.short_frames, c.oversize_frames, c.frames_ok) == (1, 0, 0, 0, 0)
            assert [p.message for p in dec.feed(frame)]  # the next good frame decodes again


def test_fault_probabilities_are_per_frame_and_counted_by_kind():
    f = FaultInjection(corrupt_prob=0.2, drop_prob=0.1, setup_corrupt_prob=0.0, setup_drop_prob=0.0, seed=3)
    frame = proto.encode_frame(proto.Measurement(tick=1, q=(0.1, 0.2, 0.3, 1.0)), 1)
    out = [f.apply("MEASUREMENT", frame) for _ in range(5000)]
    dropped, corrupted = sum(o is None for o in out), sum(o is not None and o != frame for o in out)
    assert f.dropped["MEASUREMENT"] == dropped and f.corrupted["MEASUREMENT"] == corrupted
    assert abs(dropped / 5000 - 0.1) < 0.02 and abs(corrupted / 5000 - 0.2) < 0.02
    setup = proto.encode_frame(RunSettings().configure_message(), 2)
    assert all(f.apply("CONFIGURE", setup) == setup for _ in range(100))  # setup odds are 0
    assert f.apply("GET_FAULTS", proto.encode_frame(proto.GetFaults(), 3)) is not None
    with pytest.raises(ValueError, match="drop_prob must be in \\[0, 1\\), got 1.5"):
        FaultInjection(drop_prob=1.5)


def _assert_nothing_lost(sm: dict) -> dict:
    """Firmware counters against what the host injected."""
    f, hl = sm["faults"], sm["host_link"]
    inj = hl["injected"]
    sent = sum(inj["sent"].values())
    assert sum(f[k] for k in LINK_ERRORS) == inj["corrupted_frames"], (f, inj)
    assert f["crc_errors"] == inj["corrupted_frames"]
    assert f["frames_ok"] == sent - inj["corrupted_frames"] - inj["dropped_frames"], (f["frames_ok"], inj)
    damaged_measurements = inj["corrupted"].get("MEASUREMENT", 0) + inj["dropped"].get("MEASUREMENT", 0)
    assert hl["lost_ticks"] == damaged_measurements, (hl, inj)
    assert f["watchdog_trips"] == 0 and f["bad_value"] == 0
    return inj


def test_heavy_damage_in_setup_and_loop_is_survived_and_counted(built, tmp_path):
    """20 % of MEASUREMENT frames corrupted and 5 % dropped, 20 % / 10 % of every other frame:
    per-byte damage at these odds never got CONFIGURE through; now the run completes."""
    os.environ["VIRHC_FIRMWARE"] = str(built / "bin" / "crane_fw")
    t = np.linspace(0.0, 6.0, 121)
    ref = tmp_path / "path.csv"
    ref.write_text("t,xm,ym\n" + "\n".join(f"{a:.4f},{0.2 * np.sin(a):.6f},{-0.02 * a:.6f}" for a in t) + "\n")
    s = RunSettings(controller="rhc", rate_hz=30.0, duration_s=5.0, reference=str(ref))
    res, _ = run_one(s, "host", tmp_path / "out", progress=False, corrupt_prob=0.2, drop_prob=0.05,
                     setup_corrupt_prob=0.2, setup_drop_prob=0.1, seed_faults=2)
    sm = res["summary"]
    assert sm["steps"] == 150
    inj = _assert_nothing_lost(sm)
    assert inj["corrupted"]["MEASUREMENT"] > 15 and inj["dropped"]["MEASUREMENT"] > 2
    assert inj["corrupted"].get("REFERENCE_POINT", 0) + inj["dropped"].get("REFERENCE_POINT", 0) > 10
    # trace.csv marks the ticks without a COMMAND.
    rows = (tmp_path / "out" / "trace.csv").read_text().splitlines()
    late_col = rows[0].split(",").index("cmd_late")
    no_command = sum(r.split(",")[late_col] == "1" for r in rows[1:-1])
    assert no_command == sm["host_link"]["lost_ticks"] + sm["host_link"]["late_commands"]
    assert sm["rms_error_m"] < 0.03  # measured 1.7 cm; 0.56 cm without faults


def test_rhc_at_30hz_realtime_with_5_percent_of_measurements_dropped(built):
    os.environ["VIRHC_FIRMWARE"] = str(built / "bin" / "crane_fw")
    s = RunSettings(controller="rhc", rate_hz=30.0, duration_s=10.0, realtime=True)
    res, _ = run_one(s, "host", None, progress=False, drop_prob=0.05)
    sm = res["summary"]
    assert sm["steps"] == 300
    inj = _assert_nothing_lost(sm)
    assert 5 <= inj["dropped_frames"] <= 30  # 5 % of 300
    assert sm["rms_error_m"] <= 0.010  # measured 0.76 cm (0.77 cm without drops)
    # The firmware sees a lost tick when the next one arrives: only trailing losses go unseen.
    assert 0 <= inj["dropped_frames"] - sm["faults"]["missing_measurements"] <= 2


def test_run_help_explains_the_fault_options():
    out = subprocess.run([sys.executable, "-m", "virhc", "run", "--help"], capture_output=True, text=True, cwd=ROOT)
    for opt in ("--corrupt-prob", "--drop-prob", "--setup-corrupt-prob", "--setup-drop-prob", "--fault-seed"):
        assert opt in out.stdout
    bad = subprocess.run([sys.executable, "-m", "virhc", "run", "--drop-prob", "1.0"], capture_output=True,
                         text=True, cwd=ROOT)
    assert bad.returncode == 2 and "must be in [0, 1), got 1.0" in bad.stderr
