"""Facts protocol.md states that a client written from the document alone relies on, held
against the crane's host firmware over its pty: the order of CONFIGURE's checks (the
document's list is generated from the schema), mode before values, the reference path and
the physical parameters refused by name, a refused START not counted as a solver failure,
the bounded count of a wild `tick`, resync counting, the first sample after START, the
clamp before any CONFIGURE, lost ticks against the watchdog and reference_overflow before
the first point held.
"""
from __future__ import annotations

import math
import re
import time

import pytest

from firmware_fixtures import configure_message, host_target
from virhc.codegen.protocol import SCHEMA
from virhc.host import protocol as proto
from virhc.paths import SOURCE_ROOT

E = proto.ErrorCode
F = proto.ConfigureField
REST_Q = (0.0, 0.0, 0.0, 1.0)  # the crane hanging at rest under x = 0 on 1 m of string
CONSTANTS = {c.name: c.value for c in SCHEMA.constants}


@pytest.fixture
def fw(built):
    target = host_target(built)
    yield target
    target.close()


def ask(link, msg, types=(proto.Ack,), timeout=30.0):
    """The reply to ``msg`` (an ERROR included), or None."""
    return link.wait(list(types), link.send(msg), timeout)


def faults(link) -> proto.Faults:
    return link.request(proto.GetFaults(), [proto.Faults])


def tick(link, k, q=REST_Q, t=None, rate=10.0, flags=proto.MEAS_VALID):
    """MEASUREMENT of tick k at time t (default k / rate) -> (COMMAND, TELEMETRY or None outside RUN)."""
    seq = link.send(proto.Measurement(tick=k, time=k / rate if t is None else t, flags=flags, q=q))
    cmd = link.wait([proto.Command], seq, 30.0)
    assert isinstance(cmd, proto.Command), cmd
    tel = link.wait([proto.Telemetry], seq, 30.0) if cmd.mode == proto.Mode.RUN else None
    return cmd, tel


def started(link, **cfg):
    assert isinstance(ask(link, configure_message(**cfg)), proto.Ack)
    assert isinstance(ask(link, proto.Start(), (proto.Started,)), proto.Started)


def documented_relation_order() -> list[int]:
    """The CONFIGURE fields of protocol.md section 9's generated list, in its order."""
    text = (SOURCE_ROOT / "runtime" / "protocol.md").read_text()
    block = text.split("<!-- BEGIN GENERATED: relations -->")[1].split("<!-- END GENERATED: relations -->")[0]
    return [int(i) for i in re.findall(r"^\d+\. `\w+` \(field (\d+)\)", block, re.M)]


def test_configure_names_the_first_failing_condition_in_the_documented_order(fw):
    # Four conditions broken at once; mending the one named each time walks the document's order.
    bad = {"budget_us": 200_000,                       # over the 100 ms period
           "reference": (0.5, 0.125, 2.5, 10.0, 1.6),  # starts on 1.6 m of string, limits end at 1.5
           "watchdog_s": 0.05,                         # shorter than a period
           "latency_s": 0.5}                           # longer than a period
    good = {k: getattr(configure_message(), k) for k in bad}
    named = []
    while True:
        reply = ask(fw.link, configure_message(**bad))
        if isinstance(reply, proto.Ack):
            break
        assert isinstance(reply, proto.Error) and reply.code == E.BAD_VALUE, reply
        named.append(reply.field)
        bad[SCHEMA.message("CONFIGURE").fields[reply.field].name] = good[
            SCHEMA.message("CONFIGURE").fields[reply.field].name]
    assert named == [F.BUDGET_US, F.REFERENCE, F.WATCHDOG_S, F.LATENCY_S]
    order = documented_relation_order()
    assert named == [i for i in order if i in named], (named, order)
    # A field outside its own range comes before every further condition.
    reply = ask(fw.link, configure_message(watchdog_s=0.0, reference=(0.5, 0.125, 2.5, 10.0, 1.6)))
    assert (reply.code, reply.field) == (E.BAD_VALUE, F.WATCHDOG_S), reply


def test_reference_path_beyond_the_model_is_refused_naming_reference(fw):
    # ry = 1 starts at r0 = 1 m but takes the string to 3 m at the bottom of the path.
    reply = ask(fw.link, configure_message(reference=(0.5, 1.0, 2.5, 10.0, 1.0)))
    assert isinstance(reply, proto.Error) and (reply.code, reply.field) == (E.BAD_VALUE, F.REFERENCE), reply
    assert "path" in reply.message
    # The path is checked over [0, duration_s] only, as protocol.md says: the same path taking
    # 100 s reaches its bottom at 50 s, after a duration_s of 10 s, and is accepted.
    reply = ask(fw.link, configure_message(reference=(0.5, 1.0, 2.5, 100.0, 1.0), duration_s=10.0))
    assert isinstance(reply, proto.Ack), reply
    assert isinstance(ask(fw.link, configure_message()), proto.Ack)


def test_mode_is_checked_before_values(fw):
    started(fw.link, controller=0)
    reply = ask(fw.link, configure_message(rate_hz=math.nan, reference=(0.5, 1.0, 2.5, 10.0, 1.0)))
    assert isinstance(reply, proto.Error) and reply.code == E.BAD_MODE and reply.field == proto.NO_FIELD, reply


def test_negative_parameters_are_refused_naming_params(fw):
    m, g, c, h0 = configure_message().params
    reply = ask(fw.link, configure_message(params=(-m, g, c, h0)))
    assert isinstance(reply, proto.Error) and (reply.code, reply.field) == (E.BAD_VALUE, F.PARAMS), reply


def test_start_refused_for_its_params_names_params_and_is_no_solver_failure(fw):
    # No payload mass: the VI has no step, though the model's own parameters step at 10 Hz.
    m, g, c, h0 = configure_message().params
    for controller in (0, 2):
        assert isinstance(ask(fw.link, configure_message(controller=controller, params=(0.0, g, c, h0))), proto.Ack)
        reply = ask(fw.link, proto.Start(), (proto.Started,))
        assert isinstance(reply, proto.Error) and (reply.code, reply.field) == (E.BAD_VALUE, F.PARAMS), reply
        assert len(reply.message) <= SCHEMA.message("ERROR").field("message").count
    f = faults(fw.link)
    assert f.solver_failures == 0 and f.bad_value == 2, f


def test_a_wild_tick_adds_a_bounded_count_and_repeated_ticks_none(fw):
    started(fw.link, controller=0)
    tick(fw.link, 0)
    tick(fw.link, 1)
    assert faults(fw.link).missing_measurements == 0
    # The run's clock stays sane (a time past max_time_s would reject the sample too).
    tick(fw.link, 2**31, t=0.2)
    bound = int(CONSTANTS["max_catch_up_ticks"]) + 1
    assert faults(fw.link).missing_measurements == bound
    tick(fw.link, 2**31 + 3, t=0.5)  # a gap of 3 within the catch-up limit: 2 lost
    assert faults(fw.link).missing_measurements == bound + 2
    for n, k in enumerate((2**31 + 3, 2**31 + 3, 5, 0)):  # repeated and earlier ticks: nothing lost
        cmd, tel = tick(fw.link, k, t=0.6 + 0.1 * n)
        assert cmd.mode == proto.Mode.RUN and tel is not None
    assert faults(fw.link).missing_measurements == bound + 2


def test_resync_is_the_third_far_sample_and_counts_in_estimator_resets(fw):
    started(fw.link, controller=0)
    statuses = [tick(fw.link, 0)[1].measurement_status, tick(fw.link, 1)[1].measurement_status]
    far = (0.6, 0.0, 0.0, 1.0)  # plausible, but 0.6 m from where the payload hangs
    statuses += [tick(fw.link, k, far)[1].measurement_status for k in (2, 3, 4)]
    S = proto.MeasurementStatus
    assert int(CONSTANTS["resync_after"]) == 3
    assert statuses == [S.FUSED, S.FUSED, S.REJECTED, S.REJECTED, S.RESYNCED], statuses
    f = faults(fw.link)
    assert (f.rejected_measurements, f.estimator_resets) == (2, 1), f


def test_first_sample_after_start_is_fused_at_rest_with_nis_nan(fw):
    started(fw.link, controller=0)
    _, first = tick(fw.link, 0)
    _, second = tick(fw.link, 1)
    assert first.measurement_status == proto.MeasurementStatus.FUSED and math.isnan(first.nis), first
    assert second.measurement_status == proto.MeasurementStatus.FUSED and math.isfinite(second.nis), second
    # At rest is the VI's discrete momentum of q held still: p_ym = -dt m g / 2, p_xm = 0.
    m, g, _, _ = configure_message().params
    dt = 1.0 / configure_message().rate_hz
    assert first.estimate[:4] == REST_Q
    assert first.estimate[4] == pytest.approx(0.0, abs=1e-15)
    assert first.estimate[5] == pytest.approx(-dt * m * g / 2, rel=1e-12)


def test_outside_run_before_configure_targets_are_clamped_to_the_model_limits(fw):
    info = fw.info
    cmd, tel = tick(fw.link, 0, q=(1.2, -0.6, 1.2, 1.6))  # robot and string beyond the model's limits
    assert tel is None and cmd.mode == proto.Mode.IDLE and cmd.velocity == (0.0, 0.0)
    assert cmd.target == (info.input_max[0], info.input_max[1]), cmd


STILL = (0.0, 0.0, 2.5, 10.0, 1.0)  # a superellipse of no size: the reference rests at REST_Q


def test_lost_ticks_against_the_watchdog_and_the_no_measurement_stop(fw):
    started(fw.link, controller=0, watchdog_s=0.3, reference=STILL)
    tick(fw.link, 0)
    # Faster than real time, four lost ticks are lost ticks: the good sample after them runs.
    cmd, tel = tick(fw.link, 5)
    assert cmd.mode == proto.Mode.RUN and tel is not None and tel.measurement_status == proto.MeasurementStatus.FUSED
    assert faults(fw.link).missing_measurements == 4
    # Four lost ticks and then a sample the estimator cannot use: more than
    # ceil(watchdog_s * rate_hz) ticks in a row without one stop the run at that sample,
    # whose COMMAND (mode STOP, safe and fault) gets no TELEMETRY.
    cmd, tel = tick(fw.link, 10, q=(0.6, 0.0, 0.0, 1.0))
    assert cmd.mode == proto.Mode.STOP and cmd.flags & proto.CMD_FAULT and tel is None, cmd
    assert fw.link.wait([proto.Telemetry], None, 0.3) is None
    assert faults(fw.link).stop_reason == proto.StopReason.NO_MEASUREMENT
    # In real time four lost ticks are 0.5 s of silence: the watchdog stops the run first,
    # and the next sample finds the firmware in STOP.
    started(fw.link, controller=0, watchdog_s=0.3, reference=STILL)
    tick(fw.link, 0)
    watchdog = fw.link.wait([proto.Command], 0, 3.0)
    assert watchdog is not None and watchdog.flags & proto.CMD_WATCHDOG and watchdog.mode == proto.Mode.STOP
    cmd, tel = tick(fw.link, 5)
    assert cmd.mode == proto.Mode.STOP and tel is None
    assert faults(fw.link).stop_reason == proto.StopReason.WATCHDOG


def test_reference_overflow_counts_every_drop_before_the_first_point(fw):
    cap = fw.info.reference_capacity
    assert isinstance(ask(fw.link, configure_message(controller=0, flags=proto.CFG_STREAMED_REFERENCE)), proto.Ack)
    extra = 5
    for k in range(cap + extra):  # all ahead of the run time 0
        fw.link.send(proto.ReferencePoint(time=1.0 + k * 0.01, y=(0.0, 0.0)))
        if k % 64 == 0:
            time.sleep(0.005)  # let the pty drain
    assert faults(fw.link).reference_overflow == extra


def test_every_field_index_the_document_quotes_is_the_schema_s():
    # "`time` (0)", "`flags` (2)": a field named with its index must be that request field.
    text = (SOURCE_ROOT / "runtime" / "protocol.md").read_text()
    indices = {(f.name, i) for m in SCHEMA.messages if m.to_device for i, f in enumerate(m.fields)}
    quoted = set(re.findall(r"`(\w+)` \((\d+)\)", text))
    assert quoted, "the document quotes no field index"
    wrong = sorted((name, int(i)) for name, i in quoted if (name, int(i)) not in indices)
    assert wrong == [], f"protocol.md names fields by indices the schema does not give them: {wrong}"
