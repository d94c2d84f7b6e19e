"""The model's physical parameters over the wire: INFO names them, CONFIGURE params sets the
controller's model (calibration without a rebuild), the host's --param sends them."""
from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from virhc import codegen
from firmware_fixtures import configure_message, host_target
from virhc.host import protocol as proto
from virhc.host.settings import PARAM_NAMES, RunSettings

CRANE = codegen.get_model("crane")
ROOT = __import__("pathlib").Path(__file__).resolve().parent.parent


@pytest.fixture
def fw(built):
    target = host_target(built)
    yield target
    target.close()


def _first_commands(link, params, ticks=4) -> list[tuple[float, ...]]:
    """LQR's commands for the same swinging measurements, with the controller's model at params."""
    link.request(configure_message(controller=int(proto.Controller.LQR), params=params), [proto.Ack])
    link.request(proto.Start(), [proto.Started])
    out = []
    for k in range(ticks):
        # The payload a little off to the side of the robot: the gain (mass-dependent) acts on it.
        seq = link.send(proto.Measurement(tick=k, time=0.1 * k, flags=1, q=(0.05, 0.001, 0.0, 1.0)))
        cmd = link.wait([proto.Command], seq, 3.0)
        assert cmd is not None and all(math.isfinite(v) for v in cmd.velocity)
        out.append(cmd.velocity)
        assert link.wait([proto.Telemetry], seq, 3.0) is not None
    link.request(proto.Stop(), [proto.Ack])
    return out


def test_info_names_the_parameters_in_configure_order(fw):
    assert fw.info.param_names == ",".join(CRANE.params) == ",".join(PARAM_NAMES) == "m,g,c,h0"
    assert proto.Configure().params == tuple(CRANE.params.values())  # the model's defaults


def test_configure_params_change_the_controllers_model(fw):
    link = fw.link
    default = tuple(CRANE.params.values())
    heavy = (4 * CRANE.params["m"],) + default[1:]
    base = _first_commands(link, default)
    again = _first_commands(link, default)
    other = _first_commands(link, heavy)
    assert base == again  # deterministic: the difference below is the parameter's
    assert max(abs(a - b) for ca, cb in zip(base, other) for a, b in zip(ca, cb)) > 1e-6


@pytest.mark.parametrize("index, value", [(0, math.nan), (1, math.inf), (3, 2e6)])
def test_a_parameter_out_of_range_is_refused_naming_params(fw, index, value):
    params = list(CRANE.params.values())
    params[index] = value
    seq = fw.link.send(configure_message(params=tuple(params)))
    reply = fw.link.wait([proto.Ack], seq, 3.0)
    assert isinstance(reply, proto.Error) and reply.code == proto.ErrorCode.BAD_VALUE
    assert reply.field == proto.ConfigureField.PARAMS


def test_host_param_option_reaches_the_firmware(built, tmp_path):
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "virhc", "run", "--controller", "lqr", "--duration", "1",
                           "--param", "m=0.2", "--no-progress", "--out", str(out)],
                          capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["firmware"]["params"] == {**CRANE.params, "m": 0.2}


def test_unknown_parameter_is_refused_by_the_host_naming_the_known_ones():
    with pytest.raises(ValueError, match="unknown model parameter 'mass'; the model has m, g, c, h0"):
        RunSettings(params={"mass": 1.0}).validate()


def test_the_host_reference_follows_the_controllers_rail_height():
    """Metrics compare with what the firmware tracks: its reference moves with its h0."""
    from virhc.host.metrics import reference_configs

    times = [0.0, 2.5, 5.0]
    base = reference_configs(RunSettings(), times)
    raised = reference_configs(RunSettings(params={"h0": CRANE.params["h0"] + 0.05}), times)
    assert abs((raised[:, 1] - base[:, 1]) - 0.05).max() < 1e-12  # the payload path moves up
    assert abs(raised[:, 3] - base[:, 3]).max() < 1e-12  # the same string lengths
