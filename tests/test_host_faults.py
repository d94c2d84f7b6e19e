"""When a process dies: the host names the firmware's death, the firmware does not outlive
the host that started it, and the firmware's watchdog stops the loop when its host goes silent.

Every run here is ``python -m virhc run`` as a subprocess (the way people run it), realtime
so that it is still running when its firmware or itself is killed. Processes are found by
PID (``/proc/<pid>/task/*/children``) and ended by PID.

Measured (this 2-core machine, loaded): the host reports a SIGKILLed firmware 0.2 s after
the kill; a SIGSTOPped firmware after 1.2 s of silence (the watchdog's 1 s + 0.2 s); crane_fw exits 20 ms after its parent's SIGKILL; the watchdog COMMAND arrives
1.00 to 1.02 s after the last measurement at 10 Hz with watchdog_s = 1 s.
"""
from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from virhc.host import protocol as proto
from virhc.host.plant import SCENARIOS, CranePlant
from virhc.host.settings import RunSettings

ROOT = Path(__file__).resolve().parent.parent
WATCHDOG_S = 1.0  # RunSettings' default, what the host configures


def _children(pid: int) -> list[int]:
    out = []
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            out += [int(p) for p in (task / "children").read_text().split()]
        except OSError:
            pass
    return out


def _state(pid: int) -> str | None:
    """The /proc state letter of ``pid`` (Z: exited, not yet reaped), or None when it is gone."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return None


def _kill(pid: int | None, sig=signal.SIGKILL) -> None:
    if pid is None:
        return
    try:
        os.kill(pid, sig)
    except ProcessLookupError:
        pass


def _wait_for(cond, timeout: float, step: float = 0.01):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = cond()
        if value:
            return value
        time.sleep(step)
    return cond()


def _trace_rows(out: Path) -> int:
    try:
        return (out / "trace.csv").read_text().count("\n") - 1
    except OSError:
        return 0


class HostRun:
    """``python -m virhc run ...`` in a subprocess, until it has made a few ticks."""

    def __init__(self, built: Path, out: Path, *args: str):
        env = {**os.environ, "VIRHC_FIRMWARE": str(built / "bin" / "crane_fw")}
        self.out = out
        self.proc = subprocess.Popen([sys.executable, "-m", "virhc", "run", "--realtime", "--no-progress",
                                      "--out", str(out), *args], cwd=ROOT, env=env,
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def wait_for_ticks(self, ticks: int = 5, timeout: float = 30.0) -> None:
        # trace.csv is streamed: its rows say the loop is running.
        assert _wait_for(lambda: _trace_rows(self.out) >= ticks or self.proc.poll() is not None, timeout)
        assert self.proc.poll() is None, self.proc.communicate()

    def firmware_pid(self) -> int:
        kids = _wait_for(lambda: _children(self.proc.pid), 10.0)
        assert len(kids) == 1, kids
        return kids[0]

    def finish(self, timeout: float) -> tuple[int, str, float]:
        t0 = time.monotonic()
        try:
            _, err = self.proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            _, err = self.proc.communicate()
            pytest.fail(f"the host did not exit within {timeout} s: {err}")
        return self.proc.returncode, err, time.monotonic() - t0

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.communicate()


@contextlib.contextmanager
def _running_host(built, tmp_path):
    """A 30 s ``host run`` past its first ticks, and its firmware's PID; both ended afterwards."""
    run = HostRun(built, tmp_path, "--duration", "30")
    fw = None
    try:
        fw = run.firmware_pid()
        run.wait_for_ticks()
        yield run, fw
    finally:
        run.kill()
        _kill(fw)


@pytest.mark.parametrize("sig,needle", [
    (signal.SIGKILL, "crane_fw exited with signal SIGKILL (-9)"),
    (signal.SIGTERM, "crane_fw exited with status 0"),  # it ends cleanly on SIGTERM, but it ended
], ids=["SIGKILL", "SIGTERM"])
def test_host_names_the_firmwares_death_and_exits_within_a_second(built, tmp_path, sig, needle):
    with _running_host(built, tmp_path) as (run, fw):
        os.kill(fw, sig)
        rc, err, took = run.finish(timeout=10.0)
        assert rc != 0
        assert needle in err, err
        assert "Traceback" not in err and "termios" not in err
        assert took < 1.0, took


def test_host_names_a_firmware_killed_while_stopped(built, tmp_path):
    with _running_host(built, tmp_path) as (run, fw):
        os.kill(fw, signal.SIGSTOP)
        time.sleep(0.3)
        os.kill(fw, signal.SIGKILL)
        rc, err, took = run.finish(timeout=10.0)
        assert rc != 0 and "crane_fw exited with signal SIGKILL (-9)" in err, err
        assert took < 1.0, took


def test_host_notices_a_stopped_firmware_by_its_silence(built, tmp_path):
    with _running_host(built, tmp_path) as (run, fw):
        os.kill(fw, signal.SIGSTOP)
        t_stop = time.monotonic()
        rc, err, _ = run.finish(timeout=10.0)
        took = time.monotonic() - t_stop
        assert rc != 0
        assert "no COMMAND from the target for" in err and f"crane_fw (pid {fw}) is stopped" in err, err
        # Silence of the watchdog (1 s) plus 0.2 s, then the host ends the stopped firmware and exits.
        assert WATCHDOG_S <= took < WATCHDOG_S + 1.0, took
        assert _wait_for(lambda: _state(fw) in (None, "Z"), 5.0), "the host left its stopped firmware behind"


def test_firmware_exits_when_the_host_that_started_it_is_killed(built, tmp_path):
    with _running_host(built, tmp_path) as (run, fw):
        os.kill(run.proc.pid, signal.SIGKILL)  # no clean-up in the host
        t_kill = time.monotonic()
        run.proc.communicate()
        gone = _wait_for(lambda: _state(fw) in (None, "Z"), 3.0)
        assert gone, f"crane_fw {fw} still {_state(fw)} after its host was SIGKILLed"
        assert time.monotonic() - t_kill < 1.0


_SPAWN_AND_LEAVE = """
import subprocess, sys, time
p = subprocess.Popen(sys.argv[1:], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
time.sleep(0.3)
print(p.pid if p.poll() is None else -1, flush=True)
"""  # then the parent exits: its child (if it runs) is orphaned


@pytest.mark.parametrize("extra,survives", [([], True), (["--exit-with-parent"], False)],
                         ids=["default", "exit-with-parent"])
def test_firmware_on_a_given_port_outlives_its_parent_unless_asked(built, extra, survives):
    """--port stands for a board started on its own: its parent's exit is not its end."""
    master, slave = os.openpty()
    fw = None
    try:
        cmd = [sys.executable, "-c", _SPAWN_AND_LEAVE, str(built / "bin" / "crane_fw"), "--port",
               os.ttyname(slave), *extra]
        fw = int(subprocess.run(cmd, capture_output=True, text=True, check=True, timeout=10).stdout)
        assert fw > 0, "crane_fw did not start (or refused its arguments)"
        time.sleep(0.5)  # crane_fw checks its parent every 20 ms
        alive = _state(fw) not in (None, "Z")
        assert alive == survives, (extra, _state(fw))
    finally:
        _kill(fw)
        os.close(master)
        os.close(slave)


def _start_firmware(built: Path) -> tuple[subprocess.Popen, str]:
    proc = subprocess.Popen([str(built / "bin" / "crane_fw"), "--pty"], stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True)
    line = proc.stdout.readline()
    assert line.startswith("PTY "), line
    return proc, line.split()[1]


def _read_until_watchdog(fd: int, timeout: float):
    """(arrival time, COMMAND) of the first unsolicited watchdog COMMAND read from ``fd``."""
    import select

    dec = proto.FrameDecoder()
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        ready, _, _ = select.select([fd], [], [], 0.01)
        if not ready:
            continue
        now = time.monotonic()
        for p in dec.feed(os.read(fd, 4096)):
            m = p.message
            if isinstance(m, proto.Command) and p.seq == 0 and m.flags & proto.CMD_WATCHDOG:
                return now, m
    return None, None


def _assert_watchdog_command(cmd) -> None:
    assert cmd is not None, "no watchdog COMMAND"
    assert cmd.flags & proto.CMD_WATCHDOG and cmd.mode == 2  # STOP
    assert cmd.velocity == (0.0, 0.0)


def test_watchdog_stops_the_loop_when_the_host_process_is_killed(built, tmp_path):
    """The firmware is started on its own (by the test); a host drives it, then is SIGKILLed."""
    fw, pty = _start_firmware(built)
    watcher = os.open(pty, os.O_RDONLY | os.O_NOCTTY | os.O_NONBLOCK)  # read only after the kill
    run = HostRun(built, tmp_path, "--duration", "30", "--rate", "10", "--target", pty)
    try:
        run.wait_for_ticks(8)
        os.kill(run.proc.pid, signal.SIGKILL)
        t_kill = time.monotonic()
        run.proc.communicate()
        arrived, cmd = _read_until_watchdog(watcher, 3.0)
        _assert_watchdog_command(cmd)
        # The host's last measurement went out at most one period (0.1 s) before the kill.
        after = arrived - t_kill
        assert WATCHDOG_S - 0.1 - 0.02 <= after <= WATCHDOG_S + 0.05, after
        assert fw.poll() is None  # the firmware runs on, in STOP
    finally:
        run.kill()
        os.close(watcher)
        fw.terminate()
        fw.wait(5)


def test_watchdog_fires_one_watchdog_period_after_the_last_measurement(built):
    """The test is the host: it drives 10 ticks at 10 Hz, then goes silent."""
    settings = RunSettings(controller="rhc", rate_hz=10.0)
    fw, pty = _start_firmware(built)
    from virhc.host.link import Link, open_port

    link = Link(open_port(pty))
    try:
        link.request(proto.Hello(), [proto.Info])
        link.request(settings.configure_message(), [proto.Ack])
        link.request(proto.Start(), [proto.Started])
        q0 = np.array([0.0, 0.0, 0.0, 1.0])
        plant = CranePlant(SCENARIOS["nominal"], q0, seed=0, h0=1.0)
        t0 = time.monotonic()
        for k in range(10):
            time.sleep(max(0.0, t0 + k * settings.dt - time.monotonic()))
            _, q = plant.measure()
            t_last = time.monotonic()
            seq = link.send(proto.Measurement(tick=k, time=k * settings.dt, flags=proto.MEAS_VALID, q=tuple(q)))
            cmd = link.wait([proto.Command], seq, 0.5)
            assert isinstance(cmd, proto.Command) and cmd.mode == 1, cmd
            plant.advance(np.array(cmd.velocity), settings.dt)
        deadline = time.monotonic() + 3.0
        cmd = None
        while cmd is None and time.monotonic() < deadline:
            cmd = link.wait([proto.Command], 0, 0.005)
        arrived = time.monotonic()
        _assert_watchdog_command(cmd)
        after = arrived - t_last
        assert WATCHDOG_S <= after <= WATCHDOG_S + settings.dt + 0.05, after
        faults = link.request(proto.GetFaults(), [proto.Faults])
        assert faults.watchdog_trips == 1
        # Later measurements are answered in STOP with zero velocity.
        seq = link.send(proto.Measurement(tick=10, time=1.0, flags=proto.MEAS_VALID, q=tuple(q0)))
        late = link.wait([proto.Command], seq, 0.5)
        assert late.mode == 2 and late.velocity == (0.0, 0.0)
    finally:
        link.close()
        fw.terminate()
        fw.wait(5)


@pytest.mark.parametrize("action", ["send", "wait"])
def test_a_vanished_pty_is_a_link_error_not_a_termios_error(action):
    """pyserial raises termios.error / SerialException when the pty's other side is gone."""
    from virhc.host.link import Link, LinkError, open_port

    master, slave = os.openpty()
    link = Link(open_port(os.ttyname(slave)))
    os.close(slave)
    os.close(master)  # the other side is gone: reads and tcdrain fail with EIO
    with pytest.raises(LinkError, match=r"the link to /dev/pts/\d+ failed while (sending Hello|reading)"):
        if action == "send":
            link.send(proto.Hello())
        else:
            link.wait([proto.Info], None, 0.2)
    link.close()  # closing a dead port is quiet
