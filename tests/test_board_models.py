"""Every shipped model on the emulated board: the same firmware source, the same loop.

For pendcart, crane3d and cartpole (the crane has its own board tests), the board's
``<name>_fw.elf`` (built into build-board-<name>/ by tools/build-board.sh with VIRHC_MODEL)
runs RHC at the model's rate and horizon against the generic plant under QEMU, and the very same
run on the host build: the commands must agree (same code, same IEEE arithmetic: FMA
contraction is off on both), the board must report its instruction counts, and nothing may be
flagged. Measured instructions per optimizing step (median, 250 MIPS board clock): pendcart
109,000, crane3d 876,750, cartpole 223,000; host and board commands agree to 1e-9 (the cart-pole's
differ by 1.3e-10 from one tick on, the others by less than 1e-12).
"""
from __future__ import annotations

import numpy as np
import pytest

from board_support import missing_prerequisite, run_on_host_and_board
from virhc.models import CARTPOLE, CRANE3D, PENDCART
from virhc.host.model_loop import ModelLoopSettings, model_codec

MODELS = {m.name: m for m in (PENDCART, CRANE3D, CARTPOLE)}
DURATION_S = 4.0


@pytest.fixture(scope="module", params=list(MODELS))
def host_and_board(request):
    reason = missing_prerequisite()
    if reason:
        pytest.skip(reason)
    model = MODELS[request.param]
    own = model_codec(model).classes["Configure"]()
    settings = ModelLoopSettings(controller="rhc", rate_hz=own.rate_hz, horizon=own.horizon, duration_s=DURATION_S)
    return model, run_on_host_and_board(model, settings)


def test_board_runs_the_model_as_the_host_does(host_and_board):
    model, out = host_and_board
    host, board = out["host"], out["qemu"]
    assert host.info.target == 0 and board.info.target == 1
    assert board.info.model_hash == host.info.model_hash == int(model.fingerprint(), 16)
    # The same code and IEEE arithmetic, but two C libraries (glibc's and newlib's sin, cos): a
    # last-bit difference can tip one of the solver's discrete decisions (a trial accepted, a
    # tolerance met) at some tick, after which the two runs differ by far more than an ulp
    # (the cart-pole: 1.3e-10 from tick 78 after the reduced Riccati step moved its rounding),
    # so the bound is the crane's own host/board one.
    np.testing.assert_allclose(board.target, host.target, rtol=0, atol=1e-9)
    np.testing.assert_allclose(board.y_true, host.y_true, rtol=0, atol=1e-9)
    assert np.all(board.flags == 0) and np.all(board.deadline_missed == 0)
    assert np.all(board.solver_status[1:] == 1)  # every window converged


def test_board_reports_instructions_and_size(host_and_board):
    model, out = host_and_board
    ins, elf = out["board"]["instructions_per_step"], out["board"]["elf"]
    # The board clock counts instructions (4 ns each): a step is some 1e5 to 1e7 of them.
    assert 1e5 <= ins["median"] <= ins["max"] < 2.5e7, ins
    # The default build sizes itself to a part with 512 KiB of RAM (runtime/core/capacity.hpp).
    assert elf["flash_bytes"] < 4 * 2**20 and elf["ram_bytes"] <= 512 * 2**10, elf
