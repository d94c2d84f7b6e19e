"""The 3-D crane through the real firmware: crane3d_fw <-> link <-> ModelPlant (virhc/host/model_loop.py).

The gantry crane in 3-D (virhc/models/crane3d.py: payload xm, ym, zm; hook xr, zr and rope
length r; nx = 12, nu = 3, ny = 3) is built as its own firmware (``cmake -DVIRHC_MODEL=crane3d``,
into build-crane3d/ or $VIRHC_CRANE3D_BUILD_DIR) and closed in lockstep with the generic plant,
nominal (ideal servos, no noise), for one period (12 s) of the built-in figure eight
(x = 0.4 sin(w t), z = 0.25 sin(2 w t), the payload rising by 0.2 m and back, w = 2 pi / 12 s)
with the model's CONFIGURE defaults (its ``tuning``). The plant starts at rest where the
reference starts, so every controller's error includes the start (the reference starts at
0.21 m/s in x and 0.26 m/s in z).

Measured (seed 0, nominal, 12 s; RMS of the payload's 3-D position error over all samples;
the runs are deterministic):

    controller            RMS       max       RMS from t = 2 s
    ik     10 Hz          4.39 cm   11.09 cm  3.27 cm
    lqr    10 Hz          1.87 cm    7.44 cm  1.45 cm
    rhc    10 Hz, N 15    0.61 cm    4.21 cm  0.09 cm
    rhc    30 Hz, N 45    0.44 cm    4.78 cm  0.04 cm

(RHC's largest error is the first tick, 4.2 cm: it swings the hook ahead at once.) Every RHC
window converged (|dcost| < 1e-6), 3 Newton iterations each at 10 Hz (median 2, max 3 at
30 Hz); compute median ~165-195 us (max ~0.37 ms) at N 15, ~300 us (max ~0.6 ms) at N 45;
STARTED took 6 / 15 iterations. Commands stay inside the limits (RHC at 10 Hz peaks at
1.2 / 1.5 / 0.46 m/s of 3 / 3 / 2 m/s; rope 0.80 to 1.05 m). No COMMAND flag was ever set,
every measurement was fused, no error counter moved. The IK target equals the reference map
(hook above the payload) of the next tick's reference to 4e-16.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from virhc.models import CRANE3D
from virhc.codegen.protocol import model_defaults
from virhc.host.model_loop import ModelLoopSettings, model_codec, summary
from model_firmware_support import (assert_info_describes, assert_rhc_converged, assert_safe_run, firmware_info,
                                    run_loops, shipped_model_firmware)

DURATION_S = 12.0  # one period of the figure eight

# (controller, rate, horizon) -> RMS bound on the payload's 3-D error [m]: measured above, ~25 % margin.
RUNS = {
    ("ik", 10.0, 15): 0.055,  # 4.39 cm
    ("lqr", 10.0, 15): 0.024,  # 1.87 cm
    ("rhc", 10.0, 15): 0.0080,  # 0.61 cm
    ("rhc", 30.0, 45): 0.0060,  # 0.44 cm
}


def _ids(key) -> str:
    return f"{key[0]}-{key[1]:g}hz-n{key[2]}"


@pytest.fixture(scope="module")
def crane3d_fw() -> Path:
    """crane3d_fw, built in build-crane3d/ (or $VIRHC_CRANE3D_BUILD_DIR); returns the binary."""
    return shipped_model_firmware(CRANE3D)


@pytest.fixture(scope="module")
def runs(crane3d_fw):
    return run_loops(CRANE3D, crane3d_fw, {
        key: ModelLoopSettings(controller=key[0], rate_hz=key[1], horizon=key[2], duration_s=DURATION_S)
        for key in RUNS})


def _figure_eight(t: np.ndarray) -> np.ndarray:
    """The built-in reference with its defaults, written out (ax 0.4, az 0.25, dy 0.2, T 12, r0 1)."""
    w = 2 * math.pi / 12.0
    return np.c_[0.4 * np.sin(w * t), CRANE3D.params["h0"] - 1.0 + 0.1 * (1 - np.cos(w * t)), 0.25 * np.sin(2 * w * t)]


def test_info_reports_crane3d(crane3d_fw):
    assert CRANE3D.name == "crane3d"
    assert_info_describes(CRANE3D, firmware_info(CRANE3D, crane3d_fw), dims=(6, 12, 3, 3, 5),
                          params=["m", "g", "c", "h0"], horizon=45)


def test_configure_carries_the_model_defaults(runs):
    cfg = runs[("ik", 10.0, 15)].configure
    defaults = model_defaults(CRANE3D)
    lim = [CRANE3D.limit(n) for n in CRANE3D.kinematic]
    assert cfg.limits == defaults["limits"] == (tuple(v for l in lim for v in (l.min, l.max))
                                                + tuple(l.speed for l in lim))
    assert cfg.params == tuple(CRANE3D.params.values()) and cfg.reference == (0.4, 0.25, 0.2, 12.0, 1.0)
    assert cfg.q_diag == CRANE3D.tuning["q_diag"] and cfg.r_diag == CRANE3D.tuning["r_diag"]
    assert type(cfg).LAYOUT == model_codec(CRANE3D).classes["Configure"].LAYOUT and len(cfg.q_diag) == 12


@pytest.mark.parametrize("key", list(RUNS), ids=_ids)
def test_closed_loop_tracks_within_limits_without_faults(runs, key):
    r = runs[key]
    # The host's reference is the model's figure eight.
    assert np.allclose(r.y_ref, _figure_eight(r.t), atol=1e-12)
    # The plant keeps the payload on its rope: |payload - hook| = r.
    hook = np.c_[r.q_true[:, 3], np.full(len(r.t), CRANE3D.params["h0"]), r.q_true[:, 4]]
    assert np.max(np.abs(np.linalg.norm(r.q_true[:, :3] - hook, axis=1) - r.q_true[:, 5])) <= 1e-9
    # Length; commands finite and, per axis (xr, zr, r), within the model's limits and
    # CONFIGURE's (the same values here); in RUN, no safe, fault or watchdog flag from the
    # first estimate on; all fused; no error counter moved.
    assert_safe_run(CRANE3D, r, DURATION_S, rate_hz=key[1])
    # Tracking of the payload position (3-D), bounds from the measurements in the docstring.
    assert r.rms_error() < RUNS[key], summary(r)


def test_ik_target_is_the_hook_above_the_next_reference(runs):
    # The firmware's reference map is the closed form xr = xm, zr = zm, r = h0 - ym
    # (measured: equal to 4e-16).
    r = runs[("ik", 10.0, 15)]
    y = r.y_ref[1:]
    assert np.allclose(r.target, np.c_[y[:, 0], y[:, 2], CRANE3D.params["h0"] - y[:, 1]], atol=1e-9)


def test_rhc_beats_lqr_and_ik(runs):
    ik = runs[("ik", 10.0, 15)].rms_error()
    lqr = runs[("lqr", 10.0, 15)].rms_error()
    for key in (("rhc", 10.0, 15), ("rhc", 30.0, 45)):
        rhc = runs[key].rms_error()
        # measured: 0.61 / 0.44 cm vs IK 4.39 cm (ratio 0.14 / 0.10) and LQR 1.87 cm
        assert rhc < 0.3 * ik and rhc < 0.6 * lqr, (key, rhc, ik, lqr)
    # Once the start is past RHC tracks to about a millimetre (measured 0.9 / 0.4 mm; IK 3.3 cm).
    assert runs[("rhc", 10.0, 15)].rms_error(t_from=2.0) < 0.002
    assert runs[("rhc", 30.0, 45)].rms_error(t_from=2.0) < 0.001


@pytest.mark.parametrize("key", [k for k in RUNS if k[0] == "rhc"], ids=_ids)
def test_rhc_solves_converge(runs, key):
    # measured: every window converged, 3 iterations (10 Hz) / median 2, max 3 (30 Hz);
    # STARTED status 0 (ok)
    assert_rhc_converged(runs[key])
