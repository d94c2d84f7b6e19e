"""Start a target and open its link: the host firmware on a pty, the emulated board
through QEMU's TCP socket, or any pyserial URL / device path (a real board).

Every process started here is ended by its own PID in :meth:`Target.close`.
"""
from __future__ import annotations

import os
import select
import subprocess
from dataclasses import dataclass
from pathlib import Path

from . import protocol as proto
from .link import FaultInjection, Link, LinkError, ProcessWatch, open_port
from .processes import stop_process

from ..paths import BUNDLED_BIN, WORK_ROOT, bundled


def firmware_path() -> Path:
    """The host firmware binary (``make build`` prints it); VIRHC_FIRMWARE overrides."""
    env = os.environ.get("VIRHC_FIRMWARE")
    if env:
        return Path(env)
    built = Path(os.environ.get("VIRHC_BUILD_DIR", WORK_ROOT / "build")) / "bin" / "crane_fw"
    return bundled("crane_fw", BUNDLED_BIN, built.is_file()) or built


# Per board: the variable naming the crane's ELF, the one naming its build tree, the default tree.
_BOARD_ELF_ENV = {
    "m7": ("VIRHC_BOARD_ELF", "VIRHC_BOARD_BUILD_DIR", "build-board"),
    "m4f": ("VIRHC_BOARD_M4F_ELF", "VIRHC_BOARD_M4F_BUILD_DIR", "build-board-m4f"),
}


# The small build's tree of the crane (``make board-small``, ``make board-m4f-small``).
_SMALL_BUILD_ENV = {"m7": "VIRHC_BOARD_SMALL_BUILD_DIR", "m4f": "VIRHC_BOARD_M4F_SMALL_BUILD_DIR"}


def board_build_dir(board: str | None = None) -> Path:
    """The crane's board build tree for ``board`` (None: the selected one) and the selected sizing
    (:mod:`virhc.host.board_sizing`): VIRHC_BOARD_BUILD_DIR or build-board/ (m7),
    VIRHC_BOARD_M4F_BUILD_DIR or build-board-m4f/ (m4f); the small build's
    VIRHC_BOARD_SMALL_BUILD_DIR or build-board-small/ (m4f: ..._M4F_SMALL_... and -m4f-small/)."""
    from .board_sizing import get_sizing
    from .qemu import get_board

    name = get_board(board).name
    _, build_env, default = _BOARD_ELF_ENV[name]
    sizing = get_sizing()
    if sizing.small and not sizing.horizon_capacity:
        build_env = _SMALL_BUILD_ENV[name]
    elif sizing.suffix():
        build_env = None
    found = os.environ.get(build_env) if build_env else None
    return Path(found) if found else WORK_ROOT / f"{default}{sizing.suffix()}"


def board_elf_path(board: str | None = None) -> Path:
    """The crane's board firmware ELF for ``board`` (None: the selected one, host.qemu.get_board).

    m7: ``make board``'s (VIRHC_BOARD_ELF, else VIRHC_BOARD_BUILD_DIR, default build-board/);
    m4f: ``make board-m4f``'s (VIRHC_BOARD_M4F_ELF, else VIRHC_BOARD_M4F_BUILD_DIR, default
    build-board-m4f/). Separate variables, so that pointing one board at an ELF leaves the other's alone.
    """
    from .qemu import get_board

    from .board_sizing import get_sizing

    env = os.environ.get(_BOARD_ELF_ENV[get_board(board).name][0])
    if env and not get_sizing().suffix():
        return Path(env)
    return board_build_dir(board) / "runtime" / "hal" / "board" / "crane_fw.elf"


@dataclass
class Target:
    """An open link to a running target, and whatever process backs it."""

    name: str
    link: Link
    info: proto.Info
    process: subprocess.Popen | None = None
    board: object | None = None  # virhc.host.qemu.QemuBoard

    def close(self) -> None:
        try:
            self.link.close()
        finally:
            if self.process is not None:
                stop_process(self.process)
            if self.board is not None:
                self.board.stop()

    def __enter__(self) -> "Target":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _hello(link: Link, timeout: float) -> proto.Info:
    """HELLO -> INFO of the crane's firmware, checked against the crane's description."""
    from virhc.models import CRANE

    from .model_loop import check_info

    info = link.request(proto.Hello(), [proto.Info], timeout=timeout)
    check_info(info, CRANE)
    return info


def start_on_pty(exe: Path, hello, faults: FaultInjection | None = None, codec=None,
                 timeout: float = 10.0) -> Target:
    """Start a host build ``exe`` of a firmware on a pty, open its link (with ``codec``, default
    the crane's) and check it with ``hello(link, timeout) -> INFO``."""
    # --pty makes the firmware exit when this process is gone (even if it is SIGKILLed and
    # cannot clean up): nobody else knows the pty's path.
    proc = subprocess.Popen([str(exe), "--pty"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        ready, _, _ = select.select([proc.stdout], [], [], timeout)
        line = proc.stdout.readline() if ready else ""
        if not line.startswith("PTY "):
            raise LinkError(f"{exe} did not announce its pty (got {line!r}, stderr {proc.stderr.read() if proc.poll() is not None else ''!r})")
        link = Link(open_port(line.split()[1]), faults, ProcessWatch(Path(exe).name, proc), codec=codec)
        return Target("host", link, hello(link, timeout), process=proc)
    except BaseException:
        stop_process(proc)
        raise


def start_host_firmware(faults: FaultInjection | None = None, timeout: float = 10.0) -> Target:
    exe = firmware_path()
    if not exe.is_file():
        raise FileNotFoundError(f"host firmware {exe} not found: build it with `make build`")
    return start_on_pty(exe, _hello, faults, timeout=timeout)


def start_qemu_board(faults: FaultInjection | None = None, timeout: float = 30.0,
                     board_name: str | None = None) -> Target:
    """The crane's firmware on the emulated ``board_name`` (None: the selected board)."""
    from .qemu import QemuBoard

    board = QemuBoard(board_elf_path(board_name), board=board_name)
    try:
        board.start()
        link = Link(board.open_serial(timeout=0.05), faults, ProcessWatch("QEMU", board.process))
        return Target("qemu", link, _hello(link, timeout), board=board)
    except BaseException:
        board.stop()
        raise


def connect(url: str, faults: FaultInjection | None = None, timeout: float = 5.0) -> Target:
    link = Link(open_port(url), faults)
    try:
        return Target(url, link, _hello(link, timeout))
    except BaseException:
        link.close()
        raise


def open_target(spec: str, faults: FaultInjection | None = None) -> Target:
    """``host``, ``inproc`` (the firmware in this process, virhc/host/inproc.py), ``qemu`` (the selected
    board, host.qemu.get_board), or a pyserial URL / device path."""
    if spec == "host":
        return start_host_firmware(faults)
    if spec == "inproc":
        from .inproc import start_in_process

        return start_in_process(faults=faults)
    if spec == "qemu":
        return start_qemu_board(faults)
    return connect(spec, faults)
