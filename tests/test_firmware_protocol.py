"""The host firmware over its pty: modes, refusals that name the field, fault counters."""
from __future__ import annotations

import math
import time

import pytest

from virhc import codegen
from virhc.codegen.protocol import SCHEMA
from firmware_fixtures import configure_message, host_target
from virhc.host import protocol as proto


@pytest.fixture
def fw(built):
    target = host_target(built)
    yield target
    target.close()


def _error(link, msg, timeout=3.0) -> proto.Error:
    seq = link.send(msg)
    reply = link.wait([proto.Ack, proto.Started, proto.Info, proto.Faults, proto.Command], seq, timeout)
    assert isinstance(reply, proto.Error), f"expected an ERROR, got {reply!r}"
    return reply


def test_hello_reports_model_hash_and_capacity(fw):
    info = fw.info
    assert info.model_name == "crane" and info.target == 0
    assert info.model_hash == int(codegen.get_model("crane").fingerprint(), 16)
    assert (info.nq, info.nx, info.nu) == (4, 8, 2)
    assert info.horizon_capacity >= 300  # the full horizon at 30 Hz over 10 s
    assert info.generator_version == codegen.GENERATOR_VERSION
    # Protocol v6: the version, the streamed-reference ring, the plausibility bounds
    # (protocol.md section 9: +-5 m workspace, xr / r at most 0.25 m outside their limits) and
    # the model's own input limits (rail +-1 m at 3 m/s, string 0.3 .. 1.5 m at 2 m/s).
    assert info.protocol_version == proto.VERSION == 8
    assert info.max_substeps == 8  # VIRHC_MAX_SUBSTEPS default
    assert (info.input_min, info.input_max, info.input_speed_max) == ((-1.0, 0.3), (1.0, 1.5), (3.0, 2.0))
    assert (info.nq, info.nx, info.nu, info.ny, info.nr, info.nyc) == (4, 8, 2, 2, 5, 2)
    assert info.reference_capacity == 1024
    workspace = SCHEMA.message("REFERENCE_POINT").field("y").range
    assert info.workspace_m == workspace.hi == -workspace.lo == 5.0
    assert info.plausible_margin_m == 0.25


@pytest.mark.parametrize("field,value,code,field_id", [
    ("horizon", 5000, proto.ErrorCode.OVER_CAPACITY, proto.ConfigureField.HORIZON),
    ("rate_hz", -10.0, proto.ErrorCode.BAD_VALUE, proto.ConfigureField.RATE_HZ),
    ("rate_hz", math.nan, proto.ErrorCode.BAD_VALUE, proto.ConfigureField.RATE_HZ),
    ("r_diag", (0.1, math.inf), proto.ErrorCode.BAD_VALUE, proto.ConfigureField.R_DIAG),
    ("controller", 9, proto.ErrorCode.BAD_VALUE, proto.ConfigureField.CONTROLLER),
    ("flags", 0x80, proto.ErrorCode.BAD_VALUE, proto.ConfigureField.FLAGS),
    ("limits", (1.0, -1.0, 0.3, 1.5, 3.0, 2.0), proto.ErrorCode.BAD_VALUE, proto.ConfigureField.LIMITS),
    ("substeps", 0, proto.ErrorCode.BAD_VALUE, proto.ConfigureField.SUBSTEPS),
    ("substeps", 9, proto.ErrorCode.BAD_VALUE, proto.ConfigureField.SUBSTEPS),  # over INFO max_substeps (8)
])
def test_configure_refusals_name_the_field(fw, field, value, code, field_id):
    err = _error(fw.link, configure_message(**{field: value}))
    assert err.code == code and err.field == field_id
    assert err.message  # a short text saying what is wrong


def test_started_reports_the_substeps_configured(fw):
    for k in (1, 4, fw.info.max_substeps):
        fw.link.request(configure_message(substeps=k), [proto.Ack])
        started = fw.link.request(proto.Start(), [proto.Started])
        assert started.substeps == k and started.status == 0
        fw.link.request(proto.Stop(), [proto.Ack])
        fw.link.request(proto.Reset(), [proto.Ack])


def test_full_horizon_over_capacity_is_refused(fw):
    err = _error(fw.link, configure_message(controller=4, rate_hz=30.0, duration_s=20.0))
    assert err.code == proto.ErrorCode.OVER_CAPACITY and err.field == proto.ConfigureField.DURATION_S


def test_mode_rules(fw):
    link = fw.link
    assert _error(link, proto.Start()).code == proto.ErrorCode.NOT_CONFIGURED
    link.request(configure_message(controller=0), [proto.Ack])
    link.request(proto.Start(), [proto.Started])
    assert _error(link, configure_message()).code == proto.ErrorCode.BAD_MODE
    assert _error(link, proto.Reset()).code == proto.ErrorCode.BAD_MODE
    link.request(proto.Estop(), [proto.Ack])
    assert _error(link, proto.Start()).code == proto.ErrorCode.BAD_MODE  # latched
    seq = link.send(proto.Measurement(tick=0, time=0.0, flags=1, q=(0, 0, 0, 1)))
    cmd = link.wait([proto.Command], seq, 3.0)
    assert cmd.mode == proto.Mode.ESTOP and cmd.velocity == (0.0, 0.0)
    link.request(proto.Reset(), [proto.Ack])
    link.request(proto.Start(), [proto.Started])


def test_watchdog_commands_zero_velocity_when_measurements_stop(fw):
    link = fw.link
    link.request(configure_message(controller=0, watchdog_s=0.3), [proto.Ack])
    link.request(proto.Start(), [proto.Started])
    seq = link.send(proto.Measurement(tick=0, time=0.0, flags=1, q=(0, 0, 0, 1)))
    assert link.wait([proto.Command], seq, 3.0) is not None
    cmd = link.wait([proto.Command], 0, 3.0)  # unsolicited, seq 0
    assert cmd is not None and cmd.flags & proto.CMD_WATCHDOG and cmd.velocity == (0.0, 0.0)
    assert cmd.mode == proto.Mode.STOP
    faults = link.request(proto.GetFaults(), [proto.Faults])
    assert faults.watchdog_trips == 1


def test_nan_and_implausible_measurements_are_rejected_and_counted(fw):
    link = fw.link
    link.request(configure_message(controller=1), [proto.Ack])
    link.request(proto.Start(), [proto.Started])
    bad = {2: (math.nan, 0, 0, 1), 3: (0, 0, 0, -1.0), 4: (40.0, 0, 0, 1)}
    xr = 0.0
    for k in range(6):
        q = bad.get(k, (xr, 0, xr, 1))  # the robot (and, roughly, the payload) follow the commands
        seq = link.send(proto.Measurement(tick=k, time=0.1 * k, flags=1, q=q))
        cmd = link.wait([proto.Command], seq, 3.0)
        xr = cmd.target[0]
        tel = link.wait([proto.Telemetry], seq, 3.0)
        assert all(math.isfinite(v) for v in cmd.velocity + cmd.target)
        assert all(math.isfinite(v) for v in tel.estimate)
        expected = proto.MeasurementStatus.REJECTED if k in (2, 3, 4) else proto.MeasurementStatus.FUSED
        assert tel.measurement_status == expected, k
    faults = link.request(proto.GetFaults(), [proto.Faults])
    assert faults.rejected_measurements == 3


def test_bad_frames_are_dropped_and_counted_and_the_link_survives(fw):
    link = fw.link
    good = proto.encode_frame(proto.Hello(), 7)
    corrupted = bytearray(good)
    corrupted[3] ^= 0x10
    link.port.write(bytes(corrupted))  # CRC error
    link.port.write(b"\x05\x01\x02\x03\x00")  # COBS says 5 bytes, CRC garbage
    link.port.write(b"\x01" * (proto.MAX_ENCODED + 85) + b"\x00")  # oversize
    link.port.write(proto.encode_frame_raw(0x33, 8, b""))  # unknown type
    link.port.write(proto.encode_frame_raw(int(proto.MsgType.STOP), 9, b"\x01"))  # bad length
    link.port.write(proto.encode_frame_raw(int(proto.MsgType.HELLO), 10, b"", version=proto.VERSION + 1))
    replies = {}
    deadline = time.monotonic() + 3.0
    while len(replies) < 3 and time.monotonic() < deadline:
        for seq in (8, 9, 10):
            r = link.wait([proto.Error], seq, 0.05)
            if r is not None:
                replies[seq] = r.code
    assert replies == {8: proto.ErrorCode.UNKNOWN_TYPE, 9: proto.ErrorCode.BAD_LENGTH, 10: proto.ErrorCode.BAD_VERSION}
    info = link.request(proto.Hello(), [proto.Info])
    assert info.model_name == "crane"
    f = link.request(proto.GetFaults(), [proto.Faults])
    assert (f.crc_errors, f.oversize_frames, f.unknown_type, f.bad_length, f.version_errors) == (1, 1, 1, 1, 1)
    assert f.cobs_errors + f.short_frames + f.crc_errors >= 2


def test_help_and_bad_arguments(built):
    import subprocess

    exe = built / "bin" / "crane_fw"
    out = subprocess.run([str(exe), "--help"], capture_output=True, text=True)
    assert out.returncode == 0 and "--pty" in out.stdout and "--port" in out.stdout
    out = subprocess.run([str(exe), "--frobnicate"], capture_output=True, text=True)
    assert out.returncode == 2 and "unknown argument '--frobnicate'" in out.stderr
    out = subprocess.run([str(exe)], capture_output=True, text=True)
    assert out.returncode == 2 and "exactly one of --pty or --port" in out.stderr


def test_port_mode_on_a_tty_the_host_opened(built):
    import os
    import pty
    import subprocess

    from virhc.host.link import Link

    master, slave = pty.openpty()
    path = os.ttyname(slave)
    proc = subprocess.Popen([str(built / "bin" / "crane_fw"), "--port", path])
    try:
        # Our slave fd stays open: closing it before crane_fw opens the path would hang up the master.
        link = Link(_FdPort(master))
        info = link.request(proto.Hello(), [proto.Info], timeout=5.0)
        assert info.model_name == "crane"
    finally:
        proc.terminate()
        proc.wait(timeout=5)
        os.close(master)
        os.close(slave)


class _FdPort:
    """The minimal pyserial surface Link uses, over a raw pty master fd."""

    def __init__(self, fd):
        import os
        import tty

        tty.setraw(fd)
        self.fd, self.os, self.timeout = fd, os, 0.05

    @property
    def in_waiting(self):
        return 0

    def write(self, data):
        self.os.write(self.fd, data)

    def flush(self):
        pass

    def read(self, n):
        import select

        r, _, _ = select.select([self.fd], [], [], self.timeout)
        return self.os.read(self.fd, 4096) if r else b""

    def close(self):
        pass
