"""Closed-loop recovery through the real binary: a VI failure mid-run, and runs that follow
each other in one firmware session (as on a board that stays powered between runs).

Measured (LQR, 30 Hz, nominal plant): three samples of a 1 cm string force the filter to
resync onto a state the VI has no step from; the next true sample re-initializes the
estimate and the payload is back within 1 cm of the no-fault run within a second.
"""
from __future__ import annotations

import numpy as np
import pytest

from firmware_fixtures import host_target
from virhc.host import protocol as proto
from virhc.host.plant import SCENARIOS, CranePlant
from virhc.host.settings import RunSettings

RATE = 30.0
DT = 1.0 / RATE


@pytest.fixture
def fw(built):
    target = host_target(built)
    yield target
    target.close()


def _limits_ok(cmd: proto.Command, limits) -> bool:
    xr_min, xr_max, r_min, r_max, v_xr, v_r = limits
    vel, tgt = np.array(cmd.velocity), np.array(cmd.target)
    return (np.all(np.isfinite(vel)) and np.all(np.isfinite(tgt)) and xr_min <= tgt[0] <= xr_max
            and r_min <= tgt[1] <= r_max and abs(vel[0]) <= v_xr and abs(vel[1]) <= v_r)


def _closed_loop(link, ticks: int, fault_ticks: range, limits) -> tuple[np.ndarray, list]:
    """LQR on the nominal plant; during ``fault_ticks`` the sensor reports a 1 cm string."""
    plant = CranePlant(SCENARIOS["nominal"], np.array([0.0, 0.0, 0.0, 1.0]))
    payload, commands = [], []
    for k in range(ticks):
        _, q = plant.measure()
        if k in fault_ticks:
            q = np.array([0.0, 0.99, 0.0, 0.01])
        seq = link.send(proto.Measurement(tick=k, time=k * DT, flags=proto.MEAS_VALID, q=tuple(map(float, q))))
        cmd = link.wait([proto.Command], seq, 2.0)
        link.wait([proto.Telemetry], seq, 0.5)
        assert isinstance(cmd, proto.Command), cmd
        assert _limits_ok(cmd, limits), cmd
        commands.append(cmd)
        plant.advance(np.array(cmd.velocity), DT)
        payload.append(plant.configs()[:2])
    return np.array(payload), commands


def test_vi_failure_mid_run_recovers(fw):
    link = fw.link
    settings = RunSettings(controller="lqr", rate_hz=RATE)
    # A string range that lets a 1 cm sample through the plausibility gate, so that it
    # reaches the filter and the VI fails from the state it resyncs to.
    limits = (-1.0, 1.0, 0.005, 1.5, 3.0, 2.0)

    def run(fault_ticks):
        msg = settings.configure_message()
        msg.limits = limits
        link.request(msg, [proto.Ack])
        link.request(proto.Start(), [proto.Started])
        out = _closed_loop(link, 120, fault_ticks, limits)
        link.request(proto.Stop(), [proto.Ack])
        return out

    clean, _ = run(range(0))
    before = link.request(proto.GetFaults(), [proto.Faults])
    faulty, commands = run(range(30, 33))
    after = link.request(proto.GetFaults(), [proto.Faults])
    assert after.vi_failures + after.nonfinite_faults > before.vi_failures + before.nonfinite_faults
    # Two restarts (both measurement_status resynced): the third far sample in a row (tick 32)
    # resyncs the EKF, the VI has no step from there, and the true sample of tick 33
    # re-initializes the lost estimate at once.
    assert after.estimator_resets == before.estimator_resets + 2
    assert not any(c.flags & proto.CMD_SAFE for c in commands[33:])
    assert all(c.mode == proto.Mode.RUN for c in commands)  # recovered, not stopped
    # One second after the fault the payload tracks as it did without it.
    assert np.abs(faulty[63:] - clean[63:]).max() < 0.01


def test_two_configurations_and_runs_in_one_firmware_session(fw):
    link = fw.link
    for run in range(2):
        msg = RunSettings(controller="ik", rate_hz=10.0).configure_message()
        msg.flags |= proto.CFG_STREAMED_REFERENCE
        link.request(msg, [proto.Ack])
        # Each run streams its own reference from t = 0 (before the fix the second was refused).
        for i in range(30):
            link.send(proto.ReferencePoint(time=0.1 * i, y=(0.01 * i * (run + 1), 0.0)))
        assert link.request(proto.GetFaults(), [proto.Faults]).bad_value == 0  # every point accepted
        link.request(proto.Start(), [proto.Started])
        seq = link.send(proto.Measurement(tick=0, time=2.0, flags=proto.MEAS_VALID, q=(0.0, 0.0, 0.0, 1.0)))
        cmd = link.wait([proto.Command], seq, 2.0)
        # IK sends the streamed point of this run (at t + dt = 2.1 s: xm = 0.21 or 0.42 m),
        # limited by the 3 m/s robot speed over the 0.1 s step.
        assert cmd.mode == proto.Mode.RUN
        assert cmd.target[0] == pytest.approx(min(0.21 * (run + 1), 0.3), abs=1e-9)
        link.request(proto.Stop(), [proto.Ack])
    faults = link.request(proto.GetFaults(), [proto.Faults])
    assert faults.bad_value == 0 and faults.reference_overflow == 0
