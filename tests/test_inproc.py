"""The firmware in process (virhc/host/inproc.py over the core module's in-memory HAL) against the
same firmware on a pty: the same code in lockstep, so the same run to round-off, and the same
handling of a broken line."""
from __future__ import annotations

import random

import numpy as np
import pytest

from virhc.host import protocol as proto
from virhc.host.inproc import InProcessPort, start_in_process
from virhc.host.runner import run_closed_loop
from virhc.host.settings import RunSettings

from firmware_fixtures import host_target


def _run(target, settings: RunSettings) -> dict:
    try:
        return run_closed_loop(settings, target, progress=False)
    finally:
        target.close()


def _commands(res) -> np.ndarray:
    return np.array([list(c.target) + list(c.velocity) for c in res["trace"].commands if c is not None])


def test_closed_loop_in_process_matches_the_pty_firmware(built):
    settings = RunSettings(controller="rhc", rate_hz=10.0, horizon=15, duration_s=3.0, scenario="nominal", seed=0)
    pty = _run(host_target(built), settings)
    inproc = _run(start_in_process(build_dir=built), settings)
    assert (inproc["summary"]["target"], pty["summary"]["target"]) == ("inproc", "host")
    assert inproc["summary"]["firmware"] == pty["summary"]["firmware"]
    c_pty, c_in = _commands(pty), _commands(inproc)
    assert len(c_pty) == len(c_in) == settings.steps
    assert np.abs(c_pty - c_in).max() <= 1e-12
    rms_pty, rms_in = pty["summary"]["rms_error_m"], inproc["summary"]["rms_error_m"]
    assert 0.0 < rms_pty < 0.05
    assert rms_in == pytest.approx(rms_pty, rel=1e-9, abs=0.0)
    its = lambda res: [t.iterations for t in res["trace"].telemetry if t is not None]
    assert its(inproc) == its(pty)


def test_another_models_firmware_in_process_matches_its_pty_firmware():
    """pendcart (build-pendcart/): the same model-generic loop on both targets, the same commands."""
    from virhc.models import PENDCART
    from virhc.host.model_loop import ModelLoopSettings, run_model_loop, start_model_firmware
    from model_firmware_support import run_or_fail, shipped_model_firmware

    exe = shipped_model_firmware(PENDCART)
    build = exe.parent.parent
    run_or_fail(["cmake", "--build", str(build), "--target", "virhc_core_pendcart"], "build")
    settings = ModelLoopSettings(controller="rhc", rate_hz=10.0, horizon=15, duration_s=3.0)
    runs = {}
    for name, start in (("pty", lambda: start_model_firmware(PENDCART, exe)),
                        ("inproc", lambda: start_in_process("pendcart", build_dir=build))):
        with start() as target:
            runs[name] = run_model_loop(PENDCART, target.link, settings, info=target.info, target_name=target.name)
    assert runs["inproc"].info.model_name == "pendcart"
    assert runs["pty"].target.shape == runs["inproc"].target.shape and len(runs["pty"].target) == 30  # 3 s at 10 Hz
    assert np.ptp(runs["pty"].target) > 0.05  # the cart moves: a run worth comparing
    assert np.abs(runs["pty"].target - runs["inproc"].target).max() <= 1e-12
    assert np.abs(runs["pty"].q_true - runs["inproc"].q_true).max() <= 1e-12


def test_garbage_in_is_counted_and_the_firmware_still_answers(built):
    target = start_in_process(build_dir=built)
    try:
        link = target.link
        rng = random.Random(3)
        # Random bytes with frame delimiters among them: broken frames, each counted, none fatal.
        garbage = bytes(rng.randrange(256) for _ in range(4000)) + b"\x00"
        link.port.write(garbage)
        corrupted = bytearray(proto.encode_frame(proto.Hello(), 7))
        corrupted[3] ^= 0x10
        link.port.write(bytes(corrupted))  # exactly one CRC error more
        info = link.request(proto.Hello(), [proto.Info])
        assert info.model_name == "crane"
        f = link.request(proto.GetFaults(), [proto.Faults])
        assert f.crc_errors >= 1
        assert f.cobs_errors + f.short_frames + f.crc_errors + f.oversize_frames + f.version_errors >= 2
    finally:
        target.close()


def test_port_read_honours_its_timeout_on_a_quiet_line(built):
    import time

    from virhc.host.core_binding import load

    port = InProcessPort(load("crane", built), timeout=0.05)
    t0 = time.monotonic()
    assert port.read(10) == b""  # nothing was asked: the firmware says nothing
    assert 0.04 <= time.monotonic() - t0 < 1.0
    port.close()
    with pytest.raises(OSError):
        port.write(b"\x00")
