"""Constraints on the VI state: bounds on its components and path constraints of the whole state.

A model's ``state_bounds`` (configurations, momenta ``p_<dynamic>``, velocities ``v_<kinematic>``)
and ``PathConstraints(..., state=True)`` become path constraints ``c(x, u) <= 0`` with their exact
derivatives, which RHC keeps by the relaxed barriers when CONFIGURE asks for input bounds. In
closed loop (tests/models/crane_speed_bound.py): the crane's payload at most 0.6 m/s on a
reference that asks for 0.94 m/s without the bound; no clamp action, and the plant's payload
never faster than the bound at a tick.
"""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from virhc.codegen.api import DiscreteModel
from virhc.codegen.model import PathConstraints
from virhc.models import CRANE, get_model

ROOT = Path(__file__).resolve().parent.parent
SPEED_MODEL = ROOT / "tests" / "models" / "crane_speed_bound.py"


def test_state_bounds_are_path_constraints_with_their_names_and_values():
    m = dataclasses.replace(CRANE, name="crane_b", state_bounds={"p_xm": (-0.1, 0.2), "v_r": (-math.inf, 1.5, 0.3)})
    assert m.path_names == ["p_xm_max", "p_xm_min", "v_r_max"] and m.npc == 3
    np.testing.assert_allclose(m.path_scales, [0.03, 0.03, 0.3])
    d = DiscreteModel(m, 0.1)
    x = np.zeros(m.nx)
    x[m.state_names.index("p_xm")], x[m.state_names.index("v_r")] = 0.25, 1.0
    np.testing.assert_allclose(d.path_constraint(x, np.zeros(m.nu)), [0.25 - 0.2, -0.1 - 0.25, 1.0 - 1.5])
    # Only a bounded model's hash moves: the crane's is what it was.
    assert dataclasses.replace(CRANE, state_bounds={}).fingerprint() == CRANE.fingerprint()
    assert m.fingerprint() != dataclasses.replace(m, state_bounds={"p_xm": (-0.1, 0.25)}).fingerprint()


@pytest.mark.parametrize("bounds,message", [
    ({"p_q": (-1.0, 1.0)}, "not a state component"),
    ({"p_xm": (1.0, -1.0)}, "needs lo < hi"),
    ({"p_xm": (-math.inf, math.inf)}, "one of them finite"),
    ({"p_xm": (-1.0, 1.0, 0.0)}, "scale must be finite and > 0"),
])
def test_bad_state_bounds_are_refused_by_name(bounds, message):
    with pytest.raises(ValueError, match=message):
        dataclasses.replace(CRANE, name="crane_b", state_bounds=bounds)


def test_a_path_constraint_of_the_state_sees_the_momenta():
    model = get_model(str(SPEED_MODEL))
    d = DiscreteModel(model, 0.1)
    x = np.zeros(model.nx)
    x[model.state_names.index("p_xm")] = 0.1
    m, c = CRANE.params["m"], CRANE.params["c"]
    speed = 0.1 / (m - 0.5 * c * 0.1)
    np.testing.assert_allclose(d.path_constraint(x, np.zeros(model.nu)), [speed - 0.54, -0.54 - speed], rtol=1e-12)
    with pytest.raises(ValueError, match="has 1 entries but 2 names"):
        dataclasses.replace(CRANE, name="crane_b", path_constraints=PathConstraints(
            lambda x, u, p: x[4], names=("a", "b"), scales=(1.0, 1.0), state=True))


def _closed_loop(model: str) -> tuple[np.ndarray, object]:
    from virhc.host.model_loop import run_model_loop
    from virhc.host.model_run import open_model_target
    from virhc.host.run_config import request_from_config

    request = request_from_config({"model": model, "controller": "rhc", "rate_hz": 10.0, "duration_s": 8.0,
                                   "input_bounds": True, "reference": {"tper": 4.0}}, where="test")
    spec_model = get_model(request.spec)
    target = open_model_target(spec_model, request.spec, "host")
    try:
        result = run_model_loop(spec_model, target.link, request.settings, info=target.info)
    finally:
        target.close()
    speed = result.x_true[:, spec_model.state_names.index("p_xm")] / CRANE.params["m"]  # the plant's m v
    return speed[np.isfinite(speed)], result


def test_the_payload_speed_bound_holds_in_closed_loop():
    free, _ = _closed_loop("crane")
    assert np.abs(free).max() > 0.8  # what the reference asks without the bound
    bounded, result = _closed_loop(str(SPEED_MODEL))
    assert np.abs(bounded).max() <= 0.6 + 1e-3, np.abs(bounded).max()
    ok = result.measurement_status >= 0
    assert np.all(result.flags[ok] == 0), "the final clamp acted"
    assert np.all(result.solver_status[1:] == 1)  # every window converged
