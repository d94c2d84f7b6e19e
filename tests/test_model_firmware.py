"""A second model through the real firmware: pendcart_fw <-> link <-> ModelPlant (virhc/host/model_loop.py).

The pendulum on a cart (virhc/models/pendcart.py) is built as its own firmware
(``cmake -DVIRHC_MODEL=pendcart``, into build-pendcart/ or $VIRHC_PENDCART_BUILD_DIR) and
closed in lockstep with the generic plant, nominal (ideal servos, no noise), for 8 s of the
built-in moving target x_tip = 0.3 sin(2 pi t / 4) with the model's CONFIGURE defaults.

Measured (seed 0, nominal, 8 s; RMS of the bob's x_tip error over all 81 / 241 samples):

    controller            defaults    TUNED weights (below)
    ik     10 Hz          7.30 cm     -
    lqr    10 Hz          5.79 cm     5.09 cm
    rhc    10 Hz, N 15   11.79 cm     3.37 cm
    rhc    30 Hz, N 15   17.53 cm     4.06 cm
    rhc    30 Hz, N 45   11.82 cm     3.38 cm

With the model's defaults RHC is *worse* than IK: pendcart has no ``tuning`` in its model
file, so CONFIGURE carries the neutral weights (q_diag = p_diag = 1 on theta, xc, p_theta
and v_xc, r_diag 0.1). Their weight on the momentum and the cart velocity, whose reference
(zero) is infeasible while the target moves, holds the cart back (it moves +-0.12 m for a
+-0.3 m target). Weights in the crane's spirit (positions heavy, momenta and velocities
light) make RHC clearly the best; that is asserted with :data:`TUNED`. At 30 Hz a window of
15 steps is 0.5 s, a third of the pendulum's period (1.42 s); 45 steps (1.5 s, the 10 Hz
window) track as well as 10 Hz.

Every RHC window converged (|dcost| < 1e-6) in every run, median 2 / max 3 Newton iterations,
compute median ~20 us (max ~0.4 ms) at N 15, ~50 us at N 45. No COMMAND flag was ever set.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from virhc.models import PENDCART
from virhc.codegen.protocol import model_defaults
from virhc.host.model_loop import ModelLoopSettings, ModelMismatch, check_info, model_codec, start_model_firmware, summary
from model_firmware_support import (assert_info_describes, assert_rhc_converged, assert_safe_run, firmware_info,
                                    run_loops, shipped_model_firmware)

DURATION_S = 8.0
# Positions heavy, momenta and velocities light (cf. the crane's tuning in virhc/models/crane.py).
TUNED = {"q_diag": (10.0, 100.0, 0.01, 0.01), "r_diag": (0.1,), "p_diag": (10.0, 100.0, 0.01, 0.01)}

# (controller, rate, horizon, tuned) -> RMS bound on the x_tip error [m]: measured above, ~25 % margin.
RUNS = {
    ("ik", 10.0, 15, False): 0.090,  # 7.30 cm
    ("lqr", 10.0, 15, False): 0.072,  # 5.79 cm
    ("rhc", 10.0, 15, False): 0.145,  # 11.79 cm
    ("rhc", 30.0, 15, False): 0.215,  # 17.53 cm
    ("lqr", 10.0, 15, True): 0.064,  # 5.09 cm
    ("rhc", 10.0, 15, True): 0.043,  # 3.37 cm
    ("rhc", 30.0, 15, True): 0.051,  # 4.06 cm
    ("rhc", 30.0, 45, True): 0.043,  # 3.38 cm
}


@pytest.fixture(scope="module")
def pendcart_fw() -> Path:
    """pendcart_fw, built in build-pendcart/ (or $VIRHC_PENDCART_BUILD_DIR); returns the binary."""
    return shipped_model_firmware(PENDCART)


def _settings(controller: str, rate: float, horizon: int, tuned: bool) -> ModelLoopSettings:
    return ModelLoopSettings(controller=controller, rate_hz=rate, horizon=horizon, duration_s=DURATION_S,
                             configure=TUNED if tuned else {})


@pytest.fixture(scope="module")
def runs(pendcart_fw):
    return run_loops(PENDCART, pendcart_fw, {key: _settings(*key) for key in RUNS})


def test_info_reports_pendcart(pendcart_fw):
    assert PENDCART.name == "pendcart"
    assert_info_describes(PENDCART, firmware_info(PENDCART, pendcart_fw), dims=(2, 4, 1, 1, 2),
                          params=["m", "l", "g", "c"], horizon=45)


def test_a_firmware_of_another_model_is_refused(built):
    # The crane's firmware answers HELLO with an INFO the pendcart codec decodes (INFO has no
    # model-sized field), and the host refuses it by name and hash.
    with pytest.raises(ModelMismatch) as err:
        start_model_firmware(PENDCART, built / "bin" / "crane_fw").close()
    text = str(err.value)
    assert "'crane'" in text and "'pendcart'" in text and PENDCART.fingerprint() in text


def test_a_changed_hash_is_refused(pendcart_fw):
    info = firmware_info(PENDCART, pendcart_fw)
    check_info(info, PENDCART)  # the real one passes
    other = dataclasses.replace(info, model_hash=info.model_hash ^ 1)
    with pytest.raises(ModelMismatch, match=f"hash {other.model_hash:016x}.*hash {PENDCART.fingerprint()}"):
        check_info(other, PENDCART)
    with pytest.raises(ModelMismatch, match="'crane'"):
        check_info(dataclasses.replace(info, model_name="crane"), PENDCART)


def test_configure_carries_the_model_defaults(runs):
    cfg = runs[("ik", 10.0, 15, False)].configure
    defaults = model_defaults(PENDCART)
    lim = PENDCART.limit("xc")
    assert cfg.limits == defaults["limits"] == (lim.min, lim.max, lim.speed)
    assert cfg.params == tuple(PENDCART.params.values()) and cfg.reference == (0.3, 4.0)
    assert type(cfg).LAYOUT == model_codec(PENDCART).classes["Configure"].LAYOUT and len(cfg.q_diag) == 4


@pytest.mark.parametrize("key", list(RUNS), ids=lambda k: f"{k[0]}-{k[1]:g}hz-n{k[2]}" + ("-tuned" if k[3] else ""))
def test_closed_loop_tracks_within_limits_without_faults(runs, key):
    r = runs[key]
    # The host's reference is the model's, x_tip = 0.3 sin(2 pi t / 4).
    assert np.allclose(r.y_ref[:, 0], 0.3 * np.sin(2 * np.pi * r.t / 4.0), atol=1e-12)
    # Length; commands finite and within the model's limits and CONFIGURE's (the same values
    # here); in RUN, no safe, fault or watchdog flag from the first estimate on; all fused.
    assert_safe_run(PENDCART, r, DURATION_S, rate_hz=key[1])
    # Tracking of the bob's x_tip, bounds from the measurements in the docstring.
    assert r.rms_error() < RUNS[key], summary(r)


def test_ik_target_is_the_reference_one_tick_ahead(runs):
    # The firmware evaluates the same generated reference and reference map as the host
    # (measured: equal to 5e-16).
    r = runs[("ik", 10.0, 15, False)]
    assert np.allclose(r.target[:, 0], r.y_ref[1:, 0], atol=1e-9)


def test_rhc_with_tuned_weights_beats_ik_and_lqr(runs):
    ik = runs[("ik", 10.0, 15, False)].rms_error()
    lqr = runs[("lqr", 10.0, 15, True)].rms_error()
    for key in (("rhc", 10.0, 15, True), ("rhc", 30.0, 45, True), ("rhc", 30.0, 15, True)):
        rhc = runs[key].rms_error()
        # measured: 3.37 / 3.38 / 4.06 cm vs IK 7.30 cm (ratio 0.46 / 0.46 / 0.56) and LQR 5.09 cm
        assert rhc < 0.7 * ik and rhc < lqr, (key, rhc, ik, lqr)


@pytest.mark.parametrize("key", [k for k in RUNS if k[0] == "rhc"],
                         ids=lambda k: f"{k[1]:g}hz-n{k[2]}" + ("-tuned" if k[3] else ""))
def test_rhc_solves_converge(runs, key):
    # measured: every window converged, median 2 / max 3 iterations; STARTED status 0 (ok)
    assert_rhc_converged(runs[key])
