"""What the model-firmware tests share: building a model's firmware, running its loops, and the
checks every closed-loop run through the real binary must pass.

Used by tests/test_model_firmware.py (pendcart), tests/test_crane3d.py and
tests/test_own_model.py (a model file from tests/models/, generated into a temporary directory).
The model-specific checks (reference, tracking bounds, measured numbers) stay in those modules.
"""
from __future__ import annotations

import dataclasses
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from virhc.codegen.model import MechanicalModel
from virhc.host import protocol as proto
from virhc.host.model_loop import ModelLoopResult, model_firmware_path, run_model_loop, start_model_firmware, summary
from virhc.host.model_run import build_dir as model_build_dir

ROOT = Path(__file__).resolve().parent.parent

# Every counter of FAULTS that means something went wrong; all must stay zero in a clean run.
ERROR_COUNTERS = ("cobs_errors", "crc_errors", "short_frames", "oversize_frames", "version_errors", "unknown_type",
                  "bad_length", "bad_value", "bad_mode", "rejected_measurements", "missing_measurements",
                  "watchdog_trips", "vi_failures", "solver_failures", "deadline_misses", "reference_overflow",
                  "estimator_resets", "nonfinite_faults")
# Tolerances: commands are clamped by the firmware exactly, the plant integrates them (round-off).
COMMAND_EPS = 1e-12
PLANT_EPS = 1e-9


# --- building ---------------------------------------------------------------------------------
def run_or_fail(cmd: list[str], what: str) -> subprocess.CompletedProcess:
    """Run ``cmd`` in the repository; a failure fails the test with the tail of its output."""
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if proc.returncode != 0:
        pytest.fail(f"{what} failed ({' '.join(cmd)}):\n{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}")
    return proc


def configure_model_build(model: MechanicalModel, build: Path, generated: Path | None = None) -> None:
    """``cmake`` configure of ``build`` for ``model`` (Release; against ``generated`` C if given)."""
    cmd = ["cmake", "-S", str(ROOT), "-B", str(build), "-G", "Ninja" if shutil.which("ninja") else "Unix Makefiles",
           "-DCMAKE_BUILD_TYPE=Release", f"-DVIRHC_MODEL={model.name}",
           f"-DPython_EXECUTABLE={sys.executable}"]  # nanobind's, for the model's core module
    if generated is not None:
        cmd.append(f"-DVIRHC_GENERATED_DIR={generated}")
    cmeel = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix"  # Eigen from the venv
    if cmeel.is_dir():
        cmd.append(f"-DCMAKE_PREFIX_PATH={cmeel}")
    run_or_fail(cmd, "configure")


def build_model_firmware(model: MechanicalModel, build: Path) -> Path:
    """Build only ``<name>_fw`` in a configured tree (not the whole tree); returns the binary."""
    run_or_fail(["cmake", "--build", str(build), "--target", f"{model.name}_fw"], "build")
    return model_firmware_path(model, build)


def shipped_model_firmware(model: MechanicalModel) -> Path:
    """The firmware of a shipped model, in ``$VIRHC_<NAME>_BUILD_DIR`` or ``build-<name>/``
    (virhc/host/model_run.py's tree), configured once and brought up to date.

    Not virhc.host.model_run.ensure_host_firmware: that honours ``$VIRHC_FIRMWARE``, which other
    tests point at the crane's binary, and would keep a tree configured for another model.
    """
    build = Path(os.environ.get(f"VIRHC_{model.name.upper()}_BUILD_DIR", model_build_dir(model)))
    cache = build / "CMakeCache.txt"
    if not cache.is_file() or f"VIRHC_MODEL:STRING={model.name}" not in cache.read_text():
        configure_model_build(model, build)
    return build_model_firmware(model, build)


# --- running ----------------------------------------------------------------------------------
def firmware_info(model: MechanicalModel, exe: Path) -> Any:
    """The INFO a fresh firmware answers HELLO with (already checked against ``model``)."""
    with start_model_firmware(model, exe) as target:
        return target.info


def assert_info_describes(model: MechanicalModel, info: Any, dims: tuple, params: list[str], horizon: int) -> None:
    """INFO names ``model`` and its hash, has its ``dims`` (nq, nx, nu, ny, nr) and its parameter
    names in order (both also written out by the caller, so a changed model shows here), this
    protocol version and room for a window of ``horizon`` steps."""
    assert info.model_name == model.name and info.model_hash == int(model.fingerprint(), 16), info
    assert (info.nq, info.nx, info.nu, info.ny, info.nr) == dims
    assert info.param_names.split(",") == list(model.params) == params
    assert info.protocol_version == proto.VERSION and info.horizon_capacity >= horizon, info


def run_loops(model: MechanicalModel, exe: Path, settings: dict) -> dict:
    """One closed-loop run per key of ``settings``, each against a fresh firmware process so
    that no run inherits another's state."""
    out = {}
    for key, s in settings.items():
        with start_model_firmware(model, exe) as target:
            out[key] = run_model_loop(model, target.link, s, info=target.info)
    return out


# --- checks of one run ------------------------------------------------------------------------
def assert_run_length(model: MechanicalModel, r: ModelLoopResult, duration_s: float, rate_hz: float) -> None:
    """One command per tick of the whole duration, one sample more (the end)."""
    steps = int(round(duration_s * rate_hz))
    assert r.velocity.shape == (steps, model.nu) and len(r.t) == steps + 1, (r.velocity.shape, len(r.t))


def assert_commands_within_limits(model: MechanicalModel, r: ModelLoopResult) -> None:
    """Commands finite; for every input the commanded velocity (a force input: its rate) and the
    target within both the model's limits and the ones CONFIGURE carried (the ones the firmware
    enforces; laid out min0, max0, min1, max1, ..., speed0, speed1, ...), and for a kinematic
    input the plant's coordinate too."""
    assert np.all(np.isfinite(r.velocity)) and np.all(np.isfinite(r.target)), "non-finite command"
    cl = np.asarray(r.configure.limits)
    nu = model.nu
    for i, name in enumerate(model.inputs):
        lim = model.limit(name)
        q = r.q_true[:, model.configs.index(name)] if name in model.kinematic else None
        for a, b, v in ((lim.min, lim.max, lim.speed), (cl[2 * i], cl[2 * i + 1], cl[2 * nu + i])):
            assert np.all(np.abs(r.velocity[:, i]) <= v + COMMAND_EPS), (name, np.max(np.abs(r.velocity[:, i])), v)
            assert np.all((r.target[:, i] >= a - COMMAND_EPS) & (r.target[:, i] <= b + COMMAND_EPS)), \
                (name, r.target[:, i].min(), r.target[:, i].max(), a, b)
            if q is not None:
                assert np.all((q >= a - PLANT_EPS) & (q <= b + PLANT_EPS)), (name, q.min(), q.max(), a, b)


def assert_ran_clean(r: ModelLoopResult) -> None:
    """In RUN throughout; from the first estimate on (tick 0 has none yet) no safe, fault or
    watchdog flag; every measurement fused; no error counter moved; stopped by STOP."""
    assert np.all(r.mode == proto.Mode.RUN), np.unique(r.mode)
    bad = proto.CMD_SAFE | proto.CMD_FAULT | proto.CMD_WATCHDOG
    assert not np.any(r.flags[1:] & bad), np.flatnonzero(r.flags & bad)
    assert np.all(r.measurement_status == proto.MeasurementStatus.FUSED), np.unique(r.measurement_status)
    f = dataclasses.asdict(r.faults)
    assert {n: f[n] for n in ERROR_COUNTERS if f[n]} == {}, {n: f[n] for n in ERROR_COUNTERS if f[n]}
    assert f["stop_reason"] == proto.StopReason.STOP, f["stop_reason"]


def assert_safe_run(model: MechanicalModel, r: ModelLoopResult, duration_s: float, rate_hz: float) -> None:
    """The checks every closed-loop run must pass, whatever the model and controller."""
    assert_run_length(model, r, duration_s, rate_hz)
    assert_commands_within_limits(model, r)
    assert_ran_clean(r)


def assert_rhc_converged(r: ModelLoopResult) -> None:
    """An RHC run's solves: STARTED ok, nearly every window converged, none failed or fell back,
    few Newton iterations, no deadline missed. The bounds are loose against what the models
    measure (median 2, max 3 iterations; see each test module's docstring)."""
    s = summary(r)
    n = len(r.solver_status)
    assert r.started.status == 0, r.started
    assert s["solver_status"]["converged"] >= 0.95 * n, s["solver_status"]
    assert s["solver_status"]["failed"] == 0 and s["solver_status"]["fallback"] == 0, s["solver_status"]
    assert s["iterations_median"] <= 4 and s["iterations_max"] <= 10, s
    assert not np.any(r.deadline_missed), np.flatnonzero(r.deadline_missed)
