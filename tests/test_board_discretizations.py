"""Every discrete map through the same firmware on the emulated board as on the host.

For each map other than the VI (whose board runs are tests/test_board_models.py's), pendcart's
firmware is generated with ``--discretization`` and built for the host (build-pendcart-<map>/)
and for the board (build-board-pendcart-<map>/); RHC runs 2 s against the generic plant on
both. The board must report the map in INFO, with its own hash, and give the host's commands
(same source, same IEEE arithmetic).
"""
from __future__ import annotations

import numpy as np
import pytest

from board_support import missing_prerequisite, run_on_host_and_board
from virhc.models import PENDCART
from virhc.host.model_loop import ModelLoopSettings

pytestmark = pytest.mark.board
MAPS = ("vi-left", "euler", "rk4")


@pytest.fixture(scope="module", params=MAPS)
def host_and_board(request):
    reason = missing_prerequisite()
    if reason:
        pytest.skip(reason)
    settings = ModelLoopSettings(controller="rhc", rate_hz=10.0, horizon=15, duration_s=2.0,
                                 discretization=request.param)
    return request.param, run_on_host_and_board(PENDCART, settings, request.param)


def test_the_board_steps_the_map_it_reports_as_the_host_does(host_and_board):
    name, out = host_and_board
    host, board = out["host"], out["qemu"]
    assert board.info.target == 1 and board.info.discretization == host.info.discretization == name
    assert board.info.model_hash == host.info.model_hash == int(PENDCART.fingerprint(name), 16)
    np.testing.assert_allclose(board.target, host.target, rtol=0, atol=1e-12)
    np.testing.assert_allclose(board.y_true, host.y_true, rtol=0, atol=1e-12)
    assert out["board"]["instructions_per_step"]["median"] > 0
