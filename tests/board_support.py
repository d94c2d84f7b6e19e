"""What the board tests share: prerequisites, building a board tree, symbols of an ELF."""
from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
BUILD = Path(os.environ.get("VIRHC_BOARD_BUILD_DIR", ROOT / "build-board"))
BOARD_DIR = BUILD / "runtime" / "hal" / "board"
# The Cortex-M4F's tree (VIRHC_BOARD=m4f, QEMU mps2-an386, single precision): `make board-m4f`;
# its small RHC-only build (runtime/hal/board/small_m4f.cmake): `make board-m4f-small`.
M4F_BUILD = Path(os.environ.get("VIRHC_BOARD_M4F_BUILD_DIR", ROOT / "build-board-m4f"))
M4F_BOARD_DIR = M4F_BUILD / "runtime" / "hal" / "board"
M4F_SMALL_BUILD = Path(os.environ.get("VIRHC_BOARD_M4F_SMALL_BUILD_DIR", ROOT / "build-board-m4f-small"))
# Each tree: its directory, then what build-board.sh is given to configure it.
TREES = {
    "m7": (BUILD, {"VIRHC_BOARD": "m7"}),
    "m4f": (M4F_BUILD, {"VIRHC_BOARD": "m4f", "VIRHC_REAL": "float"}),
    "m4f-small": (M4F_SMALL_BUILD, {"VIRHC_BOARD": "m4f", "VIRHC_REAL": "float",
                                    "BOARD_CACHE": "runtime/hal/board/small_m4f.cmake"}),
}
# Per board, as cmake/arm-none-eabi.cmake compiles for it: the multilib its libraries come from.
BOARD_CPU_FLAGS = {
    "m7": ["-mcpu=cortex-m7", "-mthumb", "-mfpu=fpv5-d16", "-mfloat-abi=hard"],
    "m4f": ["-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard"],
}
FORBIDDEN = {"malloc", "_malloc_r", "calloc", "_calloc_r", "realloc", "_realloc_r", "free", "_free_r",
             "_sbrk", "_sbrk_r", "__cxa_throw", "__cxa_allocate_exception"}

# tool -> Debian package that provides it
TOOLS = {
    "cmake": "cmake",
    "arm-none-eabi-gcc": "gcc-arm-none-eabi",
    "arm-none-eabi-g++": "gcc-arm-none-eabi",
    "arm-none-eabi-nm": "binutils-arm-none-eabi",
    "arm-none-eabi-size": "binutils-arm-none-eabi",
    "qemu-system-arm": "qemu-system-arm",
}


def missing_prerequisite(board: str = "m7") -> str | None:
    """Why the tests of ``board`` cannot run here, or None."""
    for tool, package in TOOLS.items():
        if shutil.which(tool) is None:
            return f"{tool} not found (Debian package {package}; see tools/ensure-board-deps.sh)"
    for compiler, lib, package in (("arm-none-eabi-gcc", "libc_nano.a", "libnewlib-arm-none-eabi"),
                                   ("arm-none-eabi-g++", "libstdc++_nano.a", "libstdc++-arm-none-eabi-newlib")):
        found = subprocess.run([compiler, *BOARD_CPU_FLAGS[board], f"-print-file-name={lib}"],
                               capture_output=True, text=True).stdout.strip()
        if not os.path.isabs(found):
            return f"{lib} not found for the {board} board's multilib (Debian package {package})"
    return None


def build_board(*targets: str, board: str = "m7") -> str:
    """Build ``targets`` of ``board``'s tree (:data:`TREES`: m7, m4f, m4f-small); skip the test
    when it cannot be built here."""
    reason = missing_prerequisite(board.split("-")[0])
    if reason:
        pytest.skip(reason)
    # The board and precision always given: build-board.sh then refuses a tree configured otherwise.
    tree, settings = TREES[board]
    env = dict(os.environ, BOARD_BUILD=str(tree), **settings)
    proc = subprocess.run([str(ROOT / "tools" / "build-board.sh"), *targets], cwd=ROOT, env=env,
                          capture_output=True, text=True)
    if proc.returncode != 0:
        pytest.fail(f"board build failed:\n{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}")
    return proc.stdout


def nm(elf: Path) -> list[tuple[int | None, int | None, str, str]]:
    """(address, size, type, name) of every symbol in ``elf``."""
    out = subprocess.run(["arm-none-eabi-nm", "-S", str(elf)], check=True, capture_output=True,
                         text=True).stdout
    symbols = []
    for line in out.splitlines():
        parts = line.split()
        if len(parts) == 4:
            symbols.append((int(parts[0], 16), int(parts[1], 16), parts[2], parts[3]))
        elif len(parts) == 3:
            symbols.append((int(parts[0], 16), None, parts[1], parts[2]))
        elif len(parts) == 2:
            symbols.append((None, None, parts[0], parts[1]))
    return symbols


def forbidden_symbols(elf: Path) -> list[str]:
    defined = {name for _, _, kind, name in nm(elf) if kind not in ("U", "w", "v")}
    return sorted(n for n in defined if n in FORBIDDEN or n.startswith(("_Znw", "_Zna")))


def run_on_host_and_board(model, settings, discretization: str = "vi") -> dict:
    """One closed loop of ``model`` on the host firmware and on the emulated board (each built
    into build-<name>[-<map>]/ and build-board-<name>[-<map>]/ when missing): ``{"host": result,
    "qemu": result, "board": the board's figures}``."""
    from virhc.host.model_loop import run_model_loop
    from virhc.host.model_run import board_figures, open_model_target

    out = {}
    for where in ("host", "qemu"):
        target = open_model_target(model, model.name, where, discretization=discretization)
        try:
            out[where] = run_model_loop(model, target.link, settings, info=target.info)
            if target.board is not None:
                out["board"] = board_figures(out[where], target.board.elf)
        finally:
            target.close()
    return out

