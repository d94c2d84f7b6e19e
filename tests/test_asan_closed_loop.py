"""Host-in-the-loop runs against the ASan+UBSan firmware: every controller, short runs.

The same closed loop as `python -m virhc run` (virhc.host.runner.run_closed_loop over
virhc.host.targets.start_host_firmware, VIRHC_FIRMWARE pointing at the ASan binary): each run
completes, tracks within loose but meaningful bounds, every COMMAND is finite and within
the limits, and crane_fw exits 0 with no sanitizer report on its stderr.
"""
from __future__ import annotations

import math
import os
import signal
import subprocess
import time

import numpy as np
import pytest

import stream_fuzz as sf
from virhc.host import protocol as proto
from virhc.host.runner import run_closed_loop
from virhc.host.settings import LIMITS, RunSettings
from virhc.host.targets import start_host_firmware

DURATION_S = 4.0
# (controller, scenario) -> (rms, max) tracking error bounds in m. Measured here (4 s at
# 10 Hz, seed 0; RMS / max): ik 0.072 / 0.120, lqr 0.034 / 0.108, rhc 0.015 / 0.066,
# full-ff 0.015 / 0.066, full-fb 0.015 / 0.066, rhc realistic 0.028 / 0.085. The bounds
# are about 1.5 times that; holding still would give 0.41 / 0.52 (the path moves away).
BOUNDS = {
    ("ik", "nominal"): (0.11, 0.18),
    ("lqr", "nominal"): (0.05, 0.16),
    ("rhc", "nominal"): (0.025, 0.10),
    ("full-ff", "nominal"): (0.025, 0.10),
    ("full-fb", "nominal"): (0.025, 0.10),
    ("rhc", "realistic"): (0.045, 0.13),
}


@pytest.fixture(scope="module")
def asan_exe():
    return sf.require_asan_firmware()


def run_on_asan(exe, monkeypatch, settings: RunSettings) -> dict:
    monkeypatch.setenv("VIRHC_FIRMWARE", str(exe))
    target = start_host_firmware(timeout=30.0)
    try:
        res = run_closed_loop(settings, target, progress=False)
    finally:
        # SIGTERM and a generous wait of our own (an ASan exit on a loaded machine can take
        # longer than Target.close()'s 3 s before it falls back to SIGKILL).
        t0 = time.monotonic()
        target.link.close()
        if target.process.poll() is None:
            os.kill(target.process.pid, signal.SIGTERM)
            try:
                target.process.wait(timeout=30.0)
            except subprocess.TimeoutExpired:
                pass
        closing_s = time.monotonic() - t0
        target.close()
        stderr = target.process.stderr.read() if target.process.stderr is not None else ""
    report = sf.sanitizer_report(stderr)
    assert report is None, f"sanitizer report on crane_fw's stderr:\n{report}"
    assert target.process.returncode == 0, \
        f"crane_fw exited with {target.process.returncode} ({closing_s:.2f} s after SIGTERM): {stderr[-2000:]}"
    return res


@pytest.mark.parametrize("controller,scenario", list(BOUNDS))
def test_closed_loop_on_the_asan_firmware(asan_exe, monkeypatch, controller, scenario):
    s = RunSettings(controller=controller, rate_hz=10.0, horizon=15, duration_s=DURATION_S, scenario=scenario,
                    seed=0)
    res = run_on_asan(asan_exe, monkeypatch, s)
    summary = res["summary"]
    print(f"\n{controller} {scenario}: rms {summary['rms_error_m']:.4f} m, max {summary['max_error_m']:.4f} m, "
          f"solver {summary['solver_status']}, faults {summary['faults']}")
    assert summary["steps"] == 40
    commands = list(res["trace"].commands)
    assert len(commands) == 40 and all(c is not None for c in commands), "a tick without a COMMAND"
    xr_min, xr_max, r_min, r_max, vx, vr = LIMITS
    for k, c in enumerate(commands):
        assert c.mode == proto.Mode.RUN, f"tick {k}: mode {c.mode}"
        assert all(math.isfinite(v) for v in c.velocity + c.target), f"tick {k}: {c!r}"
        assert xr_min - 1e-9 <= c.target[0] <= xr_max + 1e-9, f"tick {k}: {c!r}"
        assert r_min - 1e-9 <= c.target[1] <= r_max + 1e-9, f"tick {k}: {c!r}"
        assert abs(c.velocity[0]) <= vx + 1e-12 and abs(c.velocity[1]) <= vr + 1e-12, f"tick {k}"
        assert not c.flags & (proto.CMD_SAFE | proto.CMD_FAULT | proto.CMD_WATCHDOG), f"tick {k}: flags {c.flags}"
    rms_bound, max_bound = BOUNDS[(controller, scenario)]
    assert summary["rms_error_m"] < rms_bound and summary["max_error_m"] < max_bound, \
        (summary["rms_error_m"], summary["max_error_m"])
    assert np.all(np.isfinite(res["error"]))
    faults = summary["faults"]
    for name in ("cobs_errors", "crc_errors", "short_frames", "oversize_frames", "version_errors", "unknown_type",
                 "bad_length", "bad_value", "bad_mode", "watchdog_trips", "vi_failures", "solver_failures"):
        assert faults[name] == 0, f"{name} = {faults[name]}"
    if controller == "rhc":
        assert summary["solver_status"]["failed"] == 0
    if scenario == "nominal":
        assert faults["rejected_measurements"] == 0 and faults["missing_measurements"] == 0


@pytest.mark.parametrize("controller", ["lqr", "rhc", "full-fb"])
def test_substeps_on_the_asan_firmware(asan_exe, monkeypatch, controller):
    """Four VI steps per interval: the chained step, linearization and second-order term (RHC's
    Newton, the LQR's and the full-horizon plan's gains, the estimator's prediction) under the
    sanitizers, with every command finite and no VI or solver failure."""
    s = RunSettings(controller=controller, rate_hz=4.0, horizon=15, duration_s=DURATION_S, seed=0, substeps=4)
    res = run_on_asan(asan_exe, monkeypatch, s)
    summary = res["summary"]
    assert summary["substeps"] == 4 and summary["steps"] == 16
    commands = list(res["trace"].commands)
    assert all(c is not None and all(math.isfinite(v) for v in c.velocity + c.target) for c in commands)
    assert summary["faults"]["vi_failures"] == 0 and summary["faults"]["solver_failures"] == 0
    assert summary["rms_error_m"] < 0.05
