"""The output cost from the host: run-file keys, defaults, the firmware's refusals, the crane closed loop.

CONFIGURE ``y_weight`` / ``y_weight_terminal`` (W, W_N of 1/2 |y(x, u) - y_ref|_W^2) are run-file
keys and ``virhc.simulate`` keywords like every CONFIGURE field; a model's tuning may give them,
and a model that weighs neither its state nor its output gets W from ``output_range``
(virhc.codegen.protocol.output_weight_rule). The crane with its payload weighed through the
output cost instead of the state cost (examples/crane_output_cost.toml) is the same problem, so
it tracks as the default cost does.
"""
from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys

import pytest

from conftest import ROOT
from firmware_fixtures import host_target
from virhc.codegen.protocol import model_defaults, output_weight_rule
from virhc.host import protocol as proto
from virhc.host import run_config
from virhc.models import CRANE, PENDCART


@pytest.mark.parametrize("text, message", [
    ('y_weight = [1.0, -2.0]', "y_weight[1] = -2.0: out of its range [0, 1e6]"),
    ('y_weight = [1.0]', "y_weight = [1.0]: expected 2 values, got 1"),
    ('y_weight_terminal = [1.0, "a"]', "y_weight_terminal[1] = 'a': expected a number"),
    ('y_weight_terminal = [1.0, 2e6]', "y_weight_terminal[1] = 2000000.0: out of its range [0, 1e6]"),
])
def test_bad_output_weights_in_a_run_file_are_refused_naming_them(text, message):
    config = {"model": "crane", **run_config._toml_loads(text)}
    with pytest.raises(run_config.ConfigError) as err:
        run_config.request_from_config(config, "run.toml")
    assert message in str(err.value), str(err.value)


def test_output_weights_of_a_run_file_reach_configure():
    config = {"model": "crane", "y_weight": [100.0, 50.0], "y_weight_terminal": [10.0, 5.0]}
    request = run_config.request_from_config(config, "run.toml")
    assert request.settings.configure["y_weight"] == (100.0, 50.0)
    assert request.settings.configure["y_weight_terminal"] == (10.0, 5.0)


def test_default_output_weights_follow_the_tuning_or_the_rule():
    # The shipped models weigh their state: no output cost by default (their figures stand).
    assert model_defaults(CRANE)["y_weight"] == model_defaults(CRANE)["y_weight_terminal"] == (0.0, 0.0)
    assert model_defaults(PENDCART)["y_weight"] == (0.0,)
    # Neither q_diag nor y_weight: W = 1 / (0.01 width)^2 over output_range (xm 1.9 m, ym 1.1 m wide).
    bare = dataclasses.replace(CRANE, tuning={})
    w = model_defaults(bare)["y_weight"]
    assert w == output_weight_rule(bare) == pytest.approx((1 / 0.019**2, 1 / 0.011**2), rel=1e-14)
    assert model_defaults(bare)["y_weight_terminal"] == w
    # Without output_range: the rest output +- 1, 2 wide.
    assert model_defaults(dataclasses.replace(PENDCART, tuning={}))["y_weight"] == pytest.approx((2500.0,))
    # Only output weights: they are W and W_N, and Q stays neutral.
    only = dataclasses.replace(CRANE, tuning={"y_weight": (300.0, 200.0)})
    assert model_defaults(only)["y_weight"] == model_defaults(only)["y_weight_terminal"] == (300.0, 200.0)
    assert model_defaults(only)["q_diag"] == (1.0,) * 8


@pytest.fixture(scope="module")
def fw(built):
    target = host_target(built)
    yield target
    target.close()


@pytest.mark.parametrize("field, value", [("y_weight", -1.0), ("y_weight", math.nan), ("y_weight", math.inf),
                                          ("y_weight_terminal", -1e-9), ("y_weight_terminal", math.nan)])
def test_the_firmware_refuses_bad_output_weights_naming_the_field(fw, field, value):
    msg = proto.Configure(**{field: (1.0, value)})
    link = fw.link
    got = link.wait([proto.Ack], link.send(msg), 5.0)
    assert isinstance(got, proto.Error) and got.code == proto.ErrorCode.BAD_VALUE
    assert got.field == int(proto.ConfigureField[field.upper()]) and field in got.message, got


def _run(config: str, out) -> dict:
    proc = subprocess.run([sys.executable, "-m", "virhc", "run", "--config", config, "--no-progress", "--out",
                           str(out)], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads((out / "summary.json").read_text())


@pytest.mark.parametrize("controller", ["rhc", "lqr", "full-fb"])
def test_the_crane_with_an_output_cost_tracks_as_with_the_default_cost(built, tmp_path, controller):
    """The example weighs the payload by W = diag(100, 100) on y = (xm, ym) instead of Q's 100s: the
    same cost, through the output cost's code in the host firmware (RHC's optimizer, the LQR's DARE
    weights, the full-horizon plan and its TV-LQR feedback), so the same closed loop."""
    example = (ROOT / "examples" / "crane_output_cost.toml").read_text().replace('controller = "rhc"',
                                                                                   f'controller = "{controller}"')
    (tmp_path / "output.toml").write_text(example)
    default = tmp_path / "default.toml"
    default.write_text(f'model = "crane"\ncontroller = "{controller}"\nrate_hz = 10.0\nhorizon = 15\n'
                       'duration_s = 10.0\n')
    a = _run(str(default), tmp_path / "default")
    b = _run(str(tmp_path / "output.toml"), tmp_path / "output")
    assert b["config"]["controller"] == controller
    assert b["config"]["y_weight"] == [100.0, 100.0] and b["config"]["q_diag"][:2] == [0.0, 0.0]
    assert a["config"]["y_weight"] == [0.0, 0.0]
    if controller == "rhc":
        assert b["solver_status"]["converged"] == a["solver_status"]["converged"] == 100
    assert abs(b["rms_error"] - a["rms_error"]) <= 0.05 * a["rms_error"]
    # The same cost: equal figures to rounding (the normed cost counts the output terms).
    assert b["rms_error"] == pytest.approx(a["rms_error"], rel=1e-6)
    assert b["normed_cost"] == pytest.approx(a["normed_cost"], rel=1e-6)


def test_simulate_takes_the_output_weights_and_refuses_bad_ones(built):
    import virhc

    weights = dict(y_weight=[100.0, 100.0], y_weight_terminal=[100.0, 100.0],
                   q_diag=[0.0, 0.0, 0.1, 0.1, 0.01, 0.01, 0.1, 0.1], p_diag=[0.0, 0.0, 0.1, 0.1, 0.01, 0.01, 0.1, 0.1])
    out = virhc.simulate(model="crane", controller="rhc", target="inproc", duration_s=3.0, **weights)
    default = virhc.simulate(model="crane", controller="rhc", target="inproc", duration_s=3.0)
    assert out.summary["config"]["y_weight"] == [100.0, 100.0]
    assert out.rms_error == pytest.approx(default.rms_error, rel=1e-6)
    with pytest.raises(run_config.ConfigError, match=r"simulate\(\): y_weight = \[1.0\]: expected 2 values"):
        virhc.simulate(model="crane", y_weight=[1.0])
