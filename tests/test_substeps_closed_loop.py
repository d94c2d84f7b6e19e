"""Substeps in closed loop: a model with a mode faster than its control period, through its firmware.

The double-pendulum crane (tests/models/double_pendulum_crane.py) has a hook mode of about
0.47 s. At 6 Hz one VI step per period has no solution in RHC's first window, so START is
refused; with the substeps ``auto`` picks the firmware tracks, every window converged.
"""
from __future__ import annotations

import pytest

import virhc
from board_support import ROOT
from virhc.host.substeps_auto import AUTO_TOLERANCE, choose_substeps
from virhc.models import get_model

MODEL_FILE = str(ROOT / "tests" / "models" / "double_pendulum_crane.py")


def _run(tmp_path, **settings):
    return virhc.simulate(MODEL_FILE, "rhc", target="host", out=tmp_path / "run", duration_s=6.0, **settings)


def test_one_step_per_period_is_refused_at_start(tmp_path):
    with pytest.raises(Exception, match="no VI solution"):
        _run(tmp_path, rate_hz=6.0, substeps=1)


def test_auto_substeps_track_the_fast_mode_model_at_6_hz(tmp_path):
    model = get_model(MODEL_FILE)
    k, trials = choose_substeps(model, 6.0, 15, dict(model.params), [p.default for p in model.reference_defaults.values()])
    assert k > 1 and not trials[0].solved and trials[-1].error <= AUTO_TOLERANCE
    run = _run(tmp_path, rate_hz=6.0, substeps="auto")
    s = run.summary
    assert s["substeps"] == k == s["config"]["substeps"]
    status = s["solver_status"]
    assert status["converged"] == 36 and sum(status.values()) == 36  # every window of the 6 s run
    assert s["faults"]["vi_failures"] == 0 and s["faults"]["solver_failures"] == 0
    assert s["rms_error"] < 0.03  # metres of payload position: 1.5 cm measured over 10 s
    assert s["deadline_misses_firmware"] == 0


def test_a_substeps_value_over_the_firmwares_is_refused_naming_it(tmp_path):
    with pytest.raises(ValueError, match="substeps 200 is over this firmware's max_substeps 8"):
        _run(tmp_path, rate_hz=6.0, substeps=200)


def test_the_crane_in_process_at_4_hz_tracks_closer_with_two_substeps(tmp_path):
    """The in-process core (the firmware's ControlCore) takes CONFIGURE substeps too."""
    one = virhc.simulate("crane", "rhc", out=tmp_path / "k1", rate_hz=4.0, duration_s=5.0, substeps=1).summary
    two = virhc.simulate("crane", "rhc", out=tmp_path / "k2", rate_hz=4.0, duration_s=5.0, substeps=2).summary
    assert (one["substeps"], two["substeps"]) == (1, 2)
    assert two["solver_status"]["converged"] == 20
    assert two["rms_error"] < 0.95 * one["rms_error"]  # 1.85 cm against 2.07 cm measured
