"""The emulated board: QEMU ``-M mps2-an500`` (Cortex-M7 with FPv5-D16) running a firmware
ELF, its UART0 on a loopback TCP socket.

Board time is instruction time: QEMU runs with ``-icount shift=ICOUNT_SHIFT``, so every
executed instruction advances the board's clocks by ``2**ICOUNT_SHIFT`` ns, whatever the
host's speed. With ``ICOUNT_SHIFT = 2`` that is 4 ns per instruction, i.e. the board
stands for a Cortex-M7 executing **250 million instructions per second** (e.g. one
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

import os
import shutil
import socket
import subprocess
import tempfile
import time
from pathlib import Path

from .processes import stop_process

#: ``-icount shift=N``: one instruction advances board time by 2**N ns (2 -> 250 MIPS).
ICOUNT_SHIFT = 2

QEMU_BINARY = "qemu-system-arm"
QEMU_DEBIAN_PACKAGE = "qemu-system-arm"
MACHINE = "mps2-an500"


class QemuError(RuntimeError):
    """QEMU is missing, did not start, or exited early."""


def instructions_per_second(shift: int = ICOUNT_SHIFT) -> float:
    """Instructions per second of board time that ``-icount shift=shift`` stands for."""
    return 1e9 / (1 << shift)


def instructions_from_us(us: float, shift: int = ICOUNT_SHIFT) -> int:
    """Instructions the board executes in ``us`` microseconds of board time."""
    return round(us * 1000.0 / (1 << shift))


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class QemuBoard:
    """A QEMU mps2-an500 running ``elf``; UART0 is the TCP server at :attr:`url`.

    ``start()`` (or entering the context) launches QEMU and returns once its socket
    accepts connections; ``stop()`` (or leaving the context) ends it. Output the board
    sends while no client is connected is lost (``wait=off``), so connect with
    :meth:`open_serial` before sending requests.
    """

    def __init__(self, elf: str | os.PathLike, icount_shift: int = ICOUNT_SHIFT,
                 extra_args: tuple[str, ...] = (), startup_timeout: float = 10.0):
        self.elf = Path(elf)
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
        return [QEMU_BINARY, "-M", MACHINE, "-kernel", str(self.elf),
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
            raise FileNotFoundError(f"firmware ELF {self.elf} not found: build it with tools/build-board.sh")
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
