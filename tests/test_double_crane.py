"""A double-pendulum crane in Cartesian and in minimal coordinates, closed through their firmware.

tests/models/double_crane_xy.py (hook and payload positions, two string constraints; nq 6, nx 12)
and tests/models/double_crane_angles.py (the strings' angles, no constraint; nq 4, nx 8) are the
same system; both track the crane's superellipse with the payload. The Cartesian model weighs the
payload position in its state cost (its tuning). In angles the payload is a nonlinear output, which
no diagonal state cost weighs: the angle model's tuning gives no weights, so the output weight rule
(virhc.codegen.protocol.output_weight_rule: W from output_range) weighs it through the output cost.

Measured (host firmware, nominal plant, lockstep, 10 s, RHC N = 15; RMS of the payload error):

    rate    Cartesian (state cost)   angles (output cost by the rule)   angles, state cost only
    10 Hz   1.576 cm                  1.452 cm                           4.122 cm
    30 Hz   1.075 cm                  0.943 cm

("state cost only": q_diag = p_diag = (10, 10, 100, 100, 0.01, 0.01, 0.1, 0.1), no output
weights: the angles, the robot and the string weighed, as a diagonal cost can.) Every window
converged. The models are generated and built into a temporary directory; nothing in the tree is
written.
"""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

from virhc.codegen.protocol import model_defaults, output_weight_rule
from virhc.host.model_loop import ModelLoopSettings, summary
from virhc.models import load_model_file
from model_firmware_support import assert_rhc_converged, build_model_firmware, configure_model_build, run_loops, \
    run_or_fail

ROOT = Path(__file__).resolve().parent.parent
XY = load_model_file(ROOT / "tests" / "models" / "double_crane_xy.py")
ANGLES = load_model_file(ROOT / "tests" / "models" / "double_crane_angles.py")
RATES = (10.0, 30.0)
DURATION_S, HORIZON = 10.0, 15
STATE_ONLY = {"q_diag": (10.0, 10.0, 100.0, 100.0, 0.01, 0.01, 0.1, 0.1),
              "p_diag": (10.0, 10.0, 100.0, 100.0, 0.01, 0.01, 0.1, 0.1),
              "y_weight": (0.0, 0.0), "y_weight_terminal": (0.0, 0.0)}


def _firmware(model, tmp: Path) -> Path:
    generated, build = tmp / "generated", tmp / "build"
    run_or_fail([sys.executable, "-m", "virhc", "codegen", "--model", str(ROOT / "tests" / "models" /
                 ("double_crane_xy.py" if model is XY else "double_crane_angles.py")), "--out", str(generated)],
                "generation")
    configure_model_build(model, build, generated)
    return build_model_firmware(model, build)


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> dict:
    out = {}
    for model in (XY, ANGLES):
        exe = _firmware(model, tmp_path_factory.mktemp(model.name))
        runs = {(rate, "default"): ModelLoopSettings(controller="rhc", rate_hz=rate, horizon=HORIZON,
                                                     duration_s=DURATION_S) for rate in RATES}
        if model is ANGLES:
            runs[(10.0, "state only")] = ModelLoopSettings(controller="rhc", rate_hz=10.0, horizon=HORIZON,
                                                           duration_s=DURATION_S, configure=STATE_ONLY)
        out[model.name] = run_loops(model, exe, runs)
    return out


def test_the_angle_model_weighs_its_output_by_the_rule():
    assert model_defaults(XY)["y_weight"] == (0.0, 0.0)  # it weighs its state
    w = model_defaults(ANGLES)["y_weight"]
    assert w == output_weight_rule(ANGLES) == pytest.approx((1 / (0.01 * 1.9) ** 2, 1 / (0.01 * 0.9) ** 2))
    assert model_defaults(ANGLES)["y_weight_terminal"] == w


@pytest.mark.parametrize("rate", RATES)
def test_the_angle_model_tracks_within_10_percent_of_the_cartesian_one(results, rate):
    xy, th = results[XY.name][(rate, "default")], results[ANGLES.name][(rate, "default")]
    for r in (xy, th):
        assert_rhc_converged(r)
        assert summary(r)["lost_ticks"] == 0
    assert tuple(th.configure.y_weight) == model_defaults(ANGLES)["y_weight"]
    print(f"\n{rate:g} Hz: Cartesian {xy.rms_error() * 100:.3f} cm, angles {th.rms_error() * 100:.3f} cm")
    assert th.rms_error() <= 1.10 * xy.rms_error()


def test_without_the_output_cost_the_angle_model_tracks_far_worse(results):
    free = results[ANGLES.name][(10.0, "state only")]
    rule = results[ANGLES.name][(10.0, "default")]
    print(f"\nangles at 10 Hz: output cost {rule.rms_error() * 100:.3f} cm, state cost only "
          f"{free.rms_error() * 100:.3f} cm")
    assert free.rms_error() > 2.0 * rule.rms_error()
