"""How a board firmware is sized: the default build, the small RHC-only build, or a horizon capacity asked for.

The default build sizes itself to its board's RAM (runtime/core/capacity.hpp: the horizon
capacity and whether A, B are stored follow from the model's sizes and the board's budget). The
small build (``--small``; runtime/hal/board/small.cmake, small_m4f.cmake on the M4F) keeps ik,
lqr and rhc only, for a 64 KiB part (32 KiB on the M4F). ``--horizon-capacity N`` fixes the
capacity instead; a build whose N steps do not fit its budget fails to compile, naming it.

The choice holds for the process and its children (``VIRHC_BOARD_SIZING``), as the board's does
(:func:`virhc.host.qemu.select_board`); each sizing builds into its own tree. The host
firmware has a host's RAM: it keeps the full capacity (320 steps) with A, B stored.
"""
from __future__ import annotations

import argparse
import os
from dataclasses import dataclass

#: The variable holding this process's sizing: "" (default), "small", "cap=N" or "small,cap=N".
SIZING_ENV = "VIRHC_BOARD_SIZING"


@dataclass(frozen=True)
class Sizing:
    small: bool = False
    horizon_capacity: int | None = None

    def suffix(self) -> str:
        """What a build tree's name carries for this sizing (nothing for the default)."""
        return ("-small" if self.small else "") + (f"-cap{self.horizon_capacity}" if self.horizon_capacity else "")

    def board_cmake(self, board: str) -> dict[str, str]:
        """The variables tools/build-board.sh configures a tree of ``board`` with for this sizing."""
        out = {}
        if self.small:
            out["BOARD_CACHE"] = "runtime/hal/board/" + ("small_m4f.cmake" if board == "m4f" else "small.cmake")
        if self.horizon_capacity:
            out["VIRHC_MAX_HORIZON"] = str(self.horizon_capacity)
        return out

    def encode(self) -> str:
        return ",".join((["small"] if self.small else []) +
                        ([f"cap={self.horizon_capacity}"] if self.horizon_capacity else []))


def get_sizing() -> Sizing:
    """The sizing selected for this process (default: the board's own)."""
    small, cap = False, None
    for part in filter(None, os.environ.get(SIZING_ENV, "").split(",")):
        if part == "small":
            small = True
        elif part.startswith("cap=") and part[4:].isdigit() and int(part[4:]) >= 1:
            cap = int(part[4:])
        else:
            raise ValueError(f"{SIZING_ENV}={os.environ[SIZING_ENV]!r}: expected small and/or cap=N (N >= 1)")
    return Sizing(small, cap)


def select_sizing(small: bool = False, horizon_capacity: int | None = None) -> Sizing:
    """Make this the sizing of every later build of this process (and of its children)."""
    if horizon_capacity is not None and not 1 <= horizon_capacity <= 65535:
        raise ValueError(f"--horizon-capacity {horizon_capacity}: expected 1 to 65535 steps")
    sizing = Sizing(small, horizon_capacity)
    os.environ[SIZING_ENV] = sizing.encode()
    return sizing


def _capacity(text: str) -> int:
    from .arg_types import positive_int

    return positive_int(text, most=65535)  # INFO reports the capacity as a u16


def add_sizing_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--small", action="store_true",
                   help="the small board build: ik, lqr and rhc only, sized for a 64 KiB part (32 KiB on the "
                        "M4F), without the servo and latency models (docs/board.md, Small builds)")
    p.add_argument("--horizon-capacity", type=_capacity, metavar="N",
                   help="steps of horizon the firmware holds (default: what the board's RAM budget fits, up "
                        "to 320; the small build: up to 40); a capacity that does not fit is refused by the build")


def apply_sizing_arguments(args) -> Sizing:
    return select_sizing(getattr(args, "small", False), getattr(args, "horizon_capacity", None))
