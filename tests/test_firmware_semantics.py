"""The firmware's semantic table (runtime/protocol.md sections 5, 9, 10), through the real
ASan+UBSan binary over its pty.

* every message type in every mode (IDLE, configured IDLE, RUN, STOP, ESTOP): the reply
  and the mode afterwards;
* every CONFIGURE field at its extremes (0, negative, 1e300, NaN, +-inf, inverted limits):
  refused with bad_value / over_capacity naming that field, or accepted and then safe
  (START refused naming a field, or every COMMAND of a short run finite and in limits);
* MEASUREMENTs with NaN, inf, 1e308, big jumps, out of the workspace, tick 0xFFFFFFFF and
  2^31, time NaN / negative / huge, for every controller: every COMMAND finite, within the
  limits, |v| <= v_max, zero velocity outside RUN, the firmware alive;
* the known safety defects: D1 ticks >= 2^31 with the full-horizon controllers,
  D2 huge EKF noise, D3 the first measurement after START out of the workspace, D4 the
  streamed reference kept across runs, D6 CONFIGURE values that cannot work;
* an ESTOP read while START prepares RHC is not undone when the preparation ends.

Every test starts its own firmware and checks at the end that it exits 0 on SIGTERM with
no sanitizer report on stderr.
"""
from __future__ import annotations

import math
import time

import pytest

import stream_fuzz as sf
from virhc.host import protocol as proto
from virhc.host.settings import CONTROLLERS, LIMITS, RunSettings

M = proto.Mode
E = proto.ErrorCode
F = proto.ConfigureField
H0 = 1.0  # the crane's winch height (default parameter): the payload hangs at ym = H0 - r


@pytest.fixture(scope="module")
def asan_exe():
    return sf.require_asan_firmware()


@pytest.fixture
def fw(asan_exe):
    dev = sf.PtyDevice(asan_exe)
    client = sf.Client(dev)
    failed = None
    try:
        yield client
    finally:
        status, stderr = dev.close()
        report = sf.sanitizer_report(stderr)
        if report:
            failed = f"sanitizer report on crane_fw's stderr:\n{report}"
        elif status != 0:
            failed = f"crane_fw exited with status {status}: {stderr[-2000:]}"
    if failed:
        pytest.fail(failed)


def settings(controller="ik", **kw) -> RunSettings:
    base = dict(controller=controller, rate_hz=10.0, horizon=15, duration_s=5.0, watchdog_s=2.0)
    base.update(kw)
    return RunSettings(**base)


def configure(kind="ik", **overrides) -> proto.Configure:
    msg = settings(kind).configure_message()
    for k, v in overrides.items():
        setattr(msg, k, v)
    return msg


def ok(reply, cls=proto.Ack):
    assert isinstance(reply, cls), f"expected {cls.__name__}, got {reply!r}"
    return reply


def refused(reply, code, field=None):
    assert isinstance(reply, proto.Error), f"expected ERROR {code.name}, got {reply!r}"
    assert reply.code == code, f"expected ERROR {code.name}, got {E(reply.code).name}: {reply.message}"
    if field is not None:
        assert reply.field == field, f"expected field {F(field).name}, got {reply.field}: {reply.message}"
    return reply


def mode_of(fw) -> int:
    """The mode, from the COMMAND a (missing) measurement gets."""
    cmd, _ = fw.measure(0, 0.0, (0.0, 0.0, 0.0, 1.0), flags=0)
    return cmd.mode


def check_command(cmd: proto.Command, limits=LIMITS, where=""):
    xr_min, xr_max, r_min, r_max, vx, vr = limits
    assert all(math.isfinite(v) for v in cmd.velocity + cmd.target), f"{where}: not finite {cmd!r}"
    tol = 1e-9
    assert xr_min - tol <= cmd.target[0] <= xr_max + tol, f"{where}: xr target {cmd.target[0]} outside limits"
    assert r_min - tol <= cmd.target[1] <= r_max + tol, f"{where}: r target {cmd.target[1]} outside limits"
    assert abs(cmd.velocity[0]) <= vx * (1 + 1e-12) and abs(cmd.velocity[1]) <= vr * (1 + 1e-12), \
        f"{where}: |v| {cmd.velocity} over the limits"
    if cmd.mode != M.RUN:
        assert cmd.velocity == (0.0, 0.0), f"{where}: velocity {cmd.velocity} outside RUN"


class Follower:
    """A crude plant: the robot and winch go where the last command said; the payload hangs below."""

    def __init__(self, fw, q0=(0.0, H0 - 1.0, 0.0, 1.0), rate_hz=10.0, limits=LIMITS):
        self.fw, self.q, self.k, self.dt, self.limits = fw, tuple(q0), 0, 1.0 / rate_hz, limits

    def tick(self, q=None, tick=None, time_s=None, flags=1, where=""):
        tick = self.k if tick is None else tick
        time_s = self.k * self.dt if time_s is None else time_s
        self.sent = self.q if q is None else tuple(q)
        cmd, tel = self.fw.measure(tick, time_s, self.sent, flags)
        check_command(cmd, self.limits, where or f"tick {self.k}")
        xr, r = cmd.target
        self.q = (xr, H0 - r, xr, r)
        self.k += 1
        return cmd, tel


# --- 1. every message in every mode --------------------------------------------------------
MODES = ("idle", "configured", "run", "stop", "estop")


def enter(fw, mode: str) -> None:
    """Put the firmware in ``mode`` from anywhere (ESTOP, RESET: IDLE, the configuration kept)."""
    ok(fw.request(proto.Estop()))
    ok(fw.request(proto.Reset()))
    if mode == "idle":
        return
    ok(fw.request(configure("ik")))
    if mode == "configured":
        return
    if mode == "estop":
        ok(fw.request(proto.Estop()))
        return
    ok(fw.request(proto.Start()), proto.Started)
    if mode == "stop":
        ok(fw.request(proto.Stop()))


EXPECT = {  # message -> mode -> (reply, mode after); reply is a class or an ErrorCode
    "HELLO": {m: (proto.Info, m) for m in MODES},
    "GET_FAULTS": {m: (proto.Faults, m) for m in MODES},
    "START": {"idle": (E.NOT_CONFIGURED, "idle"), "configured": (proto.Started, "run"), "run": (E.BAD_MODE, "run"),
              "stop": (proto.Started, "run"), "estop": (E.BAD_MODE, "estop")},
    "STOP": {"idle": (proto.Ack, "stop"), "configured": (proto.Ack, "stop"), "run": (proto.Ack, "stop"),
             "stop": (proto.Ack, "stop"), "estop": (E.BAD_MODE, "estop")},
    "ESTOP": {m: (proto.Ack, "estop") for m in MODES},
    "RESET": {"idle": (proto.Ack, "idle"), "configured": (proto.Ack, "configured"), "run": (E.BAD_MODE, "run"),
              "stop": (proto.Ack, "configured"), "estop": (proto.Ack, "configured")},
    "CONFIGURE": {"idle": (proto.Ack, "configured"), "configured": (proto.Ack, "configured"),
                  "run": (E.BAD_MODE, "run"), "stop": (proto.Ack, "stop"), "estop": (E.BAD_MODE, "estop")},
    "MEASUREMENT": {m: (proto.Command, m) for m in MODES},
    "REFERENCE_POINT": {m: (None, m) for m in MODES},  # streamed: no reply
    "REFERENCE_POINT_NAN": {m: (E.BAD_VALUE, m) for m in MODES},
    "BAD_VERSION": {m: (E.BAD_VERSION, m) for m in MODES},
    "UNKNOWN_TYPE": {m: (E.UNKNOWN_TYPE, m) for m in MODES},
    "DEVICE_TYPE": {m: (E.UNKNOWN_TYPE, m) for m in MODES},
    "BAD_LENGTH": {m: (E.BAD_LENGTH, m) for m in MODES},
}
MODE_OF = {"idle": M.IDLE, "configured": M.IDLE, "run": M.RUN, "stop": M.STOP, "estop": M.ESTOP}


def send_case(fw, name: str):
    seq = fw.next_seq()
    msgs = {"HELLO": proto.Hello(), "GET_FAULTS": proto.GetFaults(), "START": proto.Start(), "STOP": proto.Stop(),
            "ESTOP": proto.Estop(), "RESET": proto.Reset(), "CONFIGURE": configure("ik"),
            "MEASUREMENT": proto.Measurement(tick=3, time=0.3, flags=1, q=(0.0, 0.0, 0.0, 1.0)),
            "REFERENCE_POINT": proto.ReferencePoint(time=1.0, y=(0.1, 0.0)),
            "REFERENCE_POINT_NAN": proto.ReferencePoint(time=math.nan, y=(0.1, 0.0))}
    if name in msgs:
        fw.send(msgs[name], seq)
    elif name == "BAD_VERSION":
        fw.send_raw(sf.frame(int(proto.MsgType.HELLO), seq, b"", version=proto.VERSION + 1))
    elif name == "UNKNOWN_TYPE":
        fw.send_raw(sf.frame(0x3E, seq, b"\x01\x02"))
    elif name == "DEVICE_TYPE":
        fw.send_raw(sf.msg_frame(proto.Ack(acked_type=1, acked_seq=1), seq))
    elif name == "BAD_LENGTH":
        fw.send_raw(sf.frame(int(proto.MsgType.MEASUREMENT), seq, bytes(44)))
    return seq


@pytest.mark.parametrize("mode", MODES)
def test_every_message_in_every_mode(fw, mode):
    for name, table in EXPECT.items():
        if mode == "idle" and name in ("CONFIGURE",):
            continue  # done last: after it the firmware is configured for good
        _check_case(fw, mode, name, table[mode])
    if mode == "idle":
        _check_case(fw, mode, "CONFIGURE", EXPECT["CONFIGURE"]["idle"])
    assert fw.alive()


def _check_case(fw, mode, name, expected):
    reply_kind, after = expected
    enter(fw, mode)
    assert mode_of(fw) == MODE_OF[mode]
    before = fw.faults()
    seq = send_case(fw, name)
    where = f"{name} in {mode}"
    if reply_kind is None:
        got = fw.quiet(0.2)
        assert got == [], f"{where}: expected no reply, got {got!r}"
    else:
        reply = fw.wait(seq, (proto.Ack, proto.Info, proto.Started, proto.Faults, proto.Command), 30.0)
        assert reply is not None, f"{where}: no reply"
        if isinstance(reply_kind, E):
            assert isinstance(reply, proto.Error) and reply.code == reply_kind, \
                f"{where}: expected {reply_kind.name}, got {reply!r}"
            assert reply.request_seq == seq, where
            if reply_kind == E.BAD_VALUE:  # REFERENCE_POINT time NaN: field 0 (time)
                assert reply.field == int(proto.ReferencePointField.TIME), where
            else:
                assert reply.field == proto.NO_FIELD, where
        else:
            assert isinstance(reply, reply_kind), f"{where}: expected {reply_kind.__name__}, got {reply!r}"
            if isinstance(reply, proto.Ack):
                assert reply.acked_seq == seq
            if isinstance(reply, proto.Command):
                assert reply.mode == MODE_OF[mode] and reply.tick == 3
                check_command(reply, where=where)
                if mode == "run":
                    tel = fw.wait(seq, (proto.Telemetry,), 30.0)
                    assert isinstance(tel, proto.Telemetry) and tel.tick == 3, f"{where}: no TELEMETRY"
                else:
                    assert fw.quiet(0.1) == [], f"{where}: TELEMETRY outside RUN"
    assert mode_of(fw) == MODE_OF[after], f"{where}: mode afterwards"
    after_faults = fw.faults()
    # A refused request is counted once, under its own counter (START before CONFIGURE is not a fault).
    counters = {E.BAD_VERSION: "version_errors", E.UNKNOWN_TYPE: "unknown_type", E.BAD_LENGTH: "bad_length",
                E.BAD_VALUE: "bad_value", E.BAD_MODE: "bad_mode"}
    for code, counter in counters.items():
        want = 1 if reply_kind == code else 0
        assert getattr(after_faults, counter) - getattr(before, counter) == want, f"{where}: {counter}"


def test_reset_keeps_the_configuration_and_refused_configure_keeps_the_previous(fw):
    ok(fw.request(configure("ik", limits=(-0.5, 0.5, 0.3, 1.5, 3.0, 2.0))))
    refused(fw.request(configure("ik", rate_hz=math.nan)), E.BAD_VALUE, F.RATE_HZ)
    ok(fw.request(proto.Reset()))
    ok(fw.request(proto.Start()), proto.Started)
    # The previous (accepted) limits are in force: a measurement far right is clamped at 0.5.
    cmd, _ = fw.measure(0, 0.0, (0.6, 0.0, 0.6, 1.0))
    assert cmd.target[0] <= 0.5 + 1e-12


# --- 2. CONFIGURE fields at their extremes ---------------------------------------------------
HUGE = 1e300
FLOAT_EXTREMES = (0.0, -1.0, HUGE, math.nan, math.inf, -math.inf)
ARRAY_FIELDS = {"q_diag": 8, "r_diag": 2, "p_diag": 8, "limits": 6, "reference": 5, "meas_std": 4, "proc_std": 8}
SCALAR_FLOAT = ("rate_hz", "tolerance", "duration_s", "watchdog_s")


def extreme_cases():
    cases = []
    for name in SCALAR_FLOAT:
        cases += [(name, v) for v in FLOAT_EXTREMES]
    for name, n in ARRAY_FIELDS.items():
        for v in FLOAT_EXTREMES:
            cases.append((name, (v,) * n))  # every entry
            base = list(getattr(configure("rhc"), name))
            base[-1] = v
            cases.append((name, tuple(base)))  # only the last entry
    cases += [("limits", (1.0, -1.0, 0.3, 1.5, 3.0, 2.0)), ("limits", (-1.0, 1.0, 1.5, 0.3, 3.0, 2.0)),
              ("limits", (-1.0, 1.0, 0.3, 1.5, -3.0, 2.0)), ("limits", (-1.0, 1.0, -0.3, 1.5, 3.0, 2.0)),
              ("limits", (-1.0, -1.0, 0.3, 1.5, 3.0, 2.0)), ("limits", (-1e300, 1e300, 0.3, 1.5, 3.0, 2.0)),
              ("limits", (-1.0, 1.0, 0.3, 1.5, 1e300, 1e300)), ("reference", (0.5, 0.125, 2.5, 10.0, 5.0)),
              ("controller", 5), ("controller", 255), ("flags", 0x04), ("flags", 0xFF),
              ("horizon", 0), ("horizon", 65535), ("max_iterations", 65535), ("budget_us", 2**32 - 1),
              ("budget_us", 100001), ("meas_std", (1.35e154,) * 4), ("proc_std", (1.35e154,) * 8),
              ("watchdog_s", 0.05), ("watchdog_s", 61.0), ("rate_hz", 0.5), ("rate_hz", 201.0), ("rate_hz", 1e-300),
              ("duration_s", 3601.0), ("tolerance", 1e-300)]
    return cases


def _run_safely(fw, msg: proto.Configure, where: str, ticks: int = 5) -> str:
    """After an accepted CONFIGURE: START is refused naming a field, or a short run is safe."""
    reply = fw.request(proto.Start(), timeout=60.0)
    if isinstance(reply, proto.Error):
        assert reply.code in (E.BAD_VALUE, E.SOLVER_FAILED), f"{where}: START refused with {reply!r}"
        if reply.code == E.BAD_VALUE:
            assert reply.field < 16, f"{where}: START bad_value without a field"
        return "start refused"
    ok(reply, proto.Started)
    limits = tuple(msg.limits)
    r0 = min(max(msg.reference[4], limits[2]), limits[3]) if math.isfinite(msg.reference[4]) else 1.0
    plant = Follower(fw, q0=(0.0, H0 - r0, 0.0, r0), rate_hz=msg.rate_hz, limits=limits)
    for _ in range(ticks):
        plant.tick(where=where)
    ok(fw.request(proto.Stop()))
    return "ran"


@pytest.mark.parametrize("controller", ["rhc", "ik"])
def test_configure_extremes_are_refused_naming_the_field_or_safe(fw, controller):
    outcomes = {}
    for name, value in extreme_cases():
        msg = configure(controller, **{name: value})
        where = f"{controller} {name}={value!r}"
        ok(fw.request(proto.Reset()))
        reply = fw.request(msg)
        if isinstance(reply, proto.Error):
            assert reply.code in (E.BAD_VALUE, E.OVER_CAPACITY), f"{where}: {reply!r}"
            assert reply.field == getattr(F, name.upper()), \
                f"{where}: refused naming field {reply.field} ({reply.message!r}), not {name}"
            assert reply.message
            outcomes[where] = "refused"
        else:
            ok(reply)
            outcomes[where] = _run_safely(fw, msg, where)
    assert fw.alive()
    # The ones that cannot be right are refused at CONFIGURE (not only safe afterwards).
    must_refuse = [(n, v) for n, v in extreme_cases()
                   if (n in SCALAR_FLOAT or n in ARRAY_FIELDS)
                   and _any(v, lambda x: not math.isfinite(x) or abs(x) >= 1e300)]
    for n, v in must_refuse:
        assert outcomes[f"{controller} {n}={v!r}"] == "refused", f"{controller} {n}={v!r} was accepted"


def _any(v, pred):
    return any(pred(x) for x in (v if isinstance(v, tuple) else (v,)))


def test_d2_huge_ekf_noise_is_refused_or_gives_finite_commands(fw):
    for name, n in (("meas_std", 4), ("proc_std", 8)):
        for v in (1.35e154, 1e200):
            msg = configure("lqr", **{name: (v,) * n})
            ok(fw.request(proto.Reset()))
            reply = fw.request(msg)
            if isinstance(reply, proto.Error):
                refused(reply, E.BAD_VALUE, getattr(F, name.upper()))
                continue
            ok(reply)
            _run_safely(fw, msg, f"{name}={v:g}", ticks=8)


def test_d6_values_that_cannot_work_are_refused(fw):
    # A watchdog of 1e300 s is no watchdog.
    refused(fw.request(configure("ik", watchdog_s=1e300)), E.BAD_VALUE, F.WATCHDOG_S)
    # RHC at 1 Hz: no VI step at dt = 1 s, every solve would fail. Refused at CONFIGURE or START, naming rate_hz.
    msg = configure("rhc", rate_hz=1.0, watchdog_s=2.0, duration_s=10.0)
    reply = fw.request(msg)
    if not isinstance(reply, proto.Error):
        ok(reply)
        reply = fw.request(proto.Start(), timeout=60.0)
    refused(reply, E.BAD_VALUE, F.RATE_HZ)
    assert mode_of(fw) != M.RUN
    # Reference points of 1e300 are refused.
    ok(fw.request(proto.Reset()))
    ok(fw.request(configure("ik", flags=proto.CFG_STREAMED_REFERENCE)))
    for pt in (proto.ReferencePoint(time=1e300, y=(0.0, 0.0)), proto.ReferencePoint(time=0.5, y=(1e300, 0.0)),
               proto.ReferencePoint(time=0.6, y=(0.0, -1e300)), proto.ReferencePoint(time=-1.0, y=(0.0, 0.0))):
        err = fw.request(pt, types=())
        refused(err, E.BAD_VALUE)
        assert err.request_type == proto.MsgType.REFERENCE_POINT
    assert fw.alive()


# --- 3. measurements at their extremes, every controller ----------------------------------
BAD_SAMPLES = [  # (what, q or None for "the plausible one", tick offset or fixed tick, time or None, flags)
    ("nan", (math.nan, 0.0, 0.0, 1.0), None, None, 1),
    ("nan everywhere", (math.nan,) * 4, None, None, 1),
    ("inf", (0.0, 0.0, math.inf, 1.0), None, None, 1),
    ("-inf r", (0.0, 0.0, 0.0, -math.inf), None, None, 1),
    ("1e308", (1e308, 1e308, 1e308, 1e308), None, None, 1),
    ("-1e308", (-1e308, 0.0, -1e308, 1.0), None, None, 1),
    ("big jump", "jump", None, None, 1),
    ("out of workspace", (40.0, 0.0, 40.0, 1.0), None, None, 1),
    ("robot beyond its limit", (1.2, 0.0, 1.2, 1.0), None, None, 1),
    ("r negative", (0.0, 2.0, 0.0, -1.0), None, None, 1),
    ("tick 0xFFFFFFFF", None, 0xFFFFFFFF, None, 1),
    ("tick 2^31", None, 2**31, None, 1),
    ("tick 2^31 - 1", None, 2**31 - 1, None, 1),
    ("time nan", None, None, math.nan, 1),
    ("time -1", None, None, -1.0, 1),
    ("time 1e300", None, None, 1e300, 1),
    ("time inf", None, None, math.inf, 1),
    ("missing", None, None, None, 0),
]
# MEASUREMENT flags with a reserved bit (anything but bit 0): refused in every mode with ERROR
# bad_value naming flags (field 2), and then handled as a sample flagged missing: the tick
# still gets its COMMAND (after the ERROR, same seq) and, in RUN, its TELEMETRY
# (measurement_status missing); in RUN it counts in missing_measurements and toward the
# no-measurement stop.
RESERVED_MEASUREMENT_FLAGS = (0xFF, 0x02, 0x80, 0x81)


def refused_measurement(fw, tick, time_s, q, flags, where, settle=0.1):
    """A MEASUREMENT with reserved flag bits -> (COMMAND, TELEMETRY or None outside RUN), after
    checking that its ERROR bad_value (field 2) came first and (for ``settle`` s) nothing else."""
    seq = fw.send(proto.Measurement(tick=tick, time=time_s, flags=flags, q=tuple(q)))
    reply = fw.wait(seq, (proto.Command, proto.Telemetry), 30.0)
    assert isinstance(reply, proto.Error), f"{where}: flags 0x{flags:02x}: expected ERROR bad_value first, got {reply!r}"
    assert (reply.code, reply.field) == (E.BAD_VALUE, int(proto.MeasurementField.FLAGS)), f"{where}: {reply!r}"
    assert reply.request_seq == seq and reply.request_type == int(proto.MsgType.MEASUREMENT)
    cmd = fw.wait(seq, (proto.Command,), 30.0)
    assert isinstance(cmd, proto.Command), f"{where}: flags 0x{flags:02x}: no COMMAND after the ERROR: {cmd!r}"
    assert cmd.tick == tick, f"{where}: flags 0x{flags:02x}: COMMAND for tick {cmd.tick}, sent {tick}"
    tel = None
    if cmd.mode == M.RUN:
        tel = fw.wait(seq, (proto.Telemetry,), 30.0)
        assert isinstance(tel, proto.Telemetry) and tel.tick == tick, f"{where}: flags 0x{flags:02x}: {tel!r}"
        assert tel.measurement_status == proto.MeasurementStatus.MISSING, \
            f"{where}: flags 0x{flags:02x}: measurement_status {tel.measurement_status}, expected missing"
    late = [m for m in fw.quiet(settle) if isinstance(m, (proto.Command, proto.Telemetry, proto.Error))]
    assert late == [], f"{where}: flags 0x{flags:02x}: a reply besides ERROR, COMMAND (, TELEMETRY): {late!r}"
    return cmd, tel


@pytest.mark.parametrize("controller", list(CONTROLLERS))
def test_bad_measurements_keep_every_command_safe(fw, controller):
    ok(fw.request(configure(controller)))
    ok(fw.request(proto.Start(), timeout=120.0), proto.Started)
    plant = Follower(fw)
    for _ in range(3):
        plant.tick()
    for what, q, tick, time_s, flags in BAD_SAMPLES:
        if q == "jump":
            q = (plant.q[0] + 0.6, plant.q[1], plant.q[2] + 0.6, plant.q[3])
        cmd, tel = plant.tick(q=q, tick=tick, time_s=time_s, flags=flags, where=f"{controller}: {what}")
        if cmd.mode == M.RUN:
            assert tel is not None and all(math.isfinite(v) for v in tel.estimate), f"{controller}: {what}: {tel!r}"
        for _ in range(2):  # and the plausible samples after it
            plant.tick(where=f"{controller}: after {what}")
    for flags in RESERVED_MEASUREMENT_FLAGS:
        before = fw.faults()
        where = f"{controller} in RUN: flags 0x{flags:02x}"
        cmd, tel = refused_measurement(fw, plant.k, plant.k * plant.dt, plant.q, flags, where)
        assert cmd.mode == M.RUN and tel is not None, f"{where}: {cmd!r}"
        check_command(cmd, plant.limits, where)
        if not cmd.flags & proto.CMD_SAFE:
            assert all(math.isfinite(v) for v in tel.estimate), f"{where}: {tel!r}"
        xr, r = cmd.target  # the plant follows this COMMAND like any other
        plant.q, plant.k = (xr, H0 - r, xr, r), plant.k + 1  # the tick was handled: no gap after it
        refused = fw.faults()
        assert refused.bad_value == before.bad_value + 1, where
        assert refused.missing_measurements == before.missing_measurements + 1, where
        plant.tick(where=f"{controller}: after flags 0x{flags:02x}")
        after = fw.faults()
        assert after.bad_value == before.bad_value + 1, where
        assert after.missing_measurements == before.missing_measurements + 1, f"{where}: the next tick saw a gap"
    assert fw.alive()
    # Every bad sample was followed by plausible ones: the run goes on.
    assert mode_of(fw) == M.RUN


@pytest.mark.parametrize("mode", ["idle", "configured", "stop", "estop"])
def test_bad_measurements_outside_run_give_zero_velocity_within_limits(fw, mode):
    enter(fw, mode)
    for what, q, tick, time_s, flags in BAD_SAMPLES:
        q = (5.0, 0.0, 5.0, 5.0) if q == "jump" else (q or (0.0, 0.0, 0.0, 1.0))
        cmd, tel = fw.measure(7 if tick is None else tick, 0.7 if time_s is None else time_s, q, flags)
        assert tel is None and cmd.mode == MODE_OF[mode], f"{mode}: {what}: {cmd!r}"
        check_command(cmd, where=f"{mode}: {what}")  # zero velocity, target within the limits
    for flags in RESERVED_MEASUREMENT_FLAGS:
        before = fw.faults()
        cmd, tel = refused_measurement(fw, 8, 0.8, (0.0, 0.0, 0.0, 1.0), flags, mode)
        assert tel is None and cmd.mode == MODE_OF[mode], f"{mode}: flags 0x{flags:02x}: {cmd!r}"
        check_command(cmd, where=f"{mode}: flags 0x{flags:02x}")  # the zero-velocity hold
        after = fw.faults()
        assert after.bad_value == before.bad_value + 1, f"{mode}: flags 0x{flags:02x}"
        # Like a sample flagged missing outside RUN: no estimator runs, nothing else counted.
        assert after.missing_measurements == before.missing_measurements, f"{mode}: flags 0x{flags:02x}"
    assert mode_of(fw) == MODE_OF[mode]
    assert fw.alive() and fw.quiet(0.1) == []


@pytest.mark.parametrize("controller", ["full-ff", "full-fb"])
def test_d1_ticks_past_the_plan_hold_its_end(fw, controller):
    ok(fw.request(configure(controller)))
    ok(fw.request(proto.Start(), timeout=120.0), proto.Started)
    plant = Follower(fw)
    plant.tick()
    for tick in (49, 50, 51, 10**6, 2**31 - 1, 2**31, 2**31 + 7, 0xFFFFFFFE, 0xFFFFFFFF):
        cmd, tel = plant.tick(tick=tick, where=f"{controller} tick {tick}")
        assert cmd.tick == tick and tel is not None and tel.tick == tick
        assert cmd.mode == M.RUN and not cmd.flags & proto.CMD_SAFE, f"{controller} tick {tick}: {cmd!r}"
    assert fw.alive()


D3_FIRST = [(0.0, 0.0, 40.0, 1.0), (3.0, -2.0, 3.0, 3.0), (0.0, 0.0, 0.0, -1.0), (0.0, 0.0, 1.6, 1.0),
            (math.nan, 0.0, 0.0, 1.0), (1e308, 1e308, 1e308, 1e308)]


@pytest.mark.parametrize("controller", list(CONTROLLERS))
def test_d3_bad_first_measurement_after_start(fw, controller):
    """The first sample after START is implausible: commands stay in limits, and within a few
    plausible samples the estimate follows the sensor (or the run stops with a fault)."""
    ok(fw.request(configure(controller)))
    for first in D3_FIRST:
        ok(fw.request(proto.Start(), timeout=120.0), proto.Started)
        plant = Follower(fw)
        cmd, tel = plant.tick(q=first, where=f"{controller} first {first}")
        assert tel is not None
        assert tel.measurement_status not in (proto.MeasurementStatus.FUSED, proto.MeasurementStatus.RESYNCED), \
            f"{controller}: the implausible first sample {first} was fused: estimate {tel.estimate[:4]}"
        recovered = False
        for k in range(10):
            cmd, tel = plant.tick(where=f"{controller} after first {first}, sample {k}")
            if cmd.mode != M.RUN:
                assert cmd.flags & proto.CMD_FAULT, f"{controller}: left RUN without the fault flag"
                recovered = True
                break
            if tel.measurement_status in (proto.MeasurementStatus.FUSED, proto.MeasurementStatus.RESYNCED) and \
                    max(abs(e - s) for e, s in zip(tel.estimate[:4], plant.sent)) < 0.05:
                recovered = True
                break
        assert recovered, f"{controller} first {first}: the estimate never followed the plausible samples: {tel!r}"
        ok(fw.request(proto.Stop()))


@pytest.mark.parametrize("controller", ["ik", "lqr", "rhc"])
def test_only_implausible_samples_stop_the_run_with_a_fault(fw, controller):
    ok(fw.request(configure(controller, watchdog_s=1.0)))
    ok(fw.request(proto.Start(), timeout=60.0), proto.Started)
    plant = Follower(fw)
    plant.tick()
    stopped = None
    for k in range(40):  # watchdog_s * rate = 10 ticks without a usable sample
        cmd, _ = plant.tick(q=(40.0, 0.0, 40.0, 1.0), where=f"{controller} implausible {k}")
        if cmd.mode != M.RUN:
            stopped = (k, cmd)
            break
    assert stopped is not None, f"{controller}: 40 implausible samples and still in RUN"
    k, cmd = stopped
    assert cmd.mode == M.STOP and cmd.flags & proto.CMD_FAULT and cmd.flags & proto.CMD_SAFE
    assert cmd.velocity == (0.0, 0.0)
    assert fw.faults().stop_reason == proto.StopReason.NO_MEASUREMENT


@pytest.mark.parametrize("controller", ["ik", "lqr", "rhc"])
def test_only_refused_measurements_stop_the_run_by_the_no_measurement_rule(fw, controller):
    """Reserved flag bits are refused and handled as missing samples: a stream of nothing else
    stops the run after more than ceil(watchdog_s * rate_hz) of them, not at the watchdog."""
    watchdog_s, rate_hz = 2.0, 10.0
    limit = math.ceil(watchdog_s * rate_hz)  # 20: the 21st unusable tick in a row stops the run
    ok(fw.request(configure(controller, watchdog_s=watchdog_s, rate_hz=rate_hz)))
    ok(fw.request(proto.Start(), timeout=60.0), proto.Started)
    plant = Follower(fw, rate_hz=rate_hz)
    plant.tick()  # a plausible sample: the estimate starts, the count of unusable ticks is 0
    before = fw.faults()
    start = time.monotonic()
    stopped = None
    for k in range(limit + 5):
        where = f"{controller}: refused {k}"
        flags = RESERVED_MEASUREMENT_FLAGS[k % len(RESERVED_MEASUREMENT_FLAGS)]
        cmd, tel = refused_measurement(fw, plant.k, plant.k * plant.dt, plant.q, flags, where, settle=0.0)
        check_command(cmd, plant.limits, where)
        xr, r = cmd.target
        plant.q, plant.k = (xr, H0 - r, xr, r), plant.k + 1
        if cmd.mode != M.RUN:
            stopped = (k, cmd, tel)
            break
    elapsed = time.monotonic() - start
    assert stopped is not None, f"{controller}: {limit + 5} refused measurements and still in RUN"
    k, cmd, tel = stopped
    assert k == limit, f"{controller}: stopped at refused sample {k + 1}, expected {limit + 1}"
    assert cmd.mode == M.STOP and cmd.flags & proto.CMD_SAFE and cmd.flags & proto.CMD_FAULT, f"{cmd!r}"
    assert not cmd.flags & proto.CMD_WATCHDOG and cmd.velocity == (0.0, 0.0), f"{cmd!r}"
    assert tel is None
    # Sent as fast as the firmware answers: the stop comes from the tick count, long before
    # watchdog_s of wall time could pass (and no watchdog COMMAND came: seq 0 is never waited for).
    assert elapsed < watchdog_s, f"{controller}: took {elapsed:.2f} s, the watchdog is {watchdog_s} s"
    f = fw.faults()
    assert f.stop_reason == proto.StopReason.NO_MEASUREMENT, f"{controller}: stop_reason {f.stop_reason}"
    assert f.watchdog_trips == before.watchdog_trips
    assert f.bad_value == before.bad_value + limit + 1
    assert f.missing_measurements == before.missing_measurements + limit + 1
    assert mode_of(fw) == M.STOP
    assert fw.alive()


# --- ESTOP read during START's preparation ------------------------------------------------
@pytest.mark.parametrize("delay_s", [0.005, 0.02])
def test_estop_read_during_rhc_start_is_not_undone(fw, delay_s):
    """protocol.md section 9: an ESTOP is acted on as soon as its last byte is read, also while
    START prepares the controller. A MEASUREMENT sent together with that ESTOP (before it) must
    be answered in mode ESTOP, and START must not report success for a preparation it cut short."""
    msg = settings("rhc", horizon=300, duration_s=40.0, tolerance=1e-12).configure_message()
    ok(fw.request(msg))
    start_seq = fw.send(proto.Start())
    time.sleep(delay_s)  # the first 300-step window takes 11-20 ms to converge (to 1e-12)
    meas_seq, estop_seq = fw.next_seq(), fw.next_seq()
    fw.send_raw(proto.encode_frame(proto.Measurement(tick=0, time=0.0, flags=1, q=(0.0, 0.0, 0.0, 1.0)), meas_seq) +
                proto.encode_frame(proto.Estop(), estop_seq))
    started = fw.wait(start_seq, (proto.Started,), 30.0)
    cmd = fw.wait(meas_seq, (proto.Command,), 30.0)
    ok(fw.wait(estop_seq, (proto.Ack,), 30.0))
    assert started is not None and cmd is not None
    assert cmd.mode == M.ESTOP and cmd.velocity == (0.0, 0.0), \
        f"a MEASUREMENT read with an ESTOP was answered in mode {M(cmd.mode).name} (START replied {started!r})"
    if isinstance(started, proto.Started):  # only if the preparation was over before the ESTOP came
        # Over means converged: a window the ESTOP cut short would stop above the tolerance.
        # (Its compute time is no test: the 300-step window converges in 11-20 ms, about the
        # second delay, and the host's sleep and the firmware's clock do not start together.)
        assert abs(started.dcost) < 1e-12 and started.status == 0, \
            f"START answered STARTED for a preparation cut short by the ESTOP: {started!r}"
    else:
        refused(started, E.SOLVER_FAILED)
    assert mode_of(fw) == M.ESTOP


# --- 4. the streamed reference across runs (D4) ----------------------------------------------
def _stream(fw, xm, t_end=3.0, dt=0.1):
    n = int(round(t_end / dt)) + 1
    for i in range(n):
        fw.send(proto.ReferencePoint(time=i * dt, y=(xm, 0.0)))
    errors = [m for m in fw.quiet(0.3) if isinstance(m, proto.Error)]
    assert errors == [], f"reference points refused: {errors[:3]!r}"


@pytest.mark.parametrize("between", ["stop+configure", "reset+configure", "reset"])
def test_d4_two_streamed_runs_in_one_session(fw, between):
    for run, xm in enumerate((0.3, -0.3)):
        if run == 0 or between != "reset":
            ok(fw.request(configure("ik", flags=proto.CFG_STREAMED_REFERENCE)))
        _stream(fw, xm)  # from t = 0 both times
        ok(fw.request(proto.Start()), proto.Started)
        plant = Follower(fw)
        for _ in range(15):
            cmd, _ = plant.tick(where=f"run {run}")
        # IK follows the streamed payload position: the robot ends above xm.
        assert abs(cmd.target[0] - xm) < 0.05, f"run {run}: robot at {cmd.target[0]}, the stream says {xm}"
        ok(fw.request(proto.Stop()))
        if between.startswith("reset") or run == 1:
            ok(fw.request(proto.Reset()))
    assert fw.alive()
