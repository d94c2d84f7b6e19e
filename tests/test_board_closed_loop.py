"""The controller firmware on the emulated Cortex-M7 board, through its UART over TCP.

Board time is instruction time (QEMU -icount, virhc/host/qemu.py): budgets and
deadlines are enforced in it, and the counts are deterministic.
Measured (nominal, seed 0): RHC N=15 at 10 Hz tracks with 1.00 cm RMS, same as
the host build; host and board commands differ by < 1e-15 m.
"""
from __future__ import annotations

import os

import numpy as np
import pytest

from board_support import BOARD_DIR, build_board, forbidden_symbols
from virhc.host.experiment import run_one
from virhc.host.settings import RunSettings

pytestmark = pytest.mark.board
CRANE_ELF = BOARD_DIR / "crane_fw.elf"


@pytest.fixture(scope="module")
def board(built):
    build_board("crane_fw")
    os.environ["VIRHC_BOARD_ELF"] = str(CRANE_ELF)
    os.environ["VIRHC_FIRMWARE"] = str(built / "bin" / "crane_fw")
    return CRANE_ELF


def test_board_firmware_has_no_heap_and_no_exceptions(board):
    assert forbidden_symbols(board) == []


@pytest.fixture(scope="module")
def rhc10(board, tmp_path_factory):
    out = tmp_path_factory.mktemp("board_rhc10")
    res, _ = run_one(RunSettings(controller="rhc", rate_hz=10.0, horizon=15), "qemu", out, progress=False)
    return res


def test_rhc_on_the_board_meets_every_deadline_and_tracks(rhc10):
    s = rhc10["summary"]
    assert s["target"] == "qemu" and s["firmware"]["board"]
    assert s["steps"] == 100
    assert s["deadline_misses"] == 0 and s["faults"]["deadline_misses"] == 0
    assert s["tick_us"]["max"] < 1e5  # the 100 ms period, in board time
    assert s["rms_error_m"] < 0.015  # the bound the host build is held to
    assert s["solver_status"]["converged"] == 100


def test_board_figures_are_reported(rhc10):
    b = rhc10["summary"]["board"]
    ins = b["instructions_per_step"]
    assert 0 < ins["median"] <= ins["max"]
    # Measured 292,000 / 292,500 (median / max; 481,750 / 482,500 before the reduced Riccati
    # step of runtime/core/riccati.cpp): within 400,000, the board's per-step target, with some room.
    assert ins["max"] <= 400_000, ins
    assert b["instructions_per_second"] == 250e6
    assert 0 < b["stack_high_water_bytes"] < b["stack_size_bytes"]
    assert 0 < b["elf"]["flash_bytes"] < 4 << 20 and 0 < b["elf"]["ram_bytes"] < 4 << 20


def test_host_and_board_agree_on_the_same_scenario(board):
    s = RunSettings(controller="rhc", rate_hz=10.0, duration_s=4.0, scenario="realistic", seed=3)
    host, _ = run_one(s, "host", None, progress=False)
    emu, _ = run_one(s, "qemu", None, progress=False)
    # Same binary arithmetic up to libm and vectorization: commands agree to rounding.
    assert np.abs(host["u_cmd"] - emu["u_cmd"]).max() < 1e-9
    assert [t.iterations for t in host["trace"].telemetry] == [t.iterations for t in emu["trace"].telemetry]


def test_two_board_runs_count_identical_instructions(board, rhc10):
    again, _ = run_one(RunSettings(controller="rhc", rate_hz=10.0, horizon=15), "qemu", None, progress=False)
    first = [t.compute_us for t in rhc10["trace"].telemetry]
    second = [t.compute_us for t in again["trace"].telemetry]
    assert first == second and len(first) == 100
    assert again["summary"]["board"]["instructions_per_step"] == rhc10["summary"]["board"]["instructions_per_step"]
