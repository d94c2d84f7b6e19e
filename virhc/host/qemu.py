"""The emulated boards: QEMU ``-M mps2-an500`` (board ``m7``: Cortex-M7 with FPv5-D16, the
default) or ``-M mps2-an386`` (board ``m4f``: Cortex-M4F with FPv4-SP-D16, whose firmware
computes in single precision on that FPU) running a firmware ELF, its UART0 on a loopback TCP
socket.

Which board: :class:`QemuBoard`'s ``board`` argument, else the one selected for the process
(``VIRHC_QEMU_BOARD``, which ``--board`` on the CLI sets; default ``m7``). Firmware built
for one board is refused on the other (:func:`firmware_board` reads the identity line the
board build puts in the ELF).

Board time is instruction time: QEMU runs with ``-icount shift=ICOUNT_SHIFT``, so every
executed instruction advances the board's clocks by ``2**ICOUNT_SHIFT`` ns, whatever the
host's speed. With ``ICOUNT_SHIFT = 2`` that is 4 ns per instruction, i.e. the board
stands for a core executing **250 million instructions per second** (e.g. one
clocked at about 250 MHz that retires about one instruction per cycle on average; QEMU
counts every instruction as one, whatever its real cycle count). Time budgets measured on
the board with ``now_us()`` are budgets at that rate; :func:`instructions_from_us` turns
them back into instruction counts. Instruction counts are deterministic across runs; while
the board sleeps (WFI) its time follows host time (``sleep=on``, QEMU's default).

Usage::

    with QemuBoard("build-board/runtime/hal/board/board_selftest.elf") as board:
        port = board.open_serial(timeout=1.0)
        port.write(b"ping\\n")
        print(port.readline())

Every QEMU started here is ended by its own PID in :meth:`QemuBoard.stop`.
"""
from __future__ import annotations

import argparse
import os
import re
import shutil
import socket
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from .processes import stop_process

#: ``-icount shift=N``: one instruction advances board time by 2**N ns (2 -> 250 MIPS).
ICOUNT_SHIFT = 2

QEMU_BINARY = "qemu-system-arm"
QEMU_DEBIAN_PACKAGE = "qemu-system-arm"


@dataclass(frozen=True)
class Board:
    """An emulated board: the ``VIRHC_BOARD`` its firmware is built with and the QEMU machine."""

    name: str
    machine: str
    build_hint: str  # how its crane firmware is built


#: The boards, by the name their build gives them (cmake/arm-none-eabi.cmake VIRHC_BOARD).
BOARDS = {
    "m7": Board("m7", "mps2-an500", "make board"),  # Cortex-M7, double-precision FPU (FPv5-D16)
    "m4f": Board("m4f", "mps2-an386", "make board-m4f"),  # Cortex-M4F, FPv4-SP-D16: its builds are float
}
DEFAULT_BOARD = "m7"
#: Environment variable holding the board selected for this process (and its children).
#: Not VIRHC_BOARD: tools/build-board.sh passes that one to CMake when it configures a tree.
BOARD_ENV = "VIRHC_QEMU_BOARD"


class QemuError(RuntimeError):
    """QEMU is missing, did not start, or exited early."""


def instructions_per_second(shift: int = ICOUNT_SHIFT) -> float:
    """Instructions per second of board time that ``-icount shift=shift`` stands for."""
    return 1e9 / (1 << shift)


def instructions_from_us(us: float, shift: int = ICOUNT_SHIFT) -> int:
    """Instructions the board executes in ``us`` microseconds of board time."""
    return round(us * 1000.0 / (1 << shift))


def get_board(name: str | None = None) -> Board:
    """The board called ``name``, or with None the one selected (``VIRHC_QEMU_BOARD``, default m7)."""
    if name is None:
        name = os.environ.get(BOARD_ENV) or DEFAULT_BOARD
    try:
        return BOARDS[name]
    except KeyError:
        raise ValueError(f"unknown board {name!r}: expected one of {', '.join(BOARDS)}") from None


def select_board(name: str) -> Board:
    """Make ``name`` the board of every later QEMU run of this process (and of its children)."""
    board = get_board(name)
    os.environ[BOARD_ENV] = board.name
    return board


class BoardAction(argparse.Action):
    """``--board m7|m4f``: selects the board when the flag is given (the default needs nothing)."""

    def __call__(self, parser, namespace, values, option_string=None):
        select_board(values)
        setattr(namespace, self.dest, values)


_IDENTITY = re.compile(rb"virhc-board ([0-9a-z]+) machine ([0-9a-z-]+)(?: real ([a-z]+))?\n")


def firmware_board(elf: str | os.PathLike) -> str:
    """The board ``elf`` was built for, from its identity line (runtime/hal/board/startup.cpp).

    Images built before the line existed were all the Cortex-M7's: without one, ``m7``.
    """
    found = _IDENTITY.search(Path(elf).read_bytes())
    return found.group(1).decode() if found else DEFAULT_BOARD


def firmware_precision(elf: str | os.PathLike) -> str:
    """The floating-point type ``elf``'s control core computes in (``double`` or ``float``,
    CMake VIRHC_REAL), from its identity line; images without it are double."""
    found = _IDENTITY.search(Path(elf).read_bytes())
    return found.group(3).decode() if found and found.group(3) else "double"


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class QemuBoard:
    """A QEMU of ``board`` (m7: mps2-an500, m4f: mps2-an386; None: the selected one)
    running ``elf``; UART0 is the TCP server at :attr:`url`.

    ``start()`` (or entering the context) launches QEMU and returns once its socket
    accepts connections; ``stop()`` (or leaving the context) ends it. Output the board
    sends while no client is connected is lost (``wait=off``), so connect with
    :meth:`open_serial` before sending requests.
    """

    def __init__(self, elf: str | os.PathLike, icount_shift: int = ICOUNT_SHIFT,
                 extra_args: tuple[str, ...] = (), startup_timeout: float = 10.0,
                 board: str | None = None):
        self.elf = Path(elf)
        self.board = get_board(board)
        self.icount_shift = icount_shift
        self.extra_args = tuple(extra_args)
        self.startup_timeout = startup_timeout
        self.port: int | None = None
        self._proc: subprocess.Popen | None = None
        self._stderr = None

    # -- properties -------------------------------------------------------------------
    @property
    def url(self) -> str:
        """pyserial URL of UART0, ``socket://127.0.0.1:<port>``."""
        if self.port is None:
            raise QemuError("QEMU is not running: call start() first")
        return f"socket://127.0.0.1:{self.port}"

    @property
    def pid(self) -> int | None:
        """PID of the QEMU process, or None when not started."""
        return self._proc.pid if self._proc is not None else None

    @property
    def process(self) -> subprocess.Popen | None:
        """The QEMU process (the link watches it to name QEMU's exit), or None when not started."""
        return self._proc

    @property
    def running(self) -> bool:
        return self._proc is not None and self._proc.poll() is None

    def command(self, port: int) -> list[str]:
        """The QEMU command line for UART0 on TCP ``port``.

        ``-display none -monitor none`` rather than ``-nographic``, which would also put
        a serial port on stdio and clash with ``-serial chardev:u0``.
        """
        return [QEMU_BINARY, "-M", self.board.machine, "-kernel", str(self.elf),
                "-icount", f"shift={self.icount_shift}",
                "-chardev", f"socket,id=u0,host=127.0.0.1,port={port},server=on,wait=off,nodelay=on",
                "-serial", "chardev:u0", "-display", "none", "-monitor", "none",
                *self.extra_args]

    # -- lifecycle --------------------------------------------------------------------
    def start(self) -> "QemuBoard":
        if self.running:
            return self
        if shutil.which(QEMU_BINARY) is None:
            raise QemuError(f"{QEMU_BINARY} not found: install the Debian package "
                            f"{QEMU_DEBIAN_PACKAGE} (tools/ensure-board-deps.sh)")
        if not self.elf.is_file():
            raise FileNotFoundError(f"firmware ELF {self.elf} not found: build it with tools/build-board.sh "
                                    f"({self.board.build_hint} for the crane)")
        built_for = firmware_board(self.elf)
        if built_for != self.board.name:
            # The M7's image faults on the M4F's first double instruction; the M4F's would run
            # on the M7 but count another core's instructions. Neither is what was asked for.
            raise QemuError(f"{self.elf} is firmware for board {built_for}, not {self.board.name} "
                            f"({self.board.machine}): build it for {self.board.name} "
                            f"({self.board.build_hint} for the crane) or run it with board {built_for}")
        last_error = ""
        for _attempt in range(3):  # the free port may be taken between probe and bind
            port = _free_port()
            self._stderr = tempfile.TemporaryFile()
            self._proc = subprocess.Popen(self.command(port), stdin=subprocess.DEVNULL,
                                          stdout=subprocess.DEVNULL, stderr=self._stderr)
            self.port = port
            try:
                self._wait_for_socket()
                return self
            except QemuError as exc:
                last_error = str(exc)
                self.stop()
                if "in use" not in last_error:
                    break
        raise QemuError(last_error)

    def _read_stderr(self) -> str:
        if self._stderr is None:
            return ""
        self._stderr.seek(0)
        return self._stderr.read().decode(errors="replace").strip()

    def _wait_for_socket(self) -> None:
        deadline = time.monotonic() + self.startup_timeout
        while True:
            if self._proc.poll() is not None:
                raise QemuError(f"{QEMU_BINARY} exited early with status {self._proc.returncode}: "
                                f"{self._read_stderr() or '(no stderr)'}")
            try:
                # A probe connection; QEMU's server takes the next client after it closes.
                with socket.create_connection(("127.0.0.1", self.port), timeout=0.2):
                    return
            except OSError:
                pass
            if time.monotonic() > deadline:
                raise QemuError(f"{QEMU_BINARY} did not open 127.0.0.1:{self.port} within "
                                f"{self.startup_timeout:.0f} s: {self._read_stderr()}")
            time.sleep(0.02)

    def open_serial(self, timeout: float | None = 1.0):
        """A pyserial port on UART0 with TCP_NODELAY set (without it replies wait ~40 ms)."""
        import serial

        port = serial.serial_for_url(self.url, timeout=timeout)
        sock = getattr(port, "_socket", None)
        if sock is not None:
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        return port

    def stop(self, timeout: float = 3.0) -> None:
        """End QEMU by its PID: SIGTERM, then SIGKILL if it has not exited after ``timeout``."""
        proc, self._proc = self._proc, None
        if proc is not None:
            stop_process(proc, timeout)
        if self._stderr is not None:
            self._stderr.close()
            self._stderr = None

    def __enter__(self) -> "QemuBoard":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    def __del__(self):  # last resort; stop() is the way
        try:
            self.stop(timeout=1.0)
        except Exception:
            pass
