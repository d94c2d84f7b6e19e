"""Stream fuzzing of the board firmware under QEMU (tests/stream_fuzz.py), through its UART.

The same generator, model and replay as tests/test_stream_fuzz.py, >= 1e4 frames in
batches of 500: after every batch HELLO is answered, every FAULTS equals the model of the
bytes sent, every reply is the one the rules ask for, every COMMAND is safe, and the board
never reports a fault (a LOG of level 2 is what its fault handler sends). The UART is
lossless under QEMU (the board's RX ring holds QEMU back when full), so the counters must
match exactly. Skipped (with the reason) only when the board toolchain or QEMU is missing.
"""
from __future__ import annotations

import os

import pytest

import stream_fuzz as sf
from board_support import BOARD_DIR, build_board

pytestmark = pytest.mark.board
FRAMES = 10_000


@pytest.fixture(scope="module")
def board_elf():
    build_board("crane_fw")  # skips when the toolchain or qemu-system-arm is missing
    elf = BOARD_DIR / "crane_fw.elf"
    os.environ["VIRHC_BOARD_ELF"] = str(elf)
    return elf


def test_stream_fuzz_1e4_frames_against_the_board(board_elf):
    report = sf.fuzz(sf.QemuDevice(board_elf), FRAMES, seed=2, batch_frames=500, reply_timeout=120.0)
    print("\n" + report.summary())
    assert report.mismatch is None, report.mismatch
    assert report.violation_count == 0, f"{report.violation_count} COMMAND violations, e.g. {report.violations[:5]}"
    assert not any(report.reply_link_errors.values()), f"damaged frames from the board: {report.reply_link_errors}"
    assert not [log for log in report.logs if log[0] == 2], f"the board reported a fault: {report.logs}"
    assert report.frames == FRAMES and report.faults_compared >= report.batches
    assert report.replies.get("Telemetry", 0) > 10  # the RUN phase happened
