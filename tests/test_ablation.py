"""``python -m virhc ablation`` (virhc/host/ablation.py, virhc/host/model_metrics.py): the smoke grid.

The crane, the VI and RK4, RHC at 2 and 10 Hz, the nominal plant, 4 s, and one case no
firmware accepts; the RK4 firmware is built into build-crane-rk4/ the first time (about 40 s).
"""
from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from conftest import ROOT
from virhc.host.ablation import ROW_KEYS, ablation

# A window far beyond any firmware's capacity: CONFIGURE is refused, the run fails.
IMPOSSIBLE = {"discretization": "vi", "controller": "rhc", "rate_hz": 5.0, "scenario": "nominal",
              "horizon": 100_000}


@pytest.fixture(scope="module")
def smoke(tmp_path_factory):
    out = tmp_path_factory.mktemp("ablation")
    doc = ablation(out, "crane", "host", discretizations=("vi", "rk4"), controllers=("rhc",), rates=(2.0, 10.0),
                   scenarios=("nominal",), duration_s=4.0, energy_duration_s=60.0, jobs=2, progress=False,
                   extra_cases=[IMPOSSIBLE])
    return out, doc


def _row(doc, **key):
    return next(r for r in doc["rows"] if all(r[k] == v for k, v in key.items()))


def test_every_run_is_a_row_with_every_key_and_finite_values(smoke):
    _, doc = smoke
    good = [r for r in doc["rows"] if r["error"] is None]
    assert len(doc["rows"]) == 5 and len(good) == 4
    for r in good:
        assert set(ROW_KEYS) <= set(r), set(ROW_KEYS) - set(r)
        for k in ROW_KEYS:
            if k not in ("discretization", "controller", "scenario", "failures", "error"):
                assert isinstance(r[k], (int, float)) and math.isfinite(r[k]), (k, r[k])
        # Nominal plant, converging RHC: nothing failed anywhere.
        assert all(v == 0 for v in r["failures"].values()), r["failures"]
        assert 0 < r["rms_error_m"] <= r["max_error_m"] < 0.5 and r["normed_cost"] > 0
    assert len(doc["energy"]) == 4
    for e in doc["energy"]:
        assert e["diverged_at_s"] is None
        assert all(math.isfinite(e[k]) for k in ("energy_drift", "energy_end", "energy_oscillation",
                                                 "amplitude_ratio"))


def test_json_md_and_plots_are_written(smoke):
    out, doc = smoke
    assert json.loads((out / "ablation.json").read_text()) == doc  # strict JSON: no NaN
    md = (out / "ablation.md").read_text()
    assert "## Tracking RMS [m], nominal plant" in md and "## Normed cost, nominal plant" in md
    assert "| RHC (N = 15) | rk4 |" in md and "undamped energy" in md
    for name in ("ablation.png", "ablation_drift.png"):
        assert (out / name).stat().st_size > 20_000


def test_a_failed_run_is_a_row_with_its_error(smoke):
    out, doc = smoke
    bad = _row(doc, rate_hz=5.0)
    assert bad["error"] and "horizon" in bad["error"].lower(), bad["error"]
    assert bad["rms_error_m"] is None and bad["failures"] == {"run_error": 1}
    assert "## Failed runs" in (out / "ablation.md").read_text()


def test_the_maps_predicted_constraint_drift(smoke):
    """The VI keeps |h| at its Newton tolerance (1e-12 on the residual), RK4 at round-off
    (its projection): measured 5.6e-13 / 8.1e-13 and 2.2e-16 / 4.4e-16 at 2 / 10 Hz."""
    _, doc = smoke
    for rate in (2.0, 10.0):
        assert _row(doc, discretization="vi", rate_hz=rate)["constraint_drift"] < 1e-11
        assert _row(doc, discretization="rk4", rate_hz=rate)["constraint_drift"] < 1e-14


def test_the_vi_keeps_the_undamped_swing_where_rk4_loses_it(smoke):
    """Undamped, 60 s at 2 Hz (4 steps per swing period): the VI's swing energy stays (measured
    0.97 of the released one in the last 10 s, amplitude 0.995 kept), RK4's numerical damping
    takes it all (5e-8); at 10 Hz both keep it (VI 1.00, RK4 0.986)."""
    _, doc = smoke
    energy = {(e["discretization"], e["rate_hz"]): e for e in doc["energy"]}
    assert abs(energy["vi", 2.0]["energy_end"] - 1) < 0.05 and energy["vi", 2.0]["amplitude_ratio"] > 0.99
    assert energy["rk4", 2.0]["energy_end"] < 1e-3 and energy["rk4", 2.0]["amplitude_ratio"] < 1e-2
    assert energy["rk4", 10.0]["energy_end"] > 0.95 and abs(energy["vi", 10.0]["energy_end"] - 1) < 0.01


def test_generic_normed_cost_is_the_cranes():
    from virhc.host.metrics import normed_cost as crane_normed_cost, reference_configs
    from virhc.host.model_loop import ModelLoopSettings
    from virhc.host.model_metrics import normed_cost
    from virhc.host.model_run import run_model
    from virhc.host.settings import RunSettings
    from virhc.models import CRANE

    res = run_model("crane", "host", None, ModelLoopSettings(controller="rhc", rate_hz=10.0, duration_s=4.0),
                    "nominal", progress=False)["result"]
    cfg = res.configure
    crane = RunSettings(q_diag=tuple(cfg.q_diag), r_diag=tuple(cfg.r_diag), p_diag=tuple(cfg.p_diag),
                        superellipse=tuple(cfg.reference), params=dict(zip(CRANE.params, cfg.params)))
    expected = crane_normed_cost(crane, res.x_true, res.target, reference_configs(crane, res.t))
    got = normed_cost(CRANE, res)
    assert expected > 0 and got == pytest.approx(expected, rel=1e-9, abs=0)
    assert np.all(np.isfinite(res.x_true))


def test_help_lists_the_grid_options():
    out = subprocess.run([sys.executable, "-m", "virhc", "ablation", "--help"], cwd=ROOT, capture_output=True,
                         text=True, timeout=60)
    assert out.returncode == 0
    for option in ("--discretizations", "--controllers", "--rates", "--scenarios", "--duration", "--jobs",
                   "--target", "--smoke", "--no-progress", "--model"):
        assert option in out.stdout
