"""The actuators, the latency and the input bounds in the prediction, closed loop against the
plant with the matching settings (virhc/host/prediction.py, runtime/core/servo_lag.hpp, ekf.hpp;
docs/constraints.md has the figures these bounds were set from).

Each run is RHC N = 15 for 10 s on the host firmware, seed 0: "known" is the host's default
(the scenario's servos, latency and servo speed told to the firmware), "ideal" the previous
prediction (servo_tau 0, latency 0, the model's 3 / 2 m/s limits, no bounds).
"""
from __future__ import annotations

import numpy as np
import pytest

from virhc.host import protocol as proto
from virhc.host.experiment import run_one
from virhc.host.prediction import known_actuation
from virhc.host.settings import LIMITS, RunSettings

IDEAL = dict(servo_tau=0.0, latency_s=0.0, input_bounds=False, limits=LIMITS)


@pytest.fixture
def firmware(built, monkeypatch):
    # VIRHC_FIRMWARE wins over VIRHC_BUILD_DIR (and other tests set it): name this binary itself.
    monkeypatch.setenv("VIRHC_FIRMWARE", str(built / "bin" / "crane_fw"))


def _run(tmp_path, **settings) -> dict:
    res, _ = run_one(RunSettings(controller="rhc", horizon=15, **settings), "host", tmp_path, progress=False)
    return res["summary"]


def test_the_host_tells_the_firmware_its_scenario_s_actuators():
    nominal = RunSettings(scenario="nominal").configure_message()
    assert nominal.servo_tau == (0.0, 0.0) and nominal.latency_s == 0.0 and nominal.limits == LIMITS
    assert not nominal.flags & proto.CFG_INPUT_BOUNDS
    real = RunSettings(scenario="realistic", rate_hz=30.0).configure_message()
    assert real.servo_tau == (0.03, 0.03) and real.latency_s == pytest.approx(1 / 30)
    assert real.limits[4:] == (1.5, 1.5) and not real.flags & proto.CFG_INPUT_BOUNDS
    assert not (nominal.flags | real.flags) & proto.CFG_TERMINAL_LQR
    limited = RunSettings(scenario="limited").configure_message()
    assert limited.accel_max == (4.0, 4.0) and limited.flags & proto.CFG_INPUT_BOUNDS
    assert limited.flags & proto.CFG_TERMINAL_LQR
    # Each flag can be said otherwise, alone.
    off = RunSettings(scenario="limited", terminal_lqr=False).configure_message()
    assert off.flags & proto.CFG_INPUT_BOUNDS and not off.flags & proto.CFG_TERMINAL_LQR
    on = RunSettings(scenario="nominal", terminal_lqr=True).configure_message()
    assert on.flags & proto.CFG_TERMINAL_LQR and not on.flags & proto.CFG_INPUT_BOUNDS
    # A latency longer than the period is sent as one period (the estimator's reach) ...
    assert known_actuation([(0.03, 20.0, 1.5)] * 2, 0.1, LIMITS, 30.0)["latency_s"] == pytest.approx(1 / 30)
    # ... and asked for explicitly, refused by name before anything starts.
    with pytest.raises(ValueError, match="latency 0.05 s is over one period at 30 Hz"):
        RunSettings(rate_hz=30.0, latency_s=0.05).validate()


def test_latency_compensation_removes_what_the_camera_delay_costs(firmware, tmp_path):
    """`sensing`: noise, 33 ms latency and dropouts only. Measured 1.35 -> 1.01 cm at 10 Hz
    (nominal: 1.00 cm)."""
    ideal = _run(tmp_path, scenario="sensing", rate_hz=10.0, **IDEAL)
    known = _run(tmp_path, scenario="sensing", rate_hz=10.0)
    assert known["rms_error_m"] < 0.0115 and known["rms_error_m"] < 0.85 * ideal["rms_error_m"]


def test_servo_and_latency_make_30_hz_the_best_rate_on_the_realistic_plant(firmware, tmp_path):
    """Measured: 2.55 -> 1.68 cm at 30 Hz, 1.95 -> 1.83 cm at 10 Hz."""
    ideal30 = _run(tmp_path, scenario="realistic", rate_hz=30.0, **IDEAL)
    known30 = _run(tmp_path, scenario="realistic", rate_hz=30.0)
    known10 = _run(tmp_path, scenario="realistic", rate_hz=10.0)
    assert known30["rms_error_m"] < 0.019 and known30["rms_error_m"] < 0.75 * ideal30["rms_error_m"]
    assert known30["rms_error_m"] < known10["rms_error_m"]
    for s in (known10, known30):
        assert s["faults"]["vi_failures"] == 0 and s["faults"]["solver_failures"] == 0


def test_planning_within_the_servos_acceleration_keeps_limited_stable(firmware, tmp_path):
    """`limited` (4 m/s^2 servos) at 10 Hz: 68 cm (diverging) with the ideal prediction and the
    servos' speed, 4.79 cm with the servos, the latency and the bounds (RHC plans within 77 % of
    accel_max). Every command keeps |vc - v| <= accel_max tau against the firmware's own estimate
    of the servo velocity v (the final clamp holds that; it acted on 2 of 100 commands, measured;
    planned at the full bound it acted on 36)."""
    ideal = _run(tmp_path, scenario="limited", rate_hz=10.0, **dict(IDEAL, limits=LIMITS[:4] + (1.5, 1.5)))
    res, _ = run_one(RunSettings(controller="rhc", horizon=15, scenario="limited", rate_hz=10.0), "host", tmp_path,
                     progress=False)
    known = res["summary"]
    assert ideal["rms_error_m"] > 0.2
    assert known["rms_error_m"] < 0.06
    assert known["faults"]["clamped_commands"] <= 3 and known["faults"]["solver_failures"] == 0
    tr, n = res["trace"], res["trace"].n
    jump = 4.0 * 0.03  # accel_max tau
    step = np.abs(tr.cmd_velocity[:n] - tr.estimate[:n, 6:8])[tr.cmd_ok[:n] & tr.tel_ok[:n]]
    assert len(step) > 90 and step.max() <= jump * (1 + 1e-9), step.max()


def test_the_lqr_terminal_cost_keeps_a_short_window_stable_on_limited(firmware, tmp_path):
    """`limited` at 30 Hz, N = 15 (0.5 s), 6 s: with the terminal weights p_diag the swing runs
    away (64.6 cm RMS measured, 21 clamped commands); with CONFIGURE terminal_lqr (the LQR's
    cost-to-go as the terminal cost, the scenario's default) 4.79 cm (3.77 cm over 10 s), every
    window converged, the clamp never acting."""
    short = dict(scenario="limited", rate_hz=30.0, duration_s=6.0)
    diagonal = _run(tmp_path, terminal_lqr=False, **short)
    lqr = _run(tmp_path, **short)
    assert diagonal["rms_error_m"] > 0.2
    assert lqr["rms_error_m"] < 0.05
    assert lqr["faults"]["clamped_commands"] == 0 and lqr["faults"]["solver_failures"] == 0
    assert lqr["solver_status"]["converged"] == lqr["steps"]


def test_any_model_predicts_with_its_realistic_plant_s_servos(built):
    """The generic path (virhc.host.model_loop): the 3-D crane on its `realistic` plant (30 ms servos at
    the model's limits, one frame of latency). Measured 1.57 -> 0.89 cm RMS at 10 Hz."""
    from virhc.host.model_loop import ModelLoopSettings
    from virhc.host.model_run import run_model

    def rms(**configure):
        settings = ModelLoopSettings(controller="rhc", rate_hz=10.0, horizon=15, duration_s=10.0, configure=configure)
        return run_model("crane3d", "host", None, settings, "realistic", progress=False)["summary"]["rms_error"]

    ideal, known = rms(servo_tau=(0.0,) * 3, latency_s=0.0), rms()
    assert known < 0.011 and known < 0.7 * ideal
