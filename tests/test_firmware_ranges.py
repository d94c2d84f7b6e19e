"""The ranges and defaults the schema documents (virhc/codegen/protocol/catalog.py, protocol.md
section 8), against the host firmware over its pty.

* CONFIGURE: every field with a machine check (a range, per-element segments, an enum or a
  flags set), element by element: the schema's default message with that one element just
  outside its bound (the next double past a closed bound, the bound itself when it is open),
  NaN and the infinities, is refused with ERROR bad_value naming the field's index and its
  range; just inside (the bound, or the next double inside an open one) it is ACKed. Where a
  bound cannot be accepted alone because of a relation between fields (section 9,
  runtime/core/config.cpp), the test says so: alone it is refused by the relation, not by
  the range, and with the other fields moved it is accepted (or, where no setting of the
  other fields can make the bound itself valid, the nearest value that can be is).
* The default CONFIGURE (every field at the schema's default) is ACKed and START gives
  STARTED.
* MEASUREMENT: every reserved flag bit is refused (bad_value, field 2), and the sample is
  then handled as one flagged missing: its COMMAND follows the ERROR (and in RUN its
  TELEMETRY, measurement_status missing, counted in missing_measurements); flags 0 and 1
  give a COMMAND.
* REFERENCE_POINT: time, xm, ym at and just past their bounds; a point not later than the
  last is refused naming time.
"""
from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import pytest

from virhc.codegen.protocol import SCHEMA
from firmware_fixtures import host_target
from virhc.host import protocol as proto

E = proto.ErrorCode
CONFIGURE = SCHEMA.message("CONFIGURE")
UP, DOWN = math.inf, -math.inf


@pytest.fixture(scope="module")
def fw(built):
    target = host_target(built)
    yield target
    target.close()


def reply(link, msg, types=(proto.Ack, proto.Started, proto.Command), timeout=5.0):
    seq = link.send(msg)
    got = link.wait(list(types), seq, timeout)
    assert got is not None, f"no reply to {type(msg).__name__}"
    return got


def assert_refused(got, field: int, range_text: str | None = None, code=E.BAD_VALUE) -> None:
    assert isinstance(got, proto.Error), f"expected ERROR {code.name} field {field}, got {got!r}"
    assert (got.code, got.field) == (code, field), \
        f"expected ERROR {code.name} field {field}, got {E(got.code).name} field {got.field}: {got.message}"
    if range_text is not None:
        assert range_text in got.message, got.message


def assert_acked(got, msg) -> None:
    assert isinstance(got, proto.Ack), f"expected ACK, got {got!r}"
    assert got.acked_type == int(type(msg).TYPE)


def with_element(msg: proto.Configure, name: str, element: int | None, value: Any, **others) -> proto.Configure:
    """``msg`` with one field (or one element of an array field) set, and ``others`` too.
    ``others`` keys are field names or ``field[i]`` for one element."""
    out = replace(msg)
    items = [(name, element, value)]
    for key, v in others.items():
        if "__" in key:  # limits__2 = limits[2]
            field, i = key.split("__")
            items.append((field, int(i), v))
        else:
            items.append((key, None, v))
    for field, i, v in items:
        if i is None:
            setattr(out, field, v)
        else:
            arr = list(getattr(out, field))
            arr[i] = v
            setattr(out, field, tuple(arr))
    return out


# --- the cases, from the schema -----------------------------------------------------------------
def checked_fields() -> list[str]:
    return [f.name for f in CONFIGURE.fields if f.range or f.segments or f.enum or f.flags]


def range_cases() -> list[tuple[str, int | None, str, float, object]]:
    """(field, element or None, label, value, range) for every bound of every ranged element:
    label 'out_lo' / 'out_hi' / 'nan' / '+inf' / '-inf' (refused) or 'in_lo' / 'in_hi'."""
    cases = []
    for f in CONFIGURE.fields:
        if not (f.range or f.segments):
            continue
        for i, rng in enumerate(f.element_ranges(proto.DIMS)):
            el = i if f.is_array else None
            out_lo = rng.lo if rng.lo_open else math.nextafter(rng.lo, DOWN)
            out_hi = rng.hi if rng.hi_open else math.nextafter(rng.hi, UP)
            in_lo = math.nextafter(rng.lo, UP) if rng.lo_open else rng.lo
            in_hi = math.nextafter(rng.hi, DOWN) if rng.hi_open else rng.hi
            for label, v in (("out_lo", out_lo), ("out_hi", out_hi), ("nan", math.nan), ("+inf", UP),
                             ("-inf", DOWN), ("in_lo", in_lo), ("in_hi", in_hi)):
                cases.append((f.name, el, label, v, rng))
    return cases


RANGE_CASES = range_cases()

# Bounds a relation between fields (runtime/core/config.cpp) keeps from being accepted with
# every other field at its default: (field, element, side) ->
#   (field index the relation refuses, value to accept instead (None: the bound itself), the
#    other fields that make it acceptable, why).
F = proto.ConfigureField
NEXT_AFTER_200HZ_PERIOD = math.nextafter(1.0 / 200.0, UP)
RELATIONS: dict[tuple[str, int | None, str], tuple[int, float | None, dict, str]] = {
    ("rate_hz", None, "in_lo"): (
        F.WATCHDOG_S, None, {"watchdog_s": 2.0},
        "watchdog_s (default 1 s) must be longer than the period, 1 s at 1 Hz"),
    ("duration_s", None, "in_lo"): (
        F.WATCHDOG_S, NEXT_AFTER_200HZ_PERIOD, {"rate_hz": 200.0, "watchdog_s": NEXT_AFTER_200HZ_PERIOD},
        "watchdog_s must be in (1/rate_hz, duration_s]: a duration of 5e-324 s leaves no watchdog; the "
        "shortest duration possible is just over the shortest period (1/200 s)"),
    # The crane's limits: within its plausibility bounds (xr in [-1.25, 1.25] m, r in
    # [0.001, 1.75] m, docs/models.md), min < max, and the built-in path's start (xr = 0,
    # r = r0 = 1 m by default) within them.
    ("limits", 0, "in_lo"): (
        F.LIMITS, -1.25, {}, "xr_min is at least the model's bound -1.25 m"),
    ("limits", 0, "in_hi"): (
        F.LIMITS, 0.0, {}, "xr_min <= the path's start at xr = 0: the largest xr_min is 0"),
    ("limits", 1, "in_lo"): (
        F.LIMITS, 0.01, {}, "xr_max > the path's start at xr = 0 (5e-14 m)"),
    ("limits", 1, "in_hi"): (
        F.LIMITS, 1.25, {}, "xr_max is at most the model's bound 1.25 m"),
    ("limits", 2, "in_lo"): (
        F.LIMITS, 0.001, {}, "r_min is at least the model's bound 1 mm (a string has a length)"),
    ("limits", 2, "in_hi"): (
        F.LIMITS, 1.5, {"limits__3": 1.75, "reference__4": 1.5},
        "r_min < r_max <= 1.75 m, and r0 within [r_min, r_max]"),
    ("limits", 3, "in_lo"): (
        F.LIMITS, 0.5, {"limits__2": 0.25, "reference__4": 0.5},
        "r_max > r_min >= 1 mm, and r0 within [r_min, r_max]"),
    ("limits", 3, "in_hi"): (
        F.LIMITS, 1.75, {}, "r_max is at most the model's bound 1.75 m"),
    ("limits", 4, "in_hi"): (
        F.LIMITS, 3.0, {}, "the robot's speed limit is at most the model's, 3 m/s"),
    ("limits", 5, "in_hi"): (
        F.LIMITS, 2.0, {}, "the winch's speed limit is at most the model's, 2 m/s"),
    # The superellipse's parameters: each within the crane's range for it (docs/models.md), and
    # the path they make within the plausibility bounds (protocol.md section 9).
    ("reference", 0, "in_lo"): (F.REFERENCE, 0.0, {}, "rx is in [0, 5] m"),
    ("reference", 0, "in_hi"): (
        F.REFERENCE, 1.25, {}, "rx is in [0, 5] m, but the path's robot (xr = xm = +-rx) stays within "
        "[-1.25, 1.25] m"),
    ("reference", 1, "in_lo"): (F.REFERENCE, 0.0, {}, "ry is in [0, 5] m"),
    ("reference", 1, "in_hi"): (
        F.REFERENCE, 0.375, {}, "ry is in [0, 5] m, but the path's string (r0 + 2 ry at its bottom) stays "
        "within 1.75 m"),
    ("reference", 2, "in_lo"): (F.REFERENCE, 0.1, {}, "n is in [0.1, 100]"),
    ("reference", 2, "in_hi"): (F.REFERENCE, 100.0, {}, "n is in [0.1, 100]"),
    ("reference", 3, "in_lo"): (F.REFERENCE, 0.1, {}, "tper is in [0.1, 3600] s"),
    ("reference", 3, "in_hi"): (F.REFERENCE, 3600.0, {}, "tper is in [0.1, 3600] s"),
    ("reference", 4, "in_lo"): (
        F.REFERENCE, 0.25, {"limits__2": 0.25}, "r0 >= 1 mm and within [r_min, r_max] (default r_min 0.3 m)"),
    ("reference", 4, "in_hi"): (
        F.REFERENCE, 1.5, {}, "r0 within [r_min, r_max] (default r_max 1.5 m)"),
    # The rail height moves the whole path: its top, h0 - r0, stays within the 5 m workspace.
    ("params", 3, "in_hi"): (
        F.REFERENCE, 6.0, {}, "h0 is in [0, 1e6] m, but the path's payload (h0 - r0 at its top) stays within 5 m"),
    ("watchdog_s", None, "in_lo"): (
        F.WATCHDOG_S, NEXT_AFTER_200HZ_PERIOD, {"rate_hz": 200.0},
        "watchdog_s must be longer than the period (at most 200 Hz): 5e-324 s is never accepted"),
    ("watchdog_s", None, "in_hi"): (
        F.WATCHDOG_S, None, {"duration_s": 60.0},
        "watchdog_s must be at most duration_s (default 10 s)"),
    ("latency_s", None, "in_hi"): (
        F.LATENCY_S, None, {"rate_hz": 1.0, "watchdog_s": 2.0},
        "latency_s must be at most one period: 1 s at 1 Hz (whose watchdog must exceed 1 s)"),
}


def _id(case) -> str:
    name, el, label, v, _ = case
    return f"{name}{'' if el is None else f'[{el}]'}-{label}"


def test_every_checked_field_and_relation_is_covered():
    """No field is skipped: every field with a machine check has range / code cases here, the
    others have none in the schema (their checks are relations, tested below), and every
    relation entry names a real case."""
    ranged = {name for name, *_ in RANGE_CASES}
    assert ranged | {"controller", "flags"} == set(checked_fields())
    assert {f.name for f in CONFIGURE.fields} - set(checked_fields()) == {"horizon", "max_iterations", "budget_us", "substeps"}
    labels = {(name, el, label) for name, el, label, _, _ in RANGE_CASES}
    assert set(RELATIONS) <= labels
    # Each element: 5 refused values and 2 accepted ones.
    n_elements = sum(len(f.element_ranges(proto.DIMS)) for f in CONFIGURE.fields if f.range or f.segments)
    assert len(RANGE_CASES) == 7 * n_elements


def test_default_configure_is_acked_and_starts(fw):
    link = fw.link
    default = proto.Configure()
    assert proto.refusal(default) is None
    assert_acked(reply(link, default), default)
    started = reply(link, proto.Start(), timeout=30.0)
    assert isinstance(started, proto.Started), f"expected STARTED, got {started!r}"
    assert started.controller == default.controller == proto.Controller.RHC
    assert isinstance(reply(link, proto.Stop()), proto.Ack)
    assert isinstance(reply(link, proto.Reset()), proto.Ack)


@pytest.mark.parametrize("case", RANGE_CASES, ids=[_id(c) for c in RANGE_CASES])
def test_configure_range_bound(fw, case):
    name, el, label, value, rng = case
    index = CONFIGURE.index(name)
    default = proto.Configure()
    msg = with_element(default, name, el, value)
    if not label.startswith("in_"):
        assert proto.refusal(msg) == (index, name)
        assert_refused(reply(fw.link, msg), index, rng.text())
        return
    assert rng.contains(value)
    relation = RELATIONS.get((name, el, label))
    if relation is None:
        assert_acked(reply(fw.link, msg), msg)
        return
    # Within its own range but refused by a relation (the range's text is not the reason).
    field, instead, others, why = relation
    assert proto.refusal(msg) is None, why
    got = reply(fw.link, msg)
    assert_refused(got, int(field))
    assert rng.text() not in got.message, f"{why}: refused for its own range: {got.message}"
    # Accepted once the other fields allow it (at the bound, or as near as any setting allows).
    accepted = with_element(default, name, el, value if instead is None else instead, **others)
    assert proto.refusal(accepted) is None
    assert_acked(reply(fw.link, accepted), accepted)


@pytest.mark.parametrize("value, ok", [(v, True) for v in SCHEMA.enum("Controller").values()]
                         + [(max(SCHEMA.enum("Controller").values()) + 1, False), (255, False)])
def test_configure_controller_codes(fw, value, ok):
    msg = proto.Configure(controller=value)
    if ok:
        assert_acked(reply(fw.link, msg), msg)
    else:
        assert_refused(reply(fw.link, msg), CONFIGURE.index("controller"))


@pytest.mark.parametrize("bits", [0, *SCHEMA.enum("ConfigureFlags").values(), SCHEMA.enum("ConfigureFlags").mask,
                                  *(1 << b for b in range(8) if not (1 << b) & SCHEMA.enum("ConfigureFlags").mask)])
def test_configure_flag_bits(fw, bits):
    msg = proto.Configure(flags=bits)
    if bits & ~SCHEMA.enum("ConfigureFlags").mask:
        assert_refused(reply(fw.link, msg), CONFIGURE.index("flags"))
    else:
        assert_acked(reply(fw.link, msg), msg)


@pytest.mark.parametrize("overrides, code, field", [
    # The fields without an own range: their checks are relations or capacities.
    ({"controller": 2, "horizon": 0}, E.BAD_VALUE, F.HORIZON),
    ({"controller": 2, "horizon": 0xFFFF}, E.OVER_CAPACITY, F.HORIZON),
    ({"controller": 0, "horizon": 0}, None, None),  # horizon is RHC's only
    ({"max_iterations": 0xFFFF}, None, None),
    ({"budget_us": 100_000}, None, None),  # the whole period at 10 Hz
    ({"budget_us": 100_001}, E.BAD_VALUE, F.BUDGET_US),
])
def test_configure_fields_without_an_own_range(fw, overrides, code, field):
    msg = proto.Configure(**overrides)
    assert proto.refusal(msg) is None
    got = reply(fw.link, msg)
    if code is None:
        assert_acked(got, msg)
    else:
        assert_refused(got, int(field), code=code)


# --- MEASUREMENT ----------------------------------------------------------------------------------
def faults(link) -> proto.Faults:
    got = reply(link, proto.GetFaults(), types=(proto.Faults,))
    assert isinstance(got, proto.Faults)
    return got


def measurement(tick: int, flags: int = proto.MEAS_VALID) -> proto.Measurement:
    return proto.Measurement(tick=tick, time=0.1 * tick, flags=flags, q=(0.0, 0.0, 0.0, 1.0))


def refused_measurement(link, tick: int, flags: int):
    """A MEASUREMENT with reserved flag bits: ERROR bad_value naming flags (field 2) first, then
    the COMMAND of a missing sample for the same seq and tick (and in RUN its TELEMETRY,
    measurement_status missing). Returns (COMMAND, TELEMETRY or None)."""
    seq = link.send(measurement(tick, flags))
    got = link.wait([proto.Command, proto.Telemetry], seq, 5.0)
    assert_refused(got, SCHEMA.message("MEASUREMENT").index("flags"))
    assert "flags" in got.message
    assert got.request_seq == seq and got.request_type == int(proto.MsgType.MEASUREMENT)
    cmd = link.wait([proto.Command], seq, 5.0)
    assert isinstance(cmd, proto.Command), f"flags 0x{flags:02x}: no COMMAND after the ERROR: {cmd!r}"
    assert cmd.tick == tick
    tel = None
    if cmd.mode == proto.Mode.RUN:
        tel = link.wait([proto.Telemetry], seq, 3.0)
        assert isinstance(tel, proto.Telemetry) and tel.tick == tick, f"flags 0x{flags:02x}: {tel!r}"
        assert tel.measurement_status == proto.MeasurementStatus.MISSING, tel
    return cmd, tel


def test_measurement_reserved_flag_bits_outside_run(fw):
    link = fw.link
    mask = SCHEMA.enum("MeasurementFlags").mask
    index = SCHEMA.message("MEASUREMENT").index("flags")
    assert index == 2
    before = faults(link)
    reserved = [1 << b for b in range(8) if not (1 << b) & mask]
    assert reserved == [2, 4, 8, 16, 32, 64, 128]
    for bits in reserved + [mask | 0x80, 0xFF]:  # refused, then the zero-velocity hold
        cmd, tel = refused_measurement(link, 3, bits)
        assert tel is None and cmd.mode != proto.Mode.RUN and cmd.velocity == (0.0, 0.0), cmd
    for bits in (0, proto.MEAS_VALID):  # missing, valid: a COMMAND (zero velocity outside RUN)
        got = reply(link, measurement(3, bits), types=(proto.Command,))
        assert isinstance(got, proto.Command) and got.tick == 3 and got.velocity == (0.0, 0.0)
    after = faults(link)
    assert after.bad_value == before.bad_value + len(reserved) + 2
    assert after.missing_measurements == before.missing_measurements  # no estimator outside RUN
    assert not [p for p in link.take_others() if isinstance(p.message, (proto.Command, proto.Error))]


def test_measurement_with_reserved_bits_counts_as_missing_in_run(fw):
    """In RUN the refused tick is handled as a sample flagged missing: ERROR, then its COMMAND
    (mode RUN) and TELEMETRY (measurement_status missing), missing_measurements + 1; the next
    measurement's tick shows no gap (the refused tick was not lost)."""
    link = fw.link
    msg = proto.Configure(controller=int(proto.Controller.IK))
    assert_acked(reply(link, msg), msg)
    assert isinstance(reply(link, proto.Start(), timeout=10.0), proto.Started)
    try:
        assert isinstance(reply(link, measurement(0), types=(proto.Command,)), proto.Command)
        assert isinstance(link.wait([proto.Telemetry], None, 3.0), proto.Telemetry)
        tick = 1
        for bits in (proto.MEAS_VALID | 0x40, 0x02, 0xFF):
            before = faults(link)
            cmd, tel = refused_measurement(link, tick, bits)
            assert cmd.mode == proto.Mode.RUN and tel is not None, cmd
            assert all(math.isfinite(v) for v in cmd.velocity + cmd.target), cmd
            refused = faults(link)
            assert refused.bad_value == before.bad_value + 1
            assert refused.missing_measurements == before.missing_measurements + 1  # this tick: missing
            cmd = reply(link, measurement(tick + 1), types=(proto.Command,))
            assert isinstance(cmd, proto.Command) and cmd.tick == tick + 1 and cmd.mode == proto.Mode.RUN
            tel = link.wait([proto.Telemetry], None, 3.0)
            assert isinstance(tel, proto.Telemetry) and tel.tick == tick + 1
            after = faults(link)
            assert after.bad_value == before.bad_value + 1
            assert after.missing_measurements == before.missing_measurements + 1  # no gap before tick + 1
            tick += 2
        others = [p.message for p in link.take_others()]
        assert not [m for m in others if isinstance(m, (proto.Command, proto.Telemetry, proto.Error))], others
    finally:
        assert isinstance(reply(link, proto.Stop()), proto.Ack)
        assert isinstance(reply(link, proto.Reset()), proto.Ack)


# --- REFERENCE_POINT --------------------------------------------------------------------------------
def quiet_or_refused(link, msg):
    """REFERENCE_POINT has no ACK: its ERROR, or None when a HELLO sent after it is answered
    first (the firmware handles frames in order)."""
    seq = link.send(msg)
    hello = link.send(proto.Hello())
    got = link.wait([proto.Info], None, 5.0)
    if isinstance(got, proto.Error) and got.request_seq == seq:
        info = link.wait([proto.Info], hello, 5.0)
        assert isinstance(info, proto.Info)
        return got
    assert isinstance(got, proto.Info), f"expected INFO after the point, got {got!r}"
    return None


def test_reference_point_bounds(fw):
    link = fw.link
    rp = SCHEMA.message("REFERENCE_POINT")
    assert [rp.index(n) for n in ("time", "y")] == [0, 1]
    assert isinstance(reply(link, proto.Reset()), proto.Ack)  # no points kept
    time_range = rp.field("time").range
    y_range = rp.field("y").range
    ny = proto.DIMS["ny"]
    # time below its range (and not finite): refused naming time, for its range.
    for t in (math.nextafter(time_range.lo, DOWN), -1.0, math.nan, UP, DOWN):
        got = quiet_or_refused(link, proto.ReferencePoint(time=t, y=(0.0,) * ny))
        assert got is not None, t
        assert_refused(got, 0, time_range.text())
    assert quiet_or_refused(link, proto.ReferencePoint(time=time_range.lo, y=(0.0,) * ny)) is None
    t = 1.0
    index = rp.index("y")

    def point(t, i, v):
        y = [0.0] * ny
        y[i] = v
        return proto.ReferencePoint(time=t, y=tuple(y))
    for i in range(ny):  # every element of the output, each bound
        for v in (math.nextafter(y_range.lo, DOWN), math.nextafter(y_range.hi, UP), math.nan, UP, DOWN):
            got = quiet_or_refused(link, point(t, i, v))
            assert got is not None, (i, v)
            assert_refused(got, index, y_range.text())
        for v in (y_range.lo, y_range.hi):
            t += 1.0
            assert quiet_or_refused(link, point(t, i, v)) is None, (i, v)
    # Not later than the last point kept: refused naming time (not for its range).
    for same_or_earlier in (t, t - 0.5, 0.0):
        got = quiet_or_refused(link, proto.ReferencePoint(time=same_or_earlier))
        assert got is not None
        assert_refused(got, 0)
        assert time_range.text() not in got.message
    # The upper bound of time is accepted, the next double is not.
    assert quiet_or_refused(link, proto.ReferencePoint(time=time_range.hi)) is None
    got = quiet_or_refused(link, proto.ReferencePoint(time=math.nextafter(time_range.hi, UP)))
    assert got is not None
    assert_refused(got, 0, time_range.text())
    assert isinstance(reply(link, proto.Reset()), proto.Ack)
    # After RESET the ring is empty: time 0 is accepted again.
    assert quiet_or_refused(link, proto.ReferencePoint(time=0.0)) is None
