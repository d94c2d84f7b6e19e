"""ESTOP is honoured at once in every mode, also in the middle of a long computation.

The firmware reads its input every 100 us and every 8 stages of every loop over the
horizon while it is busy, and stops the computation when an ESTOP has arrived. On the
emulated board time is instruction time, so there the bound is asserted exactly: the
longest look away from the input (FAULTS input_gap_max_us) stays within 1 ms of board
time through a capacity-size START (a 320-step full-horizon plan that takes about 0.4 s
of board time without an ESTOP), through RHC ticks at N = 40 and through a CONFIGURE (its
check of the reference path).
"""
from __future__ import annotations

import os
import time

import pytest

from board_support import BOARD_DIR, build_board
from firmware_fixtures import configure_message, host_target
from virhc.host import protocol as proto
from virhc.host.targets import start_qemu_board

ESTOP_BOUND_US = 1000  # the safety requirement, in board time


def _capacity_plan(info: proto.Info) -> proto.Configure:
    # full-fb over the whole capacity: the longest computation the firmware can be given.
    rate = 32.0
    return configure_message(controller=4, rate_hz=rate, duration_s=info.horizon_capacity / rate)


def _start_then_estop(target, timeout: float, delay_s: float) -> tuple:
    """START, and ESTOP ``delay_s`` later (0: in the same write, so it is read before START runs)."""
    link = target.link
    link.request(_capacity_plan(target.info), [proto.Ack])
    start_seq, estop_seq = link.next_seq(), link.next_seq()
    start, estop = proto.encode_frame(proto.Start(), start_seq), proto.encode_frame(proto.Estop(), estop_seq)
    if delay_s:
        link.port.write(start)
        link.port.flush()
        time.sleep(delay_s)
        link.port.write(estop)
    else:
        link.port.write(start + estop)
    start_reply = link.wait([proto.Started], start_seq, timeout)
    estop_reply = link.wait([proto.Ack], estop_seq, timeout)
    return start_reply, estop_reply


def _assert_start_preempted(start_reply, estop_reply, link) -> None:
    assert isinstance(start_reply, proto.Error), f"START was not preempted: {start_reply!r}"
    assert start_reply.code == proto.ErrorCode.SOLVER_FAILED and "ESTOP" in start_reply.message
    assert isinstance(estop_reply, proto.Ack)
    seq = link.send(proto.Measurement(tick=0, time=0.0, flags=proto.MEAS_VALID, q=(0.0, 0.0, 0.0, 1.0)))
    cmd = link.wait([proto.Command], seq, 5.0)
    assert cmd.mode == proto.Mode.ESTOP and cmd.velocity == (0.0, 0.0)


def _rhc_tick_then_estop(link, timeout: float):
    link.request(configure_message(controller=2, horizon=40, rate_hz=10.0), [proto.Ack])
    link.request(proto.Start(), [proto.Started], timeout=timeout)
    seq = link.send(proto.Measurement(tick=0, time=0.0, flags=proto.MEAS_VALID, q=(0.0, 0.0, 0.0, 1.0)))
    assert link.wait([proto.Command], seq, timeout).mode == proto.Mode.RUN
    assert link.wait([proto.Telemetry], seq, timeout) is not None
    # The next measurement and an ESTOP together: the optimizer runs with the ESTOP pending.
    m_seq, e_seq = link.next_seq(), link.next_seq()
    measurement = proto.Measurement(tick=1, time=0.1, flags=proto.MEAS_VALID, q=(0.0, 0.0, 0.0, 1.0))
    link.port.write(proto.encode_frame(measurement, m_seq) + proto.encode_frame(proto.Estop(), e_seq))
    cmd = link.wait([proto.Command], m_seq, timeout)
    assert isinstance(link.wait([proto.Ack], e_seq, timeout), proto.Ack)
    return cmd


@pytest.fixture
def host_fw(built):
    target = host_target(built)
    yield target
    target.close()


def test_estop_read_with_a_start_overrides_it_on_the_host(host_fw):
    # Both frames arrive together: the ESTOP takes effect as soon as it is read, before the
    # START ahead of it is handled, so START meets a latched ESTOP.
    start_reply, estop_reply = _start_then_estop(host_fw, timeout=10.0, delay_s=0.0)
    assert isinstance(start_reply, proto.Error) and start_reply.code == proto.ErrorCode.BAD_MODE
    assert isinstance(estop_reply, proto.Ack)
    faults = host_fw.link.request(proto.GetFaults(), [proto.Faults])
    assert faults.stop_reason == proto.StopReason.ESTOP


def test_estop_during_an_rhc_tick_on_the_host(host_fw):
    cmd = _rhc_tick_then_estop(host_fw.link, timeout=5.0)
    # The command was sent before the optimizer ran, so it is still a RUN command; every
    # command after the ESTOP is zero.
    assert cmd.mode in (proto.Mode.RUN, proto.Mode.ESTOP)
    seq = host_fw.link.send(proto.Measurement(tick=2, time=0.2, flags=proto.MEAS_VALID, q=(0.0, 0.0, 0.0, 1.0)))
    after = host_fw.link.wait([proto.Command], seq, 5.0)
    assert after.mode == proto.Mode.ESTOP and after.velocity == (0.0, 0.0)
    faults = host_fw.link.request(proto.GetFaults(), [proto.Faults])
    assert faults.stop_reason == proto.StopReason.ESTOP


@pytest.fixture
def board_fw(built):
    build_board("crane_fw")
    os.environ["VIRHC_BOARD_ELF"] = str(BOARD_DIR / "crane_fw.elf")
    target = start_qemu_board()
    yield target
    target.close()


@pytest.mark.board
def test_estop_within_a_millisecond_of_board_time_during_start(board_fw):
    # Without the ESTOP this START computes for about 0.37 s of board time (0.3-0.4 s of
    # wall time here): an ESTOP sent 50 ms after it arrives in the middle of it.
    start_reply, estop_reply = _start_then_estop(board_fw, timeout=60.0, delay_s=0.05)
    _assert_start_preempted(start_reply, estop_reply, board_fw.link)
    faults = board_fw.link.request(proto.GetFaults(), [proto.Faults])
    assert 0 < faults.input_gap_max_us <= ESTOP_BOUND_US, faults


@pytest.mark.board
def test_estop_within_a_millisecond_of_board_time_during_rhc(board_fw):
    _rhc_tick_then_estop(board_fw.link, timeout=60.0)
    faults = board_fw.link.request(proto.GetFaults(), [proto.Faults])
    assert 0 < faults.input_gap_max_us <= ESTOP_BOUND_US, faults
    assert faults.stop_reason == proto.StopReason.ESTOP


@pytest.mark.board
def test_configure_looks_at_its_input_within_a_millisecond_of_board_time(board_fw):
    # CONFIGURE checks the built-in reference path at 257 times (protocol.md section 9): about
    # 1 ms of board time if it never looked at its input, about 0.4 ms as it does.
    board_fw.link.request(configure_message(duration_s=60.0, watchdog_s=1.0), [proto.Ack], timeout=30.0)
    faults = board_fw.link.request(proto.GetFaults(), [proto.Faults])
    assert 0 < faults.input_gap_max_us <= ESTOP_BOUND_US, faults
