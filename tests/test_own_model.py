"""Adding a model touches one file: tests/models/double_pendulum_cart.py, end to end.

The model file lives outside the package and is registered nowhere. From it alone this
module generates the C (``python -m virhc codegen --model FILE --out TMP/generated``), builds its
firmware against that directory (``cmake -DVIRHC_GENERATED_DIR=TMP/generated
-DVIRHC_MODEL=double_pendcart``, target ``double_pendcart_fw``) and closes the loop through
the real binary with the generic plant (virhc/host/model_plant.py) and loop (virhc/host/model_loop.py).
Nothing in the repository is written: generated_c/ and the protocol files stay as they were.

The model is named ``double_pendcart``, not after its file: INFO carries the model name in 16
characters (virhc/codegen/protocol/catalog.py), and a longer name (``double_pendulum_cart`` is 20)
builds, but the firmware reports it cut to ``double_pendulum_``, which the host then refuses
as another model.

The task is the model's built-in target, x_tip = 0.2 sin(2 pi t / 6) for 8 s at 10 Hz (RHC
horizon 15 = 1.5 s), with the model's CONFIGURE defaults (its ``tuning``: cart position
heavy, angles less, momenta and cart velocity light). The target's 6 s period is slow against
the pendulum's linearized modes (periods 1.44 s and 0.60 s, measured from the VI's
linearization about hanging down), so the links swing by ~0.1 rad only and every controller
follows it; no target had to be made slower or smaller than the model's defaults.

Measured (8 s, 81 samples; RMS / max of the tip's x error):

    controller   nominal (ideal servos, no noise)   realistic (servo tau 50 ms, sensor noise; seeds 0-2)
    ik           3.99 cm / 7.06 cm                   4.43-4.54 cm / 7.9 cm
    lqr          2.31 cm / 5.69 cm                   2.66-2.68 cm / 6.4 cm
    rhc          1.55 cm / 5.03 cm                   1.79-1.80 cm / 5.7 cm

RHC: every window converged, median 2 / max 2 Newton iterations, compute median ~43 us (max
~90 us). No COMMAND flag was ever set, every measurement was fused, no fault counter moved.
Generate + configure + build took 13-14 s on 2 idle cores (0.4 s generation, 0.5 s
configure, ~13 s for the 22 build steps of the firmware) and up to 27 s on a loaded machine.
"""
from __future__ import annotations

import dataclasses
import hashlib
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from virhc.models import load_model_file
from virhc.codegen.protocol import model_defaults
from virhc.host.model_loop import ModelLoopSettings, nominal_plant, summary
from virhc.host.model_plant import ModelPlantConfig
from model_firmware_support import (assert_info_describes, assert_rhc_converged, assert_safe_run, build_model_firmware,
                                    configure_model_build, firmware_info, run_loops, run_or_fail)

ROOT = Path(__file__).resolve().parent.parent
MODEL_FILE = ROOT / "tests" / "models" / "double_pendulum_cart.py"
# Registers the model by name too, which DiscreteModel (inside run_model_loop) needs.
MODEL = load_model_file(MODEL_FILE)
DURATION_S, RATE_HZ, HORIZON = 8.0, 10.0, 15
# Measured 13-27 s (see the docstring) against a 30 s target for a user's first build. Asserted generously so a
# loaded machine does not fail it, while a build that compiles far more than it needs does.
BUILD_BOUND_S = 120.0

# A realistic plant: first-order servo (50 ms) with the model's speed and acceleration
# limits, and the sensors' noise from the model's ``measured``.
REALISTIC = ModelPlantConfig(servo_tau=0.05, accel_max=MODEL.limit("xc").accel, speed_max=MODEL.limit("xc").speed,
                             noise_std=tuple(MODEL.measured_std[n] for n in MODEL.configs), latency_s=0.0,
                             dropout_prob=0.0, description="servo lag and sensor noise")

# (controller, plant) -> RMS bound on the x_tip error [m]: measured (docstring), ~25 % margin.
RUNS = {
    ("ik", "nominal"): 0.050,  # 3.99 cm
    ("lqr", "nominal"): 0.029,  # 2.31 cm
    ("rhc", "nominal"): 0.020,  # 1.55 cm
    ("ik", "realistic"): 0.057,  # 4.43 cm (seed 0)
    ("lqr", "realistic"): 0.034,  # 2.66 cm
    ("rhc", "realistic"): 0.023,  # 1.79 cm
}


def _tree_state() -> tuple[str, dict[str, str]]:
    """``git status --porcelain generated_c runtime`` and the content hash of every file that
    ``python -m virhc codegen`` could write in the tree (generated_c/ and the protocol files)."""
    proc = subprocess.run(["git", "status", "--porcelain", "generated_c", "runtime"], cwd=ROOT,
                          capture_output=True, text=True)
    if proc.returncode != 0:
        pytest.fail(f"git status failed: {proc.stderr}")
    from virhc.codegen.protocol.generate import protocol_files
    paths = sorted((ROOT / "generated_c").glob("*")) + sorted(protocol_files())
    return proc.stdout, {str(p): hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else "" for p in paths}


@dataclasses.dataclass
class Built:
    exe: Path
    generated: Path
    times: dict[str, float]
    check: subprocess.CompletedProcess
    tree_before: tuple
    tree_after: tuple


@pytest.fixture(scope="module")
def built_model(tmp_path_factory) -> Built:
    """Generate the model's C into a temporary directory, check it, configure and build its
    firmware against it (timed); the tree's state before and after."""
    if shutil.which("cmake") is None:
        pytest.fail("cmake not found on PATH: it is needed to build the model's firmware")
    tmp = tmp_path_factory.mktemp("double_pendcart")
    generated, build = tmp / "generated", tmp / "build"
    before = _tree_state()
    times = {}
    t0 = time.perf_counter()
    run_or_fail([sys.executable, "-m", "virhc", "codegen", "--model", str(MODEL_FILE), "--out", str(generated)], "generation")
    times["generate"] = time.perf_counter() - t0
    # --check right after generation (not timed): the directory is what the generator writes.
    check = subprocess.run([sys.executable, "-m", "virhc", "codegen", "--check", "--model", str(MODEL_FILE),
                            "--out", str(generated)], cwd=ROOT, capture_output=True, text=True)
    t1 = time.perf_counter()
    configure_model_build(MODEL, build, generated)
    t2 = time.perf_counter()
    exe = build_model_firmware(MODEL, build)
    t3 = time.perf_counter()
    times.update(configure=t2 - t1, build=t3 - t2)
    times["total"] = times["generate"] + times["configure"] + times["build"]
    print(f"\n{MODEL.name}: generate {times['generate']:.1f} s + configure {times['configure']:.1f} s "
          f"+ build {times['build']:.1f} s = {times['total']:.1f} s")
    return Built(exe, generated, times, check, before, _tree_state())


def _settings(controller: str, plant: str) -> ModelLoopSettings:
    return ModelLoopSettings(controller=controller, rate_hz=RATE_HZ, horizon=HORIZON, duration_s=DURATION_S,
                             plant=nominal_plant(MODEL) if plant == "nominal" else REALISTIC, seed=0)


@pytest.fixture(scope="module")
def runs(built_model):
    return run_loops(MODEL, built_model.exe, {key: _settings(*key) for key in RUNS})


def test_generated_from_the_model_file_alone(built_model):
    names = sorted(p.name for p in built_model.generated.iterdir())
    assert names == [f"{MODEL.name}_dims.h", f"{MODEL.name}_vi.c", f"{MODEL.name}_vi.h"]
    dims = (built_model.generated / f"{MODEL.name}_dims.h").read_text()
    assert f"0x{MODEL.fingerprint()}" in dims.lower()
    assert built_model.exe.is_file()


def test_check_passes_right_after_generation(built_model):
    c = built_model.check
    assert c.returncode == 0, c.stdout + c.stderr
    assert "up to date (3 files)" in c.stdout and "protocol files up to date (0)" in c.stdout


def test_the_tree_is_untouched(built_model):
    # Neither the generation into another directory nor the out-of-tree build writes into
    # generated_c/, runtime/ or the protocol files. (Someone editing the tree while this
    # module builds would show up here too.)
    status_before, files_before = built_model.tree_before
    status_after, files_after = built_model.tree_after
    assert status_after == status_before
    assert files_after == files_before


def test_generate_and_build_time(built_model):
    t = built_model.times
    print(f"generate + configure + build: {t['total']:.1f} s ({', '.join(f'{k} {v:.1f} s' for k, v in t.items())})")
    assert t["total"] < BUILD_BOUND_S, t


def test_info_reports_the_model(built_model):
    assert MODEL.name == "double_pendcart" and len(MODEL.reference_params) == 2
    assert_info_describes(MODEL, firmware_info(MODEL, built_model.exe), dims=(3, 6, 1, 1, 2),
                          params=["m1", "m2", "l1", "l2", "g", "c"], horizon=HORIZON)


def test_configure_carries_the_model_defaults(runs):
    cfg = runs[("ik", "nominal")].configure
    lim = MODEL.limit("xc")
    assert cfg.limits == model_defaults(MODEL)["limits"] == (lim.min, lim.max, lim.speed) == (-1.0, 1.0, 2.0)
    assert cfg.params == tuple(MODEL.params.values()) and cfg.reference == (0.2, 6.0)
    for key in ("q_diag", "p_diag", "r_diag"):
        assert tuple(getattr(cfg, key)) == MODEL.tuning[key]
    assert tuple(cfg.meas_std) == tuple(MODEL.measured_std[n] for n in MODEL.configs)


@pytest.mark.parametrize("key", list(RUNS), ids=lambda k: f"{k[0]}-{k[1]}")
def test_closed_loop_tracks_within_limits_without_faults(runs, key):
    r = runs[key]
    assert np.allclose(r.y_ref[:, 0], 0.2 * np.sin(2 * np.pi * r.t / 6.0), atol=1e-12)
    # Length; commands finite and within the model's limits and CONFIGURE's (the same values);
    # in RUN, no safe, fault or watchdog flag from the first estimate on; all fused; no fault
    # counter moved.
    assert_safe_run(MODEL, r, DURATION_S, RATE_HZ)
    # The links swing (measured ~0.1 rad), but stay near hanging down.
    assert np.all(np.abs(r.q_true[:, :2]) < 0.5)
    assert r.rms_error() < RUNS[key], summary(r)


def test_rhc_beats_lqr_beats_ik(runs):
    for plant in ("nominal", "realistic"):
        ik, lqr, rhc = (runs[(c, plant)].rms_error() for c in ("ik", "lqr", "rhc"))
        # measured nominal 3.99 / 2.31 / 1.55 cm, realistic 4.43 / 2.66 / 1.79 cm
        assert rhc < lqr < ik and rhc < 0.5 * ik, (plant, ik, lqr, rhc)


@pytest.mark.parametrize("plant", ["nominal", "realistic"])
def test_rhc_solves_converge(runs, plant):
    # measured: every window converged, median 2 / max 2 iterations, compute ~43 us median
    assert_rhc_converged(runs[("rhc", plant)])
