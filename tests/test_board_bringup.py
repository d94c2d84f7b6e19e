"""Board bring-up: build the arm-none-eabi tree, check the ELF, boot board_selftest.elf
under QEMU mps2-an500 and exercise the HAL (UART, clock, stack painting, fault path).

Skipped, naming what is missing, when the cross toolchain, QEMU or pyserial is absent.
"""
from __future__ import annotations

import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

pytestmark = pytest.mark.board

from board_support import BOARD_DIR, build_board, forbidden_symbols, nm as _nm

SELFTEST_ELF = BOARD_DIR / "board_selftest.elf"
REGION = 4 * 1024 * 1024


@pytest.fixture(scope="module")
def selftest_elf() -> Path:
    """Build the board tree with tools/build-board.sh; returns board_selftest.elf."""
    # Only the selftest: the bring-up must not depend on the rest of the board tree.
    out = build_board("board_selftest")
    assert f"board firmware: {SELFTEST_ELF.resolve()}" in out
    return SELFTEST_ELF


def test_elf_exists(selftest_elf):
    assert selftest_elf.is_file()
    assert selftest_elf.read_bytes()[:4] == b"\x7fELF"


def test_no_heap_or_exception_symbols(selftest_elf):
    bad = forbidden_symbols(selftest_elf)
    assert not bad, f"forbidden symbols in {selftest_elf.name}: {bad}"
    defined = {name for _, _, kind, name in _nm(selftest_elf) if kind not in ("U", "w", "v")}
    assert "Reset_Handler" in defined and "virhc_board_vectors" in defined


def _size(elf: Path) -> tuple[int, int, int, dict[str, int]]:
    berkeley = subprocess.run(["arm-none-eabi-size", str(elf)], check=True, capture_output=True,
                              text=True).stdout.splitlines()[1].split()
    sysv = subprocess.run(["arm-none-eabi-size", "-A", "-d", str(elf)], check=True,
                          capture_output=True, text=True).stdout
    sections = {m.group(1): int(m.group(2)) for m in re.finditer(r"^(\.\S+)\s+(\d+)\s+\d+", sysv, re.M)}
    return int(berkeley[0]), int(berkeley[1]), int(berkeley[2]), sections


def test_size_report_is_sane(selftest_elf):
    text, data, bss, sections = _size(selftest_elf)
    assert text > 1000
    assert text + data <= REGION, "code + .data image exceed the 4 MiB SSRAM1"
    ram = data + bss - sections.get(".psram_bss", 0)
    assert ram <= REGION, "RAM use exceeds the 4 MiB SSRAM2/3"
    assert sections[".stack"] == 65536
    symbols = {name: addr for addr, _, _, name in _nm(selftest_elf)}
    assert symbols["virhc_board_vectors"] == 0
    assert symbols["__stack_bottom"] == 0x20000000
    assert symbols["__stack_top"] - symbols["__stack_bottom"] == sections[".stack"]


# ---- on the emulated board ---------------------------------------------------------------

class Console:
    """Line requests to board_selftest over its UART."""

    def __init__(self, port):
        self.port = port

    def ask(self, line: str) -> str:
        self.port.write(line.encode() + b"\n")
        reply = self.port.readline()
        assert reply.endswith(b"\r\n"), f"no complete reply to {line!r}: {reply!r}"
        return reply.decode().strip()


@pytest.fixture(scope="module")
def console(selftest_elf):
    from virhc.host.qemu import QemuBoard

    with QemuBoard(selftest_elf) as board:
        port = board.open_serial(timeout=10.0)
        try:
            yield Console(port)
        finally:
            port.close()


def test_ping(console):
    assert console.ask("ping") == "pong"
    assert console.ask("nonsense").startswith("err")


def test_time_increases_and_follows_host_while_idle(console):
    t0 = int(console.ask("time"))
    t1 = int(console.ask("time"))
    assert t1 > t0
    host0 = time.monotonic()
    time.sleep(0.2)
    t2 = int(console.ask("time"))
    host_us = (time.monotonic() - host0) * 1e6
    # While it sleeps in WFI the board's clock follows host time (icount sleep=on).
    assert 0.5 * host_us < t2 - t1 < 5.0 * host_us


def test_idle_wakes_on_timeout(console):
    host0 = time.monotonic()
    elapsed = int(console.ask("idle 30000"))
    host_s = time.monotonic() - host0
    assert 30000 <= elapsed < 130000
    assert host_s > 0.02


def _spin(console, n: int) -> tuple[int, str]:
    us, checksum = console.ask(f"spin {n}").split()
    return int(us), checksum


def test_spin_is_deterministic_and_scales(console):
    from virhc.host.qemu import instructions_from_us

    n = 200
    first = _spin(console, n)
    console.ask("ping")  # different host timing before the second run
    time.sleep(0.013)
    second = _spin(console, n)
    assert first == second, "icount: the same work must take the same board time"
    double, _ = _spin(console, 2 * n)
    assert 1.9 < double / first[0] < 2.1
    # About 5,000 instructions per round (8x8 product, 8x8 LLT, 32 multiply-adds).
    per_round = instructions_from_us(double - first[0]) / n
    assert 1000 < per_round < 50000


def test_stack_high_water(console):
    _spin(console, 1)  # Eigen temporaries on the stack
    high, size = map(int, console.ask("stack").split())
    assert size == 65536
    assert 0 < high < size


def test_rx_backpressure_loses_nothing(console):
    # 2,000 bytes arrive while the board is busy: more than the 1 KiB RX ring holds.
    count = 400
    console.port.write(b"spin 3000\n" + b"ping\n" * count)
    assert len(console.port.readline().split()) == 2
    replies = [console.port.readline() for _ in range(count)]
    assert replies == [b"pong\r\n"] * count


def test_fault_is_reported(selftest_elf):
    from virhc.host.qemu import QemuBoard

    divide = next((addr, size) for addr, size, _, name in _nm(selftest_elf)
                  if name == "virhc_selftest_divide")
    with QemuBoard(selftest_elf) as board:
        port = board.open_serial(timeout=5.0)
        try:
            assert Console(port).ask("ping") == "pong"
            port.write(b"fault\n")
            deadline = time.monotonic() + 10.0
            line = b""
            while not line.startswith(b"FAULT") and time.monotonic() < deadline:
                line = port.readline().strip()
        finally:
            port.close()
    text = line.decode()
    assert text.startswith("FAULT UsageFault: DIVBYZERO pc=0x"), text
    pc = int(re.search(r"pc=0x([0-9a-f]{8})", text).group(1), 16)
    assert divide[0] <= pc < divide[0] + divide[1], f"pc {pc:#x} not in virhc_selftest_divide"
    assert re.search(r"lr=0x[0-9a-f]{8} xpsr=0x[0-9a-f]{8}$", text)
