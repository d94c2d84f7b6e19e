"""The crane's firmware on the emulated Cortex-M4F (VIRHC_BOARD=m4f, QEMU mps2-an386), in single
precision (VIRHC_REAL=float), the type of the M4F's FPU.

Built into VIRHC_BOARD_M4F_BUILD_DIR (default build-board-m4f/, `make board-m4f`); the small
RHC-only build into VIRHC_BOARD_M4F_SMALL_BUILD_DIR (`make board-m4f-small`). The HAL is the
M7's (the same CMSDK UART, timers and FPGAIO counter); what differs is the CPU flags, the
linker script and the QEMU machine (docs/board.md). Board time is instruction time here too
(-icount), so the figures checked below are properties of the binary, not of this machine: the
same count on every run, no more instructions per step in float than the M7 needs in double,
tracking within 1 mm of the M7's double, and a closed loop whose commands stay finite and within
the crane's limits. The counts themselves are reported (record_property, and printed:
`pytest -s`). The first tests need neither toolchain nor QEMU: how the host picks the board.
"""
from __future__ import annotations

import contextlib
from pathlib import Path

import numpy as np
import pytest

from board_support import BOARD_DIR, M4F_BOARD_DIR, M4F_SMALL_BUILD, build_board, forbidden_symbols, nm
from virhc.host import protocol as proto
from virhc.host.board_figures import elf_sizes
from virhc.host.experiment import run_one
from virhc.host.qemu import BOARD_ENV, QemuBoard, QemuError, firmware_board, firmware_precision
from virhc.host.settings import RunSettings
from virhc.host.targets import board_elf_path, start_qemu_board

needs_board = pytest.mark.board  # the tests that build firmware and run QEMU

M4F_ELF = M4F_BOARD_DIR / "crane_fw.elf"
M4F_SELFTEST = M4F_BOARD_DIR / "board_selftest.elf"
M7_ELF = BOARD_DIR / "crane_fw.elf"
MIB = 1 << 20
# What mps2_an386.ld gives the image: 4 MiB of code at 0, 4 MiB of RAM at 0x20000000.
CODE_BYTES = RAM_BYTES = 4 * MIB
# N = 15 at 10 Hz for 3 s: 30 windows, enough to leave the cold start behind (about 1.5 s of
# wall time per run on the M4F here).
RHC15 = dict(controller="rhc", rate_hz=10.0, horizon=15, duration_s=3.0)


@pytest.fixture(scope="module")
def m4f_elf() -> Path:
    build_board("crane_fw", "board_selftest", board="m4f")
    return M4F_ELF


@contextlib.contextmanager
def on_board(board: str, elf: Path):
    """The host's qemu runs (virhc/host/targets.py) use ``board`` with the crane's ``elf`` meanwhile."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv(BOARD_ENV, board)
        mp.setenv("VIRHC_BOARD_M4F_ELF" if board == "m4f" else "VIRHC_BOARD_ELF", str(elf))
        yield


def run_on(board: str, elf: Path, **settings) -> dict:
    with on_board(board, elf):
        res, _ = run_one(RunSettings(**settings), "qemu", None, progress=False)
    return res


def step_instructions(res: dict) -> dict:
    return res["summary"]["board"]["instructions_per_step"]


@pytest.fixture(scope="module")
def m4f_rhc(m4f_elf) -> dict:
    return run_on("m4f", m4f_elf, **RHC15)


# ---- choosing the board (host only) --------------------------------------------------------

def test_the_board_flag_selects_machine_and_firmware(monkeypatch, tmp_path):
    from virhc.host.cli import parser

    # setenv, then delenv: monkeypatch restores only what it has recorded, and delenv of an
    # unset variable records nothing; the flag below must not outlive the test.
    monkeypatch.setenv(BOARD_ENV, "m7")
    monkeypatch.delenv(BOARD_ENV)
    monkeypatch.delenv("VIRHC_BOARD_M4F_ELF", raising=False)
    monkeypatch.setenv("VIRHC_BOARD_M4F_BUILD_DIR", str(tmp_path / "m4f"))
    # Pointing the M7's runs at an ELF leaves the M4F's alone.
    monkeypatch.setenv("VIRHC_BOARD_ELF", str(tmp_path / "m7.elf"))
    parser().parse_args(["run", "--target", "qemu"])
    assert QemuBoard("fw.elf").command(1)[1:3] == ["-M", "mps2-an500"]  # the default: m7
    assert board_elf_path() == tmp_path / "m7.elf"
    args = parser().parse_args(["run", "--target", "qemu", "--board", "m4f"])
    assert args.board == "m4f"
    assert QemuBoard("fw.elf").command(1)[1:3] == ["-M", "mps2-an386"]
    assert board_elf_path() == tmp_path / "m4f" / "runtime" / "hal" / "board" / "crane_fw.elf"
    assert board_elf_path("m7") == tmp_path / "m7.elf"
    with pytest.raises(SystemExit):
        parser().parse_args(["run", "--board", "m3"])


def test_the_identity_line_names_the_board(tmp_path):
    elf = tmp_path / "fw.elf"
    elf.write_bytes(b"\x7fELF" + b"\0" * 64 + b"virhc-board m4f machine mps2-an386\n\0" + b"\0" * 8)
    assert firmware_board(elf) == "m4f"
    elf.write_bytes(b"\x7fELF" + b"\0" * 64)  # built before the line existed: the M7's
    assert firmware_board(elf) == "m7"


# ---- on the emulated M4F -------------------------------------------------------------------

@needs_board
def test_the_image_is_the_m4f_s_with_no_heap(m4f_elf):
    assert firmware_board(m4f_elf) == "m4f" and firmware_precision(m4f_elf) == "float"
    assert forbidden_symbols(m4f_elf) == []
    symbols = {name: addr for addr, _, _, name in nm(m4f_elf)}
    assert symbols["virhc_board_vectors"] == 0 and symbols["__stack_bottom"] == 0x20000000
    assert symbols["__psram_bss_start"] == 0x21000000  # the AN386's PSRAM (the AN500's is at 0x60000000)
    sizes = elf_sizes(m4f_elf)
    assert 0 < sizes["flash_bytes"] <= CODE_BYTES and 0 < sizes["ram_bytes"] <= RAM_BYTES, sizes
    # Floats halve the optimizer's arrays (the same 320-step capacity as the M7's double image).
    build_board("crane_fw")
    assert firmware_precision(M7_ELF) == "double"
    assert sizes["ram_bytes"] < 0.7 * elf_sizes(M7_ELF)["ram_bytes"]


@needs_board
def test_it_boots_and_answers_info(m4f_elf):
    with on_board("m4f", m4f_elf), start_qemu_board() as target:
        # start_qemu_board checked INFO against the crane's description already.
        assert target.board.board.machine == "mps2-an386"
        info = target.info
        assert info.target == proto.Target.BOARD and info.model_name == "crane"
        assert info.horizon_capacity >= RHC15["horizon"]


@needs_board
def test_another_board_s_image_is_refused(m4f_elf):
    # The M4F's image would run on the M7, counting the wrong core's instructions.
    with pytest.raises(QemuError, match="for board m4f, not m7"):
        QemuBoard(m4f_elf, board="m7").start()


@needs_board
def test_the_shared_hal_works_on_the_m4f(m4f_elf):
    """board_selftest on the AN386: the UART, TIMER1's wake-up, the icount clock, the fault path."""
    with QemuBoard(M4F_SELFTEST, board="m4f") as qemu:
        port = qemu.open_serial(timeout=20.0)
        try:
            def ask(line: str) -> str:
                port.write(line.encode() + b"\n")
                return port.readline().decode().strip()

            assert ask("ping") == "pong"
            assert 20000 <= int(ask("idle 20000")) < 120000  # woken by TIMER1, not by a byte
            assert ask("spin 5") == ask("spin 5")  # the same instructions, the same board time
            port.write(b"fault\n")
            for _ in range(3):  # the report starts with CR LF, ending any partial line
                line = port.readline().decode().strip()
                if line:
                    break
        finally:
            port.close()
    assert line.startswith("FAULT UsageFault: DIVBYZERO pc=0x"), line


@needs_board
def test_software_doubles_give_the_fpu_s_bits(m4f_elf):
    """board_selftest's fixed double work (multiply-adds, an 8x8 product, an 8x8 Cholesky
    solve) ends in the same checksum on both boards: libgcc rounds as the M7's FPU does."""
    build_board("board_selftest")
    replies = {}
    for board, elf in (("m7", BOARD_DIR / "board_selftest.elf"), ("m4f", M4F_SELFTEST)):
        with QemuBoard(elf, board=board) as qemu:
            port = qemu.open_serial(timeout=20.0)
            try:
                port.write(b"board\nspin 20\n")
                replies[board] = [port.readline().decode().strip() for _ in range(2)]
            finally:
                port.close()
    assert replies["m4f"][0] == "m4f mps2-an386" and replies["m7"][0] == "m7 mps2-an500"
    (m7_us, m7_sum), (m4f_us, m4f_sum) = (replies[b][1].split() for b in ("m7", "m4f"))
    assert m4f_sum == m7_sum
    assert int(m4f_us) > 5 * int(m7_us)  # the same work, in software


@needs_board
def test_rhc_closed_loop_commands_are_finite_and_within_limits(m4f_rhc):
    from virhc.models import CRANE

    s = m4f_rhc["summary"]
    assert s["target"] == "qemu" and s["firmware"]["board"] and s["steps"] == 30
    assert s["deadline_misses"] == 0 and s["faults"]["deadline_misses"] == 0
    assert s["faults"]["vi_failures"] == 0 and s["faults"]["nonfinite_faults"] == 0
    # Converged, or stopped by the 80 ms budget with a valid iterate: nothing failed.
    status = s["solver_status"]
    assert status["converged"] + status["budget"] == 30, status
    trace = m4f_rhc["trace"]
    assert trace.cmd_ok[:trace.n].all()  # a command for every tick
    target, velocity = trace.cmd_target[:trace.n], trace.cmd_velocity[:trace.n]
    assert np.isfinite(target).all() and np.isfinite(velocity).all()
    for i, name in enumerate(("xr", "r")):
        lim = CRANE.limits[name]
        assert (target[:, i] >= lim.min).all() and (target[:, i] <= lim.max).all(), name
        assert (np.abs(velocity[:, i]) <= lim.speed * (1 + 1e-12)).all(), name
    assert s["rms_error_m"] < 0.05  # it tracks (the M7 converges every window: about 1.7 cm here)
    b = s["board"]
    assert 0 < b["stack_high_water_bytes"] < b["stack_size_bytes"]


@pytest.fixture(scope="module")
def m7_rhc() -> dict:
    build_board("crane_fw")
    return run_on("m7", M7_ELF, **RHC15)


@needs_board
def test_float_tracks_as_the_m7_s_double(m4f_rhc, m7_rhc):
    s, d = m4f_rhc["summary"], m7_rhc["summary"]
    assert abs(s["rms_error_m"] - d["rms_error_m"]) < 1e-3  # within 1 mm
    assert s["solver_status"] == d["solver_status"] and s["iterations"] == d["iterations"]
    # Commands agree to far better than a millimetre, step by step.
    n = m4f_rhc["trace"].n
    assert np.abs(m4f_rhc["trace"].cmd_target[:n] - m7_rhc["trace"].cmd_target[:n]).max() < 1e-4


@needs_board
def test_instructions_per_step_are_deterministic_and_within_the_m7_s(m4f_rhc, m7_rhc, record_property):
    again = run_on("m4f", M4F_ELF, **RHC15)
    first = [t.compute_us for t in m4f_rhc["trace"].telemetry]
    assert first == [t.compute_us for t in again["trace"].telemetry] and len(first) == 30
    assert step_instructions(again) == step_instructions(m4f_rhc)
    m7 = m7_rhc
    m4f_median, m7_median = step_instructions(m4f_rhc)["median"], step_instructions(m7)["median"]
    # Single precision on the M4F's FPU costs what double costs on the M7's: no software FP.
    assert 0 < m4f_median <= 1.1 * m7_median
    per_iteration = {name: np.median([t.compute_us / t.iterations for t in res["trace"].telemetry
                                      if t.iterations > 0])
                     for name, res in (("m4f", m4f_rhc), ("m7", m7))}
    ratio = float(per_iteration["m4f"] / per_iteration["m7"])
    assert ratio <= 1.1
    for key, value in (("m4f_instructions_per_step_median", m4f_median),
                       ("m7_instructions_per_step_median", m7_median),
                       ("m4f_over_m7_per_iteration", round(ratio, 2))):
        record_property(key, value)
    print(f"\nRHC N=15 10 Hz, instructions per step (median): M4F {m4f_median:,} "
          f"({m4f_rhc['summary']['iterations']['median']:g} iterations), M7 {m7_median:,} "
          f"({m7['summary']['iterations']['median']:g}); per iteration M4F / M7 = {ratio:.1f}")


# ---- the small RHC-only build in float -------------------------------------------------------
KIB = 1024


@needs_board
def test_small_float_build_fits_and_runs(record_property):
    """small_m4f.cmake: capacity 40, a 7 KiB stack. Text within 64 KiB and RAM (data + bss +
    stack reserve) within the 32 KiB target: 31,484 B measured, of which the link's buffers
    (the decoder, the ESTOP look-ahead, the pending and UART rings, the transmit frame) take 4.4 KB."""
    build_board("crane_fw", board="m4f-small")
    elf = M4F_SMALL_BUILD / "runtime" / "hal" / "board" / "crane_fw.elf"
    assert firmware_board(elf) == "m4f" and firmware_precision(elf) == "float"
    assert forbidden_symbols(elf) == []
    sizes = elf_sizes(elf)
    assert sizes["text"] <= 64 * KIB and sizes["ram_bytes"] <= 32 * KIB, sizes
    for key in ("text", "ram_bytes"):
        record_property(f"small_m4f_{key}", sizes[key])
    res = run_on("m4f", elf, **RHC15)
    s = res["summary"]
    assert s["solver_status"]["converged"] == 30 and s["deadline_misses"] == 0
    b = s["board"]
    assert b["stack_size_bytes"] == 7 * KIB and b["stack_size_bytes"] - b["stack_high_water_bytes"] >= KIB


# ---- another model, built for the M4F by the generic path ------------------------------------

@needs_board
def test_another_model_builds_for_the_m4f_in_float_and_tracks_as_the_m7(monkeypatch, record_property):
    """The generic path builds any model for the selected board: pendcart's firmware goes into
    build-board-m4f-pendcart/ in float (an ELF that says so), and its RHC at the model's rate and
    horizon tracks within 1 mm RMS of the M7's double build on the same plant, with no more than
    1.1x the M7's instructions per step. Measured: the outputs agree to 3e-6 m, 134,000 against
    137,500 instructions. (Its first float run had one COMMAND flagged clamped that no limit
    clamped: the final clamp's own rounding, now not counted.)"""
    from virhc.host.model_loop import ModelLoopSettings, model_codec, run_model_loop
    from virhc.host.model_run import board_figures, build_dir, open_model_target
    from virhc.models import PENDCART

    own = model_codec(PENDCART).classes["Configure"]()
    settings = ModelLoopSettings(controller="rhc", rate_hz=own.rate_hz, horizon=own.horizon, duration_s=3.0)
    out = {}
    for board in ("m7", "m4f"):
        monkeypatch.setenv(BOARD_ENV, board)
        target = open_model_target(PENDCART, PENDCART.name, "qemu")
        try:
            res = run_model_loop(PENDCART, target.link, settings, info=target.info)
            out[board] = res, board_figures(res, target.board.elf)
        finally:
            target.close()
    assert build_dir(PENDCART, board=True).name == "build-board-m4f-pendcart"
    (m7, m7_fig), (m4f, m4f_fig) = out["m7"], out["m4f"]
    assert (m7_fig["name"], m7_fig["precision"]) == ("m7", "double")
    assert (m4f_fig["name"], m4f_fig["precision"]) == ("m4f", "float")
    assert np.all(np.isfinite(m4f.target)) and np.all(m4f.flags == 0) and np.all(m4f.deadline_missed == 0)
    rms = lambda r: float(np.sqrt(np.mean((r.y_true - r.y_ref) ** 2)))  # noqa: E731
    assert abs(rms(m4f) - rms(m7)) <= 1e-3, (rms(m4f), rms(m7))
    np.testing.assert_allclose(m4f.y_true, m7.y_true, rtol=0, atol=1e-3)
    ins7, ins4 = m7_fig["instructions_per_step"]["median"], m4f_fig["instructions_per_step"]["median"]
    assert ins4 <= 1.1 * ins7, (ins4, ins7)
    assert m4f_fig["elf"]["ram_bytes"] < m7_fig["elf"]["ram_bytes"]
    for key, value in (("m7", ins7), ("m4f", ins4)):
        record_property(f"pendcart_{key}_instructions", value)
    print(f"pendcart RHC: M7 double {ins7:,} / M4F float {ins4:,} instructions per step; "
          f"max |y| difference {np.max(np.abs(m4f.y_true - m7.y_true)):.2e} m")
