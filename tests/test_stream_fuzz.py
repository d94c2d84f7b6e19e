"""Stream fuzzing of the ASan+UBSan host firmware over its pty (tests/stream_fuzz.py).

>= 1e5 random and mutated frames in batches of 2000; after every batch the firmware still
answers HELLO, every FAULTS it sent equals the model of exactly the bytes sent (link
counters from virhc.host.protocol.FrameDecoder, message counters from the firmware's rules),
every reply is the one the rules ask for, every COMMAND is finite and within the limits;
at the end it exits 0 on SIGTERM with no sanitizer report on stderr.

The ASan binary is VIRHC_ASAN_BUILD_DIR/bin/crane_fw (default build-asan/, what
`make sanitize` builds); when it is missing these tests fail saying how to build it
(VIRHC_SKIP_ASAN=1 skips them instead).
"""
from __future__ import annotations

import pytest

import stream_fuzz as sf
from virhc.host import protocol as proto

FRAMES = 100_000


@pytest.fixture(scope="module")
def asan_fw():
    return sf.require_asan_firmware()


def _assert_clean(report: sf.FuzzReport) -> None:
    print("\n" + report.summary())
    assert report.sanitizer is None, f"sanitizer report on crane_fw's stderr:\n{report.sanitizer}"
    assert report.mismatch is None, report.mismatch
    assert report.violation_count == 0, f"{report.violation_count} COMMAND violations, e.g. {report.violations[:5]}"
    assert report.exit_status == 0, f"crane_fw exited with {report.exit_status}"
    assert not any(report.reply_link_errors.values()), f"damaged frames from the firmware: {report.reply_link_errors}"


def test_stream_fuzz_1e5_frames_against_asan_firmware(asan_fw):
    report = sf.fuzz(sf.PtyDevice(asan_fw), FRAMES, seed=1, batch_frames=2000)
    _assert_clean(report)
    assert report.frames == FRAMES
    assert report.faults_compared >= report.batches  # at least the probe of every batch
    f = report.final_faults
    # Every kind of damage happened and was counted.
    for name in ("frames_ok", "cobs_errors", "crc_errors", "short_frames", "oversize_frames", "version_errors",
                 "unknown_type", "bad_length", "bad_value", "bad_mode"):
        assert f[name] > 0, name
    # The run phase happened: measurements were answered by TELEMETRY.
    assert report.replies.get("Telemetry", 0) > 100
    # Every refusal the protocol names a field for was seen: MEASUREMENT reserved flag bits,
    # REFERENCE_POINT time / y, CONFIGURE reserved flag bits (and unknown controllers).
    for key in ("MEASUREMENT.flags", "REFERENCE_POINT.time", "REFERENCE_POINT.y",
                "CONFIGURE.flags"):
        assert report.refusals.get(key, 0) > 0, (key, report.refusals)


@pytest.mark.parametrize("controller", ["lqr", "rhc", "full-fb"])
def test_stream_fuzz_while_other_controllers_run(asan_fw, controller):
    """The same with LQR, RHC (the optimizer on every measurement) or full-horizon feedback in RUN."""
    report = sf.fuzz(sf.PtyDevice(asan_fw), 20_000, seed=7, batch_frames=2000, controller=controller)
    _assert_clean(report)
    assert report.replies.get("Telemetry", 0) > 100


def test_device_to_host_types_are_refused_as_unknown_type(asan_fw):
    """protocol.md section 5: a device -> host type is unknown_type for the firmware, whatever its length."""
    dev = sf.PtyDevice(asan_fw)
    try:
        fz = sf.StreamFuzzer(dev)
        fz._total = 1
        fz._configured_sent = True
        ack3 = sf.frame(int(proto.MsgType.ACK), 8, b"\x04\x08\x00")  # the reject_bad_length vector
        ack2 = sf.msg_frame(proto.Ack(acked_type=4, acked_seq=4), 9)
        data = ack3 + ack2 + b"\x00" + sf.msg_frame(proto.Hello(), sf.PROBE_HELLO_SEQ) + \
            sf.msg_frame(proto.GetFaults(), sf.PROBE_FAULTS_SEQ)
        dev.write(data)
        replies = fz._collect()
        errors = [r.message for r in replies if isinstance(r.message, proto.Error)]
        assert [(e.request_seq, e.code) for e in errors] == [(8, proto.ErrorCode.UNKNOWN_TYPE),
                                                              (9, proto.ErrorCode.UNKNOWN_TYPE)]
        faults = replies[-1].message
        assert (faults.unknown_type, faults.bad_length) == (2, 0)
    finally:
        status, stderr = dev.close()
    assert sf.sanitizer_report(stderr) is None and status == 0
