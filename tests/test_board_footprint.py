"""The small board build: the receding horizon controller within 64 KiB of RAM and of code.

runtime/hal/board/small.cmake (ik, lqr and rhc only, horizon capacity 40, A and B recomputed
instead of kept, a 128-point reference ring, the stack reserve it states) is built into its own
tree, VIRHC_BOARD_SMALL_BUILD_DIR (default build-board-small/). It must fit, track exactly like
the default build, refuse the controllers and the output cost it leaves out by name, and keep its
stack: every run here must leave at least STACK_SPARE of the painted stack untouched.
"""
from __future__ import annotations

import contextlib
import os
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

from board_support import BOARD_DIR, ROOT, build_board, forbidden_symbols, missing_prerequisite
from firmware_fixtures import configure_message
from virhc.host import protocol as proto
from virhc.host.board_figures import elf_sizes
from virhc.host.experiment import run_one
from virhc.host.link import LinkError
from virhc.host.settings import RunSettings
from virhc.host.targets import start_qemu_board

pytestmark = pytest.mark.board

SMALL_BUILD = Path(os.environ.get("VIRHC_BOARD_SMALL_BUILD_DIR", ROOT / "build-board-small"))
SMALL_CACHE = ROOT / "runtime" / "hal" / "board" / "small.cmake"
SMALL_ELF = SMALL_BUILD / "runtime" / "hal" / "board" / "crane_fw.elf"
KIB = 1024
RAM_LIMIT = 64 * KIB   # data + bss + the stack reserve
CODE_LIMIT = 64 * KIB  # text: code and read-only data
# Painted stack a run must leave untouched: room for an exception frame and the fault
# handler, which a nominal run never enters.
STACK_SPARE = 1 * KIB


def _cached(name: str) -> str | None:
    m = re.search(rf"^{name}:\w+=(.*)$", (SMALL_BUILD / "CMakeCache.txt").read_text(), re.M)
    return m.group(1) if m else None


@pytest.fixture(scope="module")
def small_elf() -> Path:
    reason = missing_prerequisite()
    if reason:
        pytest.skip(reason)
    env = dict(os.environ, BOARD_BUILD=str(SMALL_BUILD), BOARD_CACHE=str(SMALL_CACHE))
    proc = subprocess.run([str(ROOT / "tools" / "build-board.sh"), "crane_fw"], cwd=ROOT, env=env,
                          capture_output=True, text=True)
    if proc.returncode != 0:
        pytest.fail(f"small board build failed:\n{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}")
    # build-board.sh configures a tree once: one configured otherwise (or from an older
    # small.cmake) is not the small build.
    for name, wanted in re.findall(r"^set\((\w+) (\S+) CACHE", SMALL_CACHE.read_text(), re.M):
        if _cached(name) != wanted:
            pytest.fail(f"{SMALL_BUILD} has {name}={_cached(name)}, {SMALL_CACHE.name} says {wanted}: "
                        f"remove {SMALL_BUILD} so that it is configured again")
    return SMALL_ELF


@pytest.fixture(scope="module")
def stack_reserve(small_elf) -> int:
    return int(_cached("VIRHC_BOARD_STACK_SIZE"))


@contextlib.contextmanager
def board_elf(elf: Path):
    """The host's board runs (virhc/host/targets.py board_elf_path) use ``elf`` meanwhile."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("VIRHC_BOARD_ELF", str(elf))
        yield


def run_on(elf: Path, **settings) -> dict:
    with board_elf(elf):
        res, _ = run_one(RunSettings(**settings), "qemu", None, progress=False)
    return res


RHC15 = dict(controller="rhc", rate_hz=10.0, horizon=15)


@pytest.fixture(scope="module")
def small_rhc15(small_elf) -> dict:
    return run_on(small_elf, **RHC15)


@pytest.fixture(scope="module")
def default_rhc15() -> dict:
    build_board("crane_fw")
    return run_on(BOARD_DIR / "crane_fw.elf", **RHC15)


def test_small_build_fits_64_kib_of_ram_and_of_code(small_elf, stack_reserve):
    sizes = elf_sizes(small_elf)
    assert sizes["stack"] == stack_reserve
    # ram_bytes is data + bss, and bss holds the stack reserve.
    assert sizes["ram_bytes"] <= RAM_LIMIT, sizes
    assert sizes["text"] <= CODE_LIMIT, sizes
    assert forbidden_symbols(small_elf) == []


def test_small_build_tracks_exactly_like_the_default(small_rhc15, default_rhc15):
    small, default = small_rhc15["summary"], default_rhc15["summary"]
    assert small["steps"] == default["steps"] == 100
    assert small["deadline_misses"] == 0 and small["solver_status"]["converged"] == 100
    # The same solutions, more instructions per step: A, B are computed again in every pass.
    assert np.abs(small_rhc15["u_cmd"] - default_rhc15["u_cmd"]).max() <= 1e-12
    assert abs(small["rms_error_m"] - default["rms_error_m"]) <= 1e-12
    assert ([t.iterations for t in small_rhc15["trace"].telemetry]
            == [t.iterations for t in default_rhc15["trace"].telemetry])


def _assert_stack_kept(res: dict, reserve: int) -> None:
    faults = res["summary"]["faults"]
    assert faults["stack_size_bytes"] == reserve
    # The high-water mark is the deepest overwritten word: the bottom word intact and
    # STACK_SPARE below it untouched, or the reserve is too small.
    assert faults["stack_high_water_bytes"] <= reserve - STACK_SPARE, faults


def test_rhc_keeps_the_stack_reserve(small_rhc15, stack_reserve):
    _assert_stack_kept(small_rhc15, stack_reserve)


@pytest.mark.parametrize("settings", [
    dict(controller="rhc", rate_hz=30.0, horizon=40, duration_s=3.0),
    dict(controller="lqr", rate_hz=10.0, duration_s=3.0),
    dict(controller="ik", rate_hz=10.0, duration_s=3.0),
], ids=["rhc-N40-30Hz", "lqr", "ik"])
def test_every_controller_keeps_the_stack_reserve(small_elf, stack_reserve, settings):
    res = run_on(small_elf, **settings)
    assert res["summary"]["deadline_misses"] == 0
    _assert_stack_kept(res, stack_reserve)


@pytest.mark.parametrize("controller,name", [(proto.Controller.FULL_FF, "full-ff"),
                                             (proto.Controller.FULL_FB, "full-fb")])
def test_left_out_controllers_are_refused_by_name(small_elf, controller, name):
    # A plan of 20 steps would fit the capacity: the build itself is the reason.
    plan = dict(rate_hz=10.0, duration_s=2.0, watchdog_s=1.0)
    with board_elf(small_elf), start_qemu_board() as target:
        with pytest.raises(LinkError) as refused:
            target.link.request(configure_message(controller=int(controller), **plan), [proto.Ack])
        message = str(refused.value)
        assert "over_capacity" in message and "controller" in message, message
        assert name in message and "VIRHC_CONTROLLERS=rhc" in message, message
        target.link.request(configure_message(controller=int(proto.Controller.RHC), **plan), [proto.Ack])


@pytest.mark.parametrize("field", ["y_weight", "y_weight_terminal"])
def test_the_left_out_output_cost_is_refused_by_name(small_elf, field):
    with board_elf(small_elf), start_qemu_board() as target:
        with pytest.raises(LinkError) as refused:
            target.link.request(configure_message(**{field: (100.0, 0.0)}), [proto.Ack])
        message = str(refused.value)
        assert "over_capacity" in message and field in message and "VIRHC_OUTPUT_COST=OFF" in message, message
        target.link.request(configure_message(**{field: (0.0, 0.0)}), [proto.Ack])
