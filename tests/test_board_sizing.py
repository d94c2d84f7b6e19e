"""A firmware sized to its model: a 12-state model's board builds fit the RAM of real parts.

The double-pendulum crane (tests/models/double_pendulum_crane.py: nq 6, nx 12) is built as a
user builds it, with ``virhc build``: its default M7 build must fit 512 KiB of RAM (its horizon
capacity and stored linearizations follow from that budget, runtime/core/capacity.hpp), its
small build (``--small``) 64 KiB; both close the loop under RHC on the board, every window
converged. The crane's default builds fit 512 KiB (M7) and 256 KiB (M4F) and still hold the
300-step plan of its full-horizon controllers at 30 Hz. A horizon capacity that cannot fit is
refused by the build, naming the setting.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from board_support import BOARD_DIR, M4F_BOARD_DIR, ROOT, build_board, missing_prerequisite
from virhc.host.board_figures import elf_sizes
from virhc.host.targets import start_qemu_board

pytestmark = pytest.mark.board

MODEL_FILE = ROOT / "tests" / "models" / "double_pendulum_crane.py"
KIB = 1024


def _virhc(*args, check=True):
    env = {k: v for k, v in os.environ.items() if k != "VIRHC_BOARD_SIZING"}
    proc = subprocess.run([sys.executable, "-m", "virhc", *map(str, args)], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=1800)
    if check:
        assert proc.returncode == 0, f"virhc {' '.join(map(str, args))}:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc


@pytest.fixture(scope="module", autouse=True)
def _board_available():
    reason = missing_prerequisite()
    if reason:
        pytest.skip(reason)


def _run_rhc(tmp_path: Path, *sizing) -> dict:
    out = tmp_path / "run"
    _virhc("run", "--model", MODEL_FILE, "--target", "qemu", "--controller", "rhc", "--duration", "3",
           "--out", out, "--no-progress", *sizing)
    return json.loads((out / "summary.json").read_text())


@pytest.mark.parametrize("sizing,ram_limit", [((), 512 * KIB), (("--small",), 64 * KIB)], ids=["default", "small"])
def test_a_12_state_models_board_build_fits_and_runs(tmp_path, sizing, ram_limit):
    elf = Path(_virhc("build", "--model", MODEL_FILE, "--target", "qemu", *sizing).stdout.strip().splitlines()[-1])
    assert elf.name == "dpcrane_fw.elf" and ("-small" in elf.parent.parent.parent.parent.name) == bool(sizing)
    sizes = elf_sizes(elf)
    assert sizes["ram_bytes"] <= ram_limit, sizes
    summary = _run_rhc(tmp_path, *sizing)
    assert summary["solver_status"]["converged"] == 30, summary["solver_status"]
    assert summary["deadline_misses_firmware"] == 0
    # INFO's capacity is what the budget gave: at least the model's horizon, and for the small
    # build no more than its 40-step target.
    capacity = summary["horizon_capacity"]
    assert summary["horizon"] <= capacity <= (40 if sizing else 320), capacity


def test_a_horizon_capacity_that_cannot_fit_is_refused_by_name():
    proc = _virhc("build", "--model", MODEL_FILE, "--small", "--horizon-capacity", "300", check=False)
    assert proc.returncode != 0
    assert "VIRHC_MAX_HORIZON" in proc.stderr + proc.stdout and "Traceback" not in proc.stderr


@pytest.mark.parametrize("board,board_dir,ram_limit", [("m7", BOARD_DIR, 512 * KIB), ("m4f", M4F_BOARD_DIR, 256 * KIB)])
def test_the_cranes_default_build_fits_its_part_and_holds_a_30_hz_plan(monkeypatch, board, board_dir, ram_limit):
    build_board("crane_fw", board=board)
    elf = board_dir / "crane_fw.elf"
    assert elf_sizes(elf)["ram_bytes"] <= ram_limit
    monkeypatch.setenv("VIRHC_QEMU_BOARD", board)
    monkeypatch.setenv("VIRHC_BOARD_M4F_ELF" if board == "m4f" else "VIRHC_BOARD_ELF", str(elf))
    with start_qemu_board() as target:
        assert target.info.horizon_capacity == 320, target.info
