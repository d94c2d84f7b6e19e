"""The virhc serial protocol: every message, field, range, default and code, once.

Everything else is generated from this file by ``python -m virhc codegen`` (and checked by
``python -m virhc codegen --check``): the firmware's C++ structs, codecs, validators and enums
(runtime/protocol/generated/), the Python codec (virhc/host/protocol.py interprets this schema at
import), protocol.md's tables and the shared test vectors. Adding a CONFIGURE field is one
edit here plus regeneration (``tests/test_protocol_schema.py`` shows it on a copy); the
controller then uses the value through runtime/core/config_message.cpp, whose static_assert
on the field count fails the build until it does.

Array counts name model dimensions: nq configurations, nx states, nu inputs, np physical
parameters, ny tracked outputs, nr parameters of the model's built-in reference, nyc entries of
the cost output (INFO reports them). State order is [q, p_dynamic, v_kinematic]; input order is the kinematic configurations.
The crane's: q = (xm, ym, xr, r), x = (xm, ym, xr, r, p_xm, p_ym, v_xr, v_r), u = (xr, r),
y = (xm, ym). Field documentation stays model-neutral: it is emitted into the runtime.
"""
from __future__ import annotations

from .schema import MODEL_DEFAULT, Constant, EnumDef, Field, Member, Message, Range, Schema

VERSION = 8
NO_FIELD = 255  # ERROR.field when no field is to blame
MAX_PACKET = 1024  # bytes of header + payload + CRC; the longest CONFIGURE of any model must fit
# Its worst-case COBS size (before the 0x00 delimiter): one code byte per started 254-byte run,
# as cobs_max_encoded() in runtime/protocol/cobs.hpp and virhc/host/protocol.py.
MAX_ENCODED = MAX_PACKET + MAX_PACKET // 254 + 1
WORKSPACE_M = Constant("workspace_m", 5.0, "m", "bound of every position the firmware accepts, measured or "
                       "referenced: abs(value) <= workspace_m")
MAX_TIME_S = Constant("max_time_s", 1e6, "s", "largest run time a MEASUREMENT or REFERENCE_POINT may carry")
PLAUSIBLE_MARGIN = Constant("plausible_margin_m", 0.25, "input units", "how far outside its configured limits "
                            "a measured kinematic configuration is still plausible")
INNOVATION_GATE = Constant("innovation_gate", 0.25, "configuration units", "a plausible sample further than this "
                          "(any component) from the EKF's prediction is too far: rejected, not fused")
RESYNC_AFTER = Constant("resync_after", 3, "samples", "the EKF restarts around the resync_after-th sample in a "
                        "row that is too far from its prediction (the ones before it are rejected)")
MAX_CATCH_UP_TICKS = Constant("max_catch_up_ticks", 32, "ticks", "longest `tick` gap whose lost ticks the estimate "
                              "is predicted over; after a longer gap it starts again from the sample. A gap of d "
                              "counts min(d - 1, max_catch_up_ticks + 1) in `missing_measurements`")
REFERENCE_PATH_SAMPLES = Constant("reference_path_samples", 256, "intervals", "CONFIGURE checks the built-in "
                                  "reference at reference_path_samples + 1 evenly spaced times over [0, `duration_s`]")
WORKSPACE = Range(-WORKSPACE_M.value, WORKSPACE_M.value)
TIME = Range(0.0, MAX_TIME_S.value)
WEIGHT = Range(0.0, 1e6)

# What a client sends when it has no better value (virhc/host/settings.py uses these). Arrays sized
# by the model take their defaults from the model description (MODEL_DEFAULT: its limits,
# params, tuning and built-in reference, see virhc.codegen.protocol.model_defaults).


def _m(name: str, value: int, doc: str = "") -> Member:
    return Member(name, value, doc)


ENUMS = (
    EnumDef("ErrorCode", "ERROR `code`: why a request was refused", (
        _m("bad_length", 1, "payload length wrong for a type the receiver accepts"),
        _m("unknown_type", 2, "type the receiver does not accept: not in the catalog, or of the other "
                              "direction (whatever its length)"),
        _m("bad_version", 3, "packet version is not this protocol's"),
        _m("bad_value", 4, "a field out of its range, not finite, an unknown code or a reserved bit set; "
                           "`field` names it"),
        _m("bad_mode", 5, "request not allowed in the current mode"),
        _m("not_configured", 6, "START without an accepted CONFIGURE"),
        _m("solver_failed", 7, "preparation failed (e.g. the full-horizon optimization), or an ESTOP "
                               "preempted it"),
        _m("over_capacity", 8, "a size exceeds what the firmware was built for (e.g. `horizon` > "
                               "`horizon_capacity`); `field` names it"),
    )),
    EnumDef("Controller", "CONFIGURE `controller`, STARTED `controller`", (
        _m("ik", 0, "inverse kinematics of the reference"),
        _m("lqr", 1, "LQR about the reference, gain from the DARE at the reference's start"),
        _m("rhc", 2, "receding-horizon optimization over `horizon` steps"),
        _m("full_ff", 3, "full-horizon trajectory over `duration_s`, feed-forward"),
        _m("full_fb", 4, "full-horizon trajectory over `duration_s`, with time-varying feedback"),
    )),
    EnumDef("Mode", "COMMAND `mode`: the firmware's mode (section 10)", (
        _m("idle", 0), _m("run", 1), _m("stop", 2), _m("estop", 3, "latched until RESET"),
    )),
    EnumDef("SolverStatus", "TELEMETRY `solver_status`, STARTED `status` (there 0 = ok)", (
        _m("none", 0, "not run"),
        _m("converged", 1, "abs(dcost) < tolerance"),
        _m("budget", 2, "stopped by `budget_us` or `max_iterations` before converging"),
        _m("fallback", 3, "no further progress (line search failed, or a VI failure while linearizing); "
                          "the last feasible iterate was used"),
        _m("failed", 4),
    )),
    EnumDef("MeasurementStatus", "TELEMETRY `measurement_status`", (
        _m("fused", 0, "the sample updated the estimate; the first plausible sample after START sets it "
                       "(at rest there, no innovation: `nis` NaN)"),
        _m("missing", 1, "flagged missing, or not sent: predicted only"),
        _m("rejected", 2, "implausible, or too far from the prediction"),
        _m("resynced", 3, "the estimate restarted at this sample without an update (`nis` NaN), counted in "
                          "`estimator_resets`: it is the `resync_after`-th in a row too far from the prediction "
                          "(the ones before were rejected; momenta kept), or the estimate had been lost (at rest)"),
    )),
    EnumDef("StopReason", "FAULTS `stop_reason`: why the last run left RUN", (
        _m("none", 0, "still running, or never started"),
        _m("stop", 1, "STOP from the host"),
        _m("estop", 2, "ESTOP"),
        _m("watchdog", 3, "no MEASUREMENT for `watchdog_s`"),
        _m("no_measurement", 4, "for more than ceil(`watchdog_s` * `rate_hz`) ticks in a row no measurement "
                                "was plausible (or all were flagged missing)"),
    )),
    EnumDef("LogLevel", "LOG `level`", (_m("info", 0), _m("warning", 1), _m("fault", 2))),
    EnumDef("Target", "INFO `target`: what the firmware runs on", (
        _m("host", 0, "the POSIX build"), _m("board", 1, "the emulated board"),
    )),
    EnumDef("ConfigureFlags", "CONFIGURE `flags`", (
        _m("cold_start", 0x01, "RHC initial guess by rolling out the reference inputs instead of "
                               "shifting the previous solution"),
        _m("streamed_reference", 0x02, "follow REFERENCE_POINT messages instead of the model's built-in reference"),
        _m("input_bounds", 0x04, "RHC plans within `limits` and `accel_max` (a force input: within its range) "
                                 "and the model's path constraints, if any (relaxed log barriers in the "
                                 "optimizer, docs/constraints.md) instead of leaving them to the final clamp"),
        _m("terminal_lqr", 0x08, "RHC's terminal cost is the LQR's cost-to-go about rest where the reference "
                                 "starts (the DARE of `q_diag`, `r_diag`) instead of `p_diag`: a short "
                                 "horizon then sees what its final swing still costs"),
    ), flags=True, prefix="cfg"),
    EnumDef("MeasurementFlags", "MEASUREMENT `flags`", (
        _m("valid", 0x01, "the sample is valid; 0 = missing this tick: the EKF predicts only, `q` is ignored"),
    ), flags=True, prefix="meas"),
    EnumDef("CommandFlags", "COMMAND `flags`", (
        _m("clamped", 0x01, "the command was clamped by `limits`"),
        _m("watchdog", 0x02, "measurements stopped for longer than `watchdog_s`"),
        _m("safe", 0x04, "zero velocity because there is no estimate (no plausible measurement yet, or the "
                         "prediction was lost) or the controller produced no finite command"),
        _m("fault", 0x08, "this command stopped the run for a fault other than the watchdog (which sets bit 1); "
                          "FAULTS `stop_reason` says which"),
    ), flags=True, prefix="cmd"),
)


def _count(name: str, doc: str) -> Field:
    return Field(name, "u32", doc, unit="-")


FAULT_COUNTERS = (
    ("frames_ok", "CRC-good packets received"),
    ("cobs_errors", "frames that are not canonical COBS"),
    ("crc_errors", "packets with a CRC mismatch"),
    ("short_frames", "packets shorter than 5 bytes"),
    ("oversize_frames", f"frames over {MAX_ENCODED} COBS bytes or packets over {MAX_PACKET} bytes"),
    ("version_errors", "CRC-good packets of another protocol version"),
    ("unknown_type", "CRC-good packets with a type the firmware does not accept"),
    ("bad_length", "requests with a payload length wrong for the type"),
    ("bad_value", "requests refused with bad_value or over_capacity"),
    ("bad_mode", "requests refused with bad_mode"),
    ("rejected_measurements", "measurements rejected (TELEMETRY measurement_status 2)"),
    ("missing_measurements", "in RUN: measurements flagged missing or refused for their flags, and ticks never "
                             "sent (a `tick` gap of d counts min(d - 1, `max_catch_up_ticks` + 1); a repeated or "
                             "earlier `tick` counts none); saturates at 2^32 - 1"),
    ("watchdog_trips", "times the measurement watchdog fired"),
    ("vi_failures", "VI steps whose Newton solve failed"),
    ("solver_failures", "ticks in RUN whose controller gave no finite command (a safe command was sent); a "
                        "refused START is not counted (its ERROR reports it)"),
    ("deadline_misses", "ticks whose handling exceeded the period"),
    ("reference_overflow", "streamed points dropped from a full ring while still needed: the dropped point "
                           "is the left end of the segment around the current run time, or that time is before "
                           "the first point held (section 10)"),
)

MESSAGES = (
    Message("HELLO", 0x01, True, "asks the device who it is", reply="INFO"),
    Message("CONFIGURE", 0x02, True, "everything a run needs", reply="ACK or ERROR", fields=(
        Field("controller", "u8", "which controller runs", enum="Controller", default=2,
              accepts="built into this firmware (else over_capacity)"),
        Field("flags", "u8", "options of the run", flags="ConfigureFlags", default=0),
        Field("horizon", "u16", "RHC window N", unit="steps",
              accepts="rhc: 1..`horizon_capacity` (over it: over_capacity); other controllers: any",
              default=MODEL_DEFAULT),
        Field("max_iterations", "u16", "optimizer iteration cap per tick, 0 = no cap", unit="-", default=0),
        Field("rate_hz", "f64", "control rate", unit="Hz", range=Range(1.0, 200.0), default=MODEL_DEFAULT),
        Field("budget_us", "u32", "optimizer time per tick, counted from the MEASUREMENT's arrival; "
              "0 = 80 % of the period", unit="us", accepts="0..1e6 / `rate_hz`", default=0),
        Field("tolerance", "f64", "RHC stops iterating when abs(dcost) < tolerance", unit="cost",
              range=Range(1e-12, 1e3), default=1e-6),
        Field("duration_s", "f64", "length of the full-horizon plan, bound of `watchdog_s`", unit="s",
              range=Range(0.0, 3600.0, lo_open=True),
              accepts="full_ff / full_fb: round(`duration_s` * `rate_hz`) in 1..`horizon_capacity`",
              default=10.0),
        Field("q_diag", "f64", "state cost weights, diagonal of Q, in state order", unit="1/state unit^2",
              count="nx", range=WEIGHT, default=MODEL_DEFAULT),
        Field("r_diag", "f64", "input cost weights, diagonal of R, in input order", unit="1/input unit^2", count="nu",
              range=Range(1e-9, 1e6), default=MODEL_DEFAULT),
        Field("p_diag", "f64", "terminal cost weights, diagonal of P", unit="1/state unit^2", count="nx",
              range=WEIGHT, default=MODEL_DEFAULT),
        Field("limits", "f64", "per input: min, max (a position; for a force input the force), then per "
              "input the speed (rate) limit", unit="input units, per s", count="3*nu",
              segments=(("2*nu", Range(-1e3, 1e3)), ("nu", Range(0.0, 1e4, lo_open=True))),
              accepts="min < max per input, within the model's plausibility bounds (a force input: its "
                      "limits); speed at most the model's", default=MODEL_DEFAULT),
        Field("reference", "f64", "parameters of the model's built-in reference of the tracked output "
              "(docs/models.md lists each model's)", unit="reference units", count="nr",
              range=Range(-1e6, 1e6),
              accepts="each within the model's range for it (section 10 lists each model's); the "
                      "reference's start within `limits`; the built-in path, at `reference_path_samples` + 1 "
                      "times over [0, `duration_s`], within the workspace and its configurations within the "
                      "model's plausibility bounds (section 9)",
              default=MODEL_DEFAULT),
        Field("meas_std", "f64", "EKF measurement noise standard deviation per configuration", unit="m",
              count="nq", range=Range(1e-9, 1.0), default=MODEL_DEFAULT),
        Field("proc_std", "f64", "EKF process noise standard deviation per state and step, in the state's "
              "units (m for positions, kg m/s for momenta, m/s for velocities)", unit="state unit",
              count="nx", range=Range(0.0, 10.0), default=MODEL_DEFAULT),
        Field("watchdog_s", "f64", "measurement silence that stops the run", unit="s",
              range=Range(0.0, 60.0, lo_open=True), accepts="more than 1 / `rate_hz`, at most `duration_s`",
              default=1.0),
        Field("params", "f64", "the model's physical parameters the controller, the estimator and the "
              "reference use, in INFO `param_names` order: calibrates the model "
              "without a rebuild; physical parameters (masses, lengths, gravity, damping) are never "
              "negative", unit="param units", count="np", range=Range(0.0, 1e6),
              accepts="a model the VI can step from rest where the reference starts (else START is refused "
                      "naming `params`, or `rate_hz` when the model's own parameters cannot step at this rate "
                      "either)", default=MODEL_DEFAULT),
        Field("servo_tau", "f64", "the prediction's actuator model: per input, the time constant of the "
              "first-order velocity servo that follows a kinematic input's commanded velocity; 0 = an ideal "
              "actuator (the command's velocity at once)", unit="s", count="nu", range=Range(0.0, 1.0),
              accepts="0 for a force input; non-zero only in a build with the actuator model (else "
                      "over_capacity)", default=0.0),
        Field("latency_s", "f64", "age of each MEASUREMENT's sample when it arrives; the estimator fuses "
              "it as the configuration that long before the tick", unit="s", range=Range(0.0, 1.0),
              accepts="non-zero only in a build with the actuator model (else over_capacity); at most "
                      "1 / `rate_hz`", default=0.0),
        Field("accel_max", "f64", "per input the actuator's acceleration limit, a planning bound: with "
              "`flags` input_bounds RHC keeps each step's change of a kinematic input's velocity (with "
              "`servo_tau`, the servo's) within accel_max * dt; the final clamp does not apply it; 0 = none",
              unit="input units/s^2", count="nu", range=Range(0.0, 1e4), default=0.0),
        Field("y_weight", "f64", "output cost weights, diagonal of W in the stage cost's 1/2 abs(y(x, u) - "
              "y_ref)_W^2, per entry of the model's cost output (by default its tracked output); 0 = no output "
              "cost. Default: the model's tuning, else 0 if it weighs the state, else from its output_range "
              "(docs/models.md, \"The cost\")", unit="1/output unit^2", count="nyc", range=WEIGHT, default=MODEL_DEFAULT),
        Field("y_weight_terminal", "f64", "terminal output cost weights, diagonal of W_N in 1/2 abs(y_N - "
              "y_ref,N)_W_N^2, beside `p_diag` (or `flags` terminal_lqr); default: the model's tuning, else "
              "`y_weight`'s default", unit="1/output unit^2", count="nyc",
              range=WEIGHT, default=MODEL_DEFAULT),
        Field("substeps", "u8", "VI steps per control interval: the controller's model steps 1 / (`rate_hz` "
              "* substeps) at a time, its kinematic inputs on a straight path to the commanded ones and its "
              "force inputs held, so a model with a mode faster than the period can run at a low rate; the "
              "optimizer and the estimator see one map per interval", unit="steps",
              accepts="1..INFO `max_substeps`", default=1),
    )),
    Message("START", 0x03, True, "IDLE/STOP -> RUN once the controller is prepared", reply="STARTED or ERROR"),
    Message("STOP", 0x04, True, "RUN -> STOP (zero velocity)", reply="ACK or ERROR"),
    Message("ESTOP", 0x05, True, "any mode -> ESTOP, latched; acted on as soon as it is read",
            reply="ACK"),
    Message("GET_FAULTS", 0x06, True, "asks for the fault counters", reply="FAULTS"),
    Message("RESET", 0x07, True, "ESTOP/STOP/IDLE -> IDLE; forgets streamed reference points",
            reply="ACK or ERROR"),
    Message("MEASUREMENT", 0x10, True, "one sensor sample per control tick",
            reply="COMMAND (and TELEMETRY in RUN); with reserved flag bits ERROR first", fields=(
        Field("tick", "u32", "control tick: counts periods from 0 at START; a gap of d says d - 1 "
              "measurements were lost", unit="periods"),
        Field("time", "f64", "run time of the sample: tick / rate_hz for a host that keeps to the rate; "
              "the built-in and streamed references are evaluated at it", unit="s",
              accepts=f"{TIME.text()}; outside (or NaN) the sample is rejected, not refused"),
        Field("flags", "u8", "sample flags", flags="MeasurementFlags", default=1),
        Field("q", "f64", "measured configuration", unit="configuration units", count="nq",
              accepts="plausible (section 9) or the sample is rejected, not refused"),
    )),
    Message("REFERENCE_POINT", 0x11, True, "one point of a streamed reference (no ACK)",
            reply="nothing, or ERROR", fields=(
        Field("time", "f64", "run time of the point", unit="s", range=TIME,
              accepts="strictly later than the previous point"),
        Field("y", "f64", "the tracked output at `time`", unit="output units", count="ny", range=WORKSPACE),
    )),
    Message("ACK", 0x80, False, "a request without a specific reply was accepted", fields=(
        Field("acked_type", "u8", "type of the accepted request", unit="-"),
        Field("acked_seq", "u8", "seq of the accepted request", unit="-"),
    )),
    Message("INFO", 0x81, False, "who the firmware is: protocol, model, capacities and limits", fields=(
        Field("protocol_version", "u8", "protocol version the firmware speaks", unit="-", default=VERSION),
        Field("generator_version", "u16", "interface version of the generated model code", unit="-"),
        Field("model_name", "char", "model name, NUL-padded ASCII", count=16, default=""),
        Field("model_hash", "u64", "hash of the symbolic model the VI was generated from", unit="-"),
        Field("nq", "u8", "configurations of the model", unit="-"),
        Field("nx", "u8", "states of the model", unit="-"),
        Field("nu", "u8", "inputs of the model", unit="-"),
        Field("ny", "u8", "tracked outputs of the model", unit="-"),
        Field("nr", "u8", "parameters of the model's built-in reference", unit="-"),
        Field("nyc", "u8", "entries of the model's cost output (CONFIGURE `y_weight`)", unit="-"),
        Field("horizon_capacity", "u16", "largest RHC horizon and full-horizon plan", unit="steps"),
        Field("reference_capacity", "u16", "streamed reference points held", unit="points"),
        Field("target", "u8", "what the firmware runs on", enum="Target"),
        Field("workspace_m", "f64", "bound of every accepted position: abs(value) <= workspace_m", unit="m"),
        Field("plausible_margin_m", "f64", "a measured kinematic configuration further than this outside "
              "its limits is implausible", unit="m"),
        Field("param_names", "char", "names of CONFIGURE `params`, comma-separated ASCII", count=48, default=""),
        Field("input_min", "f64", "the model's lower limit of each input (kinematic: position; force: "
              "force), CONFIGURE `limits`' default", unit="input units", count="nu"),
        Field("input_max", "f64", "the model's upper limit of each input", unit="input units", count="nu"),
        Field("input_speed_max", "f64", "the model's limit of each input's abs(rate); CONFIGURE `limits` may "
              "not exceed it", unit="input units/s", count="nu"),
        Field("discretization", "char", "the discrete map the controller's model steps with: vi, vi-left, "
              "euler or rk4 (python -m virhc codegen --discretization)", count=8, default="vi"),
        Field("max_substeps", "u8", "largest CONFIGURE `substeps` this build holds", unit="steps"),
    )),
    Message("STARTED", 0x83, False, "reply to START once the controller is ready", fields=(
        Field("controller", "u8", "the controller that is now running", enum="Controller"),
        Field("status", "u8", "0 ok (converged, or nothing to prepare), else the SolverStatus of the "
              "preparation", enum="SolverStatus"),
        Field("iterations", "u16", "optimizer iterations spent preparing", unit="-"),
        Field("cost", "f64", "cost of the prepared trajectory", unit="cost"),
        Field("dcost", "f64", "last cost change of that optimization", unit="cost"),
        Field("compute_us", "u32", "time spent preparing", unit="us"),
        Field("substeps", "u8", "VI steps per control interval the controller runs with (CONFIGURE `substeps`)",
              unit="steps"),
    )),
    Message("COMMAND", 0x90, False, "the command for one tick", fields=(
        Field("tick", "u32", "tick of the MEASUREMENT this answers", unit="periods"),
        Field("mode", "u8", "the firmware's mode after this tick", enum="Mode"),
        Field("flags", "u8", "what shaped the command", flags="CommandFlags"),
        Field("velocity", "f64", "input velocity for the next period = (target - estimate) * rate_hz (a force "
              "input: the rate of change from the last force)", unit="input units/s", count="nu"),
        Field("target", "f64", "inputs expected at the next tick (a force input: the force to apply until then)",
              unit="input units", count="nu"),
    )),
    Message("TELEMETRY", 0x91, False, "what the controller did this tick (after the COMMAND)", fields=(
        Field("tick", "u32", "tick of the MEASUREMENT this reports on", unit="periods"),
        Field("estimate", "f64", "EKF state estimate, in state order", unit="state unit", count="nx"),
        Field("iterations", "u16", "optimizer iterations this tick", unit="-"),
        Field("cost", "f64", "cost after the iterations", unit="cost"),
        Field("dcost", "f64", "last cost change", unit="cost"),
        Field("solver_status", "u8", "how the optimization ended", enum="SolverStatus"),
        Field("measurement_status", "u8", "what the EKF did with the measurement", enum="MeasurementStatus"),
        Field("nis", "f64", "normalized innovation squared of the measurement fused this tick, e'S^-1 e (e the "
              "innovation, S its covariance under the filter's noise model): chi-square with nq degrees of freedom "
              "when that model is right; NaN when no innovation was formed: nothing fused, or the sample (re)started "
              "the estimate (measurement_status resynced, or fused on the first after START) (docs/estimator.md)",
              unit="-"),
        Field("compute_us", "u32", "optimizer time this tick", unit="us"),
        Field("tick_us", "u32", "whole handling time of this measurement", unit="us"),
        Field("budget_us", "u32", "budget that applied", unit="us"),
        Field("deadline_missed", "u8", "1 if tick_us exceeded the period", unit="-"),
    )),
    Message("FAULTS", 0x92, False, "reply to GET_FAULTS: every counter since power-up", fields=(
        *(_count(name, doc) for name, doc in FAULT_COUNTERS),
        Field("stack_high_water_bytes", "u32", "deepest stack use seen (0 = unknown)", unit="bytes"),
        Field("stack_size_bytes", "u32", "stack size (0 = unknown)", unit="bytes"),
        _count("estimator_resets", "estimates restarted at a measurement in RUN (TELEMETRY measurement_status "
               "resynced): after being lost, or after `resync_after` samples in a row too far from the prediction"),
        _count("nonfinite_faults", "non-finite estimates or predictions caught (a safe command was sent)"),
        Field("stop_reason", "u32", "why the last run left RUN", enum="StopReason"),
        Field("input_gap_max_us", "u32", "longest time the busy firmware did not look at its input while "
              "handling a request. It looks every 100 us of its own clock and every 8 stages of a loop over the "
              "horizon: on the board (INFO `target` 1) that keeps it within 1 ms; on a POSIX host the "
              "operating system may deschedule the process, so it reads from about 0.1 ms on a quiet "
              "machine to milliseconds on a busy one: no bound holds there", unit="us"),
        _count("clamped_commands", "commands the final clamp changed to keep them within the limits (COMMAND "
               "flag clamped; a safe hold is not counted): the optimizer's plan went beyond a limit"),
    )),
    Message("LOG", 0x9F, False, "a line of text from the device (seq 0); variable length", fields=(
        Field("level", "u8", "severity", enum="LogLevel"),
        Field("text", "char", "ASCII, 0..120 bytes = payload length - 1, no NUL needed (a receiver stops "
              "at the first NUL)", count=120, variable=True, default=""),
    )),
    Message("ERROR", 0xEE, False, "a request was refused; nothing changed", fields=(
        Field("request_type", "u8", "type of the refused request", unit="-"),
        Field("request_seq", "u8", "seq of the refused request", unit="-"),
        Field("code", "u8", "why", enum="ErrorCode"),
        Field("field", "u8", "for bad_value / over_capacity: index of the refused field in the request's "
              f"wire order (section 8); else {NO_FIELD}", unit="-", default=NO_FIELD),
        Field("message", "char", "short fixed text naming what was wrong, NUL-padded ASCII", count=48,
              default=""),
    )),
)

SCHEMA = Schema(
    version=VERSION,
    no_field=NO_FIELD,
    constants=(WORKSPACE_M, MAX_TIME_S, PLAUSIBLE_MARGIN, INNOVATION_GATE, RESYNC_AFTER, MAX_CATCH_UP_TICKS,
               REFERENCE_PATH_SAMPLES),
    max_packet=MAX_PACKET,
    header=("version", "type", "seq"),
    enums=ENUMS,
    messages=MESSAGES,
    dims=(("nq", "configurations"), ("nx", "states"), ("nu", "inputs"),
          ("np", "physical parameters (CONFIGURE params, INFO param_names)"),
          ("ny", "tracked outputs (REFERENCE_POINT y)"),
          ("nr", "parameters of the built-in reference (CONFIGURE reference)"),
          ("nyc", "entries of the cost output (CONFIGURE y_weight, y_weight_terminal)")),
)
