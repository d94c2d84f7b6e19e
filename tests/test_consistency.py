"""The estimator's consistency check (virhc/host/consistency.py, TELEMETRY nis): the test
itself on samples of known distribution, and the firmware's NIS on plants whose sensor the
filter's noise model does or does not describe."""
from __future__ import annotations

import numpy as np
import pytest

from virhc.host.consistency import describe, nis_summary
from virhc.host.experiment import run_one
from virhc.host.settings import RunSettings


def test_the_test_accepts_chi_square_and_refuses_scaled_samples():
    # The band holds 95 % of consistent runs: over 400 runs of 400 ticks, about 20 fall outside.
    rng = np.random.default_rng(0)
    outside = sum(not nis_summary(rng.chisquare(4, 400), 4)["consistent"] for _ in range(400))
    assert 8 <= outside <= 35, outside
    good = np.random.default_rng(0).chisquare(4, 400)
    s = nis_summary(good, 4)
    assert s["consistent"] and s["band95"][0] < 4.0 < s["band95"][1] and s["fused"] == 400
    assert 0.02 < s["share_above_p95"] < 0.09
    hot, cold = nis_summary(3.0 * good, 4), nis_summary(good / 3.0, 4)
    assert not hot["consistent"] and "over-confident" in describe(hot)
    assert not cold["consistent"] and "under-confident" in describe(cold)
    # Ticks with nothing fused (NaN) are left out; none at all is no verdict.
    assert nis_summary(np.r_[good, np.nan, np.nan], 4)["fused"] == 400
    empty = nis_summary(np.full(5, np.nan), 4)
    assert empty["consistent"] is None and describe(empty) == "no measurement fused"


def test_exact_measurements_are_not_judged():
    # A filter that assumes sensor noise the plant does not have reads far below the band by
    # construction: that says nothing about its consistency, so no verdict, and the line says why.
    cold = nis_summary(np.random.default_rng(0).chisquare(4, 400) / 300.0, 4, measurement_noise=False)
    assert cold["consistent"] is None and cold["fused"] == 400 and cold["mean"] < 0.1
    line = describe(cold)
    assert "under-confident" not in line and "consistent" not in line
    assert line.startswith(f"mean {cold['mean']:.2f} over 400 fused, not judged: the plant measures exactly")


@pytest.fixture
def firmware(built, monkeypatch):
    monkeypatch.setenv("VIRHC_FIRMWARE", str(built / "bin" / "crane_fw"))


def _nis(scenario: str) -> dict:
    res, _ = run_one(RunSettings(controller="rhc", horizon=15, rate_hz=10.0, scenario=scenario), "host", None,
                     progress=False)
    return res["summary"]["nis"]


def test_the_firmware_reports_a_nis_that_tells_a_right_noise_model_from_a_wrong_one(firmware):
    """`sensing`: the camera's noise is the one the filter assumes (and the model is exact):
    mean NIS 3.50 for 4 degrees of freedom, measured, within its 95 % band. `nominal`: exact
    measurements the filter still expects noise in: 0.01, far below."""
    sensing, nominal = _nis("sensing"), _nis("nominal")
    assert sensing["fused"] >= 90 and sensing["dof"] == 4
    assert 0.6 * 4 <= sensing["mean"] <= 1.4 * 4, sensing
    assert sensing["consistent"] is True and "not_judged" not in sensing
    # Exact measurements: far below, and not judged (the demo's summary says why instead).
    assert nominal["mean"] < 0.1 * 4 and nominal["consistent"] is None and nominal["not_judged"], nominal
    assert "under-confident" not in describe(nominal)
