"""A force-input model through the real firmware: the cart-pole (virhc/models/cartpole.py).

Its input is a force on the cart (``force_inputs``), not a prescribed configuration, and its
upright is unstable: the firmware must catch the pole from a tilt, hold it up and move its tip
after a target (``x_tip = 0.25 sin(2 pi t / 8)`` m), at the model's own rate and horizon
(30 Hz, N = 30: its tuning), with the force within +-20 N and its rate within 400 N/s.

Measured (nominal generic plant, seed 0, 16 s; RMS of the tip's error; the plant starts at
rest with the pole tilted by ``theta0``):

    controller  theta0    RMS      RMS from 2 s   max |theta| from 2 s   max |F|
    lqr         0.1 rad   1.72 cm  1.70 cm        0.017 rad              13.3 N
    lqr         0.2 rad   2.42 cm  1.70 cm        0.017 rad              13.7 N
    rhc         0.1 rad   0.83 cm  0.47 cm        0.015 rad              14.3 N
    rhc         0.2 rad   2.40 cm  0.47 cm        0.015 rad              20.0 N

Every RHC window converged (median 2 Newton iterations, at most 8 while catching the pole;
compute median ~25 us). The COMMAND flag "clamped" is set while the rate limit shapes the
first pushes, never safe or fault. Open loop (ik: the reference force, 0) nothing holds the
pole: from a tilt it falls and the firmware stops the run on implausible angles.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from virhc.codegen.api import DiscreteModel
from virhc.models import CARTPOLE
from virhc.host import protocol as proto
from virhc.host.link import LinkError
from virhc.host.model_loop import ModelLoopSettings, model_codec, nominal_plant, run_model_loop, start_model_firmware
from virhc.host.model_plant import ModelPlant
from model_firmware_support import (assert_info_describes, assert_rhc_converged, assert_safe_run, firmware_info,
                                    run_loops, shipped_model_firmware)

DURATION_S = 16.0
RATE_HZ, HORIZON = 30.0, 30  # the model's tuning
# (controller, initial tilt [rad]) -> RMS bound on the tip's error from t = 2 s [m] (measured above, ~40 % margin).
RUNS = {("lqr", 0.1): 0.024, ("lqr", 0.2): 0.024, ("rhc", 0.1): 0.0070, ("rhc", 0.2): 0.0070}


@pytest.fixture(scope="module")
def cartpole_fw() -> Path:
    return shipped_model_firmware(CARTPOLE)


@pytest.fixture(scope="module")
def runs(cartpole_fw):
    return run_loops(CARTPOLE, cartpole_fw, {
        key: ModelLoopSettings(controller=key[0], rate_hz=RATE_HZ, horizon=HORIZON, duration_s=DURATION_S,
                               start_offset={"theta": key[1]})
        for key in RUNS})


def test_info_and_defaults_describe_a_force_input(cartpole_fw):
    assert CARTPOLE.inputs == ["F"] and CARTPOLE.nk == 0 and CARTPOLE.nf == 1
    assert_info_describes(CARTPOLE, firmware_info(CARTPOLE, cartpole_fw), dims=(2, 4, 1, 1, 2),
                          params=["mc", "mp", "l", "g", "b", "c"], horizon=HORIZON)
    cfg = model_codec(CARTPOLE).classes["Configure"]()
    # limits: the force's range, then its rate limit; the model's rate and horizon.
    assert cfg.limits == (-20.0, 20.0, 400.0) and (cfg.rate_hz, cfg.horizon) == (RATE_HZ, HORIZON)


@pytest.mark.parametrize("key", list(RUNS), ids=[f"{c}-tilt{t:g}" for c, t in RUNS])
def test_balances_upright_and_follows_the_target(runs, key):
    r = runs[key]
    assert_safe_run(CARTPOLE, r, DURATION_S, RATE_HZ)  # force and rate within limits, no safe/fault flag
    late = r.t >= 2.0
    assert r.rms_error(2.0) < RUNS[key], (key, r.rms_error(2.0))
    assert np.abs(r.q_true[late, 1]).max() < 0.03, "the pole must stay upright"
    # The tilt is caught: the push goes the way the pole leans (tip right -> cart right) as soon
    # as the controller has seen it (RHC's tick-0 input was optimized at START, from rest).
    assert r.target[0 if key[0] == "lqr" else 1, 0] > 0.0
    if key[0] == "rhc":
        assert_rhc_converged(r)


def test_rhc_tracks_better_than_lqr(runs):
    assert runs[("rhc", 0.1)].rms_error(2.0) < 0.5 * runs[("lqr", 0.1)].rms_error(2.0)


def test_open_loop_lets_the_pole_fall_and_the_firmware_stops(cartpole_fw):
    # ik sends the reference force (0): nothing holds a tilted pole. Once it is beyond the
    # model's plausible angles (+-90 degrees) no measurement is usable and the run stops.
    with start_model_firmware(CARTPOLE, cartpole_fw) as target:
        s = ModelLoopSettings(controller="ik", rate_hz=RATE_HZ, horizon=HORIZON, duration_s=8.0,
                              start_offset={"theta": 0.1})
        with pytest.raises(LinkError, match="stopped the loop after tick .*stop_reason no_measurement"):
            run_model_loop(CARTPOLE, target.link, s, info=target.info)
        faults = target.link.request(target.link.codec.classes["GetFaults"](), [target.link.codec.classes["Faults"]])
    assert faults.stop_reason == proto.StopReason.NO_MEASUREMENT and faults.rejected_measurements > 0


def test_the_vi_is_second_order_in_a_force_input():
    """What a force input adds is split evenly between the step's ends (virhc/codegen/vi.py), so the
    VI under a varying push converges to the continuous plant at second order (measured error
    ratios 4.12 and 4.06 for dt 0.02 -> 0.01 -> 0.005, passive damping off: trep's convention for
    it, f^+ = 0, is first order; with trep's convention for the input too the VI was 2 % off the
    plant at dt = 0.01)."""
    undamped = {"b": 0.0, "c": 0.0}
    errors = []
    for dt in (0.02, 0.01, 0.005):
        plant = ModelPlant(CARTPOLE, nominal_plant(CARTPOLE), [0.0, 0.0], params=undamped)
        vi = DiscreteModel(CARTPOLE, dt, **undamped)
        x, worst = vi.rest_state([0.0, 0.0]), 0.0
        for k in range(int(round(0.4 / dt))):
            push = [3.0 * np.cos(7.0 * k * dt)]  # N, held over the step as the firmware's command is
            plant.advance([], dt, push)
            x = vi.step(x, push)
            worst = max(worst, float(np.abs(plant.configs() - x[:2]).max()))
        errors.append(worst)
    ratios = [a / b for a, b in zip(errors, errors[1:])]
    assert all(3.6 < r < 4.5 for r in ratios), (errors, ratios)
