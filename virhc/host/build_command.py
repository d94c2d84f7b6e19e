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

    p.add_argument("--model", default="crane", metavar="NAME|FILE.py",
                   help="a shipped model (crane, pendcart, crane3d, cartpole) or the path of a model file "
                        "(MODEL = MechanicalModel(...)); default crane")
    p.add_argument("--target", choices=TARGETS, action="append",
                   help="host (the POSIX firmware, default), qemu (the emulated Cortex-M7's ELF; needs "
                        "arm-none-eabi-gcc) and/or inproc (the core's Python module: virhc.simulate(target="
                        "'inproc')); repeatable")
    p.add_argument("--discretization", choices=DISCRETIZATIONS, default="vi",
                   help="the discrete map the firmware steps with (default vi)")


def cmd_build(args) -> int:
    from virhc.models import get_model

    from .core_binding import BUNDLED_MODULES
    from .model_run import ensure_board_firmware, ensure_core_module, ensure_host_firmware

    try:
        model = get_model(args.model)
    except KeyError as err:
        raise ValueError(err.args[0]) from None
    for target in args.target or ["host"]:
        print(f"building {model.name} ({args.discretization}) for {target} ...", file=sys.stderr, flush=True)
        if target == "inproc":
            build = ensure_core_module(model, args.model, args.discretization)
            print(BUNDLED_MODULES if build is None else build / "python")
            continue
        ensure = ensure_host_firmware if target == "host" else ensure_board_firmware
        print(ensure(model, args.model, args.discretization))
    return 0
