"""``virhc build --model NAME|FILE.py``: generate and build a model's firmware, print where it is.

The same builds a run makes when its firmware is missing (:mod:`virhc.host.model_run`), on
their own: for the host (``build-<name>/bin/<name>_fw``), for the emulated board
(``build-board-<name>/.../<name>_fw.elf``, ``--target qemu``), in the repository in a checkout
and under ``$VIRHC_HOME`` (default ``~/.cache/virhc``) in an installed package.
"""
from __future__ import annotations

import argparse
import sys

TARGETS = ("host", "qemu", "inproc")


def add_arguments(p: argparse.ArgumentParser) -> None:
    from virhc.codegen.discretizations import DISCRETIZATIONS

    from .board_sizing import add_sizing_arguments
    from .qemu import BOARDS, DEFAULT_BOARD, BoardAction

    p.add_argument("--model", default="crane", metavar="NAME|FILE.py",
                   help="a shipped model (crane, pendcart, crane3d, cartpole) or the path of a model file "
                        "(MODEL = MechanicalModel(...)); default crane")
    p.add_argument("--target", choices=TARGETS, action="append",
                   help="host (the POSIX firmware, default), qemu (the emulated Cortex-M7's ELF; needs "
                        "arm-none-eabi-gcc) and/or inproc (the core's Python module: virhc.simulate(target="
                        "'inproc')); repeatable")
    p.add_argument("--discretization", choices=DISCRETIZATIONS, default="vi",
                   help="the discrete map the firmware steps with (default vi)")
    p.add_argument("--board", choices=list(BOARDS), default=DEFAULT_BOARD, action=BoardAction,
                   help="the board of --target qemu: m7 (Cortex-M7, double) or m4f (Cortex-M4F, float)")
    add_sizing_arguments(p)


def cmd_build(args) -> int:
    from virhc.models import get_model

    from .board_sizing import apply_sizing_arguments
    from .core_binding import BUNDLED_MODULES
    from .model_run import ensure_board_firmware, ensure_core_module, ensure_host_firmware

    try:
        model = get_model(args.model)
    except KeyError as err:
        raise ValueError(err.args[0]) from None
    sizing = apply_sizing_arguments(args)
    targets = args.target or (["qemu"] if sizing.suffix() else ["host"])
    if sizing.suffix() and targets != ["qemu"]:
        raise ValueError("--small and --horizon-capacity size a board's firmware: build it with --target qemu alone")
    for target in targets:
        print(f"building {model.name} ({args.discretization}) for {target} ...", file=sys.stderr, flush=True)
        if target == "inproc":
            build = ensure_core_module(model, args.model, args.discretization)
            print(BUNDLED_MODULES if build is None else build / "python")
            continue
        ensure = ensure_host_firmware if target == "host" else ensure_board_firmware
        print(ensure(model, args.model, args.discretization))
    return 0
