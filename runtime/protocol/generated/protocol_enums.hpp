// GENERATED FILE - DO NOT EDIT. Protocol constants and every code on the wire.
// Written by `python -m virhc codegen` (generator version 4) from
// virhc/codegen/protocol/catalog.py; `python -m virhc codegen --check` tells if it is stale.

#pragma once

#include <cstddef>
#include <cstdint>

namespace virhc::proto {

/** Protocol version carried in the first byte of every packet. */
constexpr std::uint8_t kVersion = 8;
/** Largest packet before COBS: header, payload and CRC. */
constexpr std::size_t kMaxPacket = 1024;
/** Bytes of header (version, type, seq) in front of the payload. */
constexpr std::size_t kHeaderSize = 3;
/** Bytes of CRC-16 behind the payload. */
constexpr std::size_t kCrcSize = 2;
/** Smallest valid packet: header and CRC around an empty payload. */
constexpr std::size_t kMinPacket = kHeaderSize + kCrcSize;
/** Largest payload that fits in kMaxPacket. */
constexpr std::size_t kMaxPayload = kMaxPacket - kMinPacket;
/** Error::field when no field is to blame. */
constexpr std::uint8_t kNoField = 255;

/** bound of every position the firmware accepts, measured or referenced: abs(value) <= workspace_m [m]. */
constexpr double kWorkspaceM = 5.0;
/** largest run time a MEASUREMENT or REFERENCE_POINT may carry [s]. */
constexpr double kMaxTimeS = 1000000.0;
/** how far outside its configured limits a measured kinematic configuration is still plausible [input units]. */
constexpr double kPlausibleMarginM = 0.25;
/** a plausible sample further than this (any component) from the EKF's prediction is too far: rejected, not fused [configuration units]. */
constexpr double kInnovationGate = 0.25;
/** the EKF restarts around the resync_after-th sample in a row that is too far from its prediction (the ones before it are rejected) [samples]. */
constexpr double kResyncAfter = 3.0;
/** longest `tick` gap whose lost ticks the estimate is predicted over; after a longer gap it starts again from the sample. A gap of d counts min(d - 1, max_catch_up_ticks + 1) in `missing_measurements` [ticks]. */
constexpr double kMaxCatchUpTicks = 32.0;
/** CONFIGURE checks the built-in reference at reference_path_samples + 1 evenly spaced times over [0, `duration_s`] [intervals]. */
constexpr double kReferencePathSamples = 256.0;

/** Message type byte: host -> device 0x01..0x7F, device -> host 0x80..0xFF. */
enum class MsgType : std::uint8_t {
  Hello = 0x01,  ///< asks the device who it is
  Configure = 0x02,  ///< everything a run needs
  Start = 0x03,  ///< IDLE/STOP -> RUN once the controller is prepared
  Stop = 0x04,  ///< RUN -> STOP (zero velocity)
  Estop = 0x05,  ///< any mode -> ESTOP, latched; acted on as soon as it is read
  GetFaults = 0x06,  ///< asks for the fault counters
  Reset = 0x07,  ///< ESTOP/STOP/IDLE -> IDLE; forgets streamed reference points
  Measurement = 0x10,  ///< one sensor sample per control tick
  ReferencePoint = 0x11,  ///< one point of a streamed reference (no ACK)
  Ack = 0x80,  ///< a request without a specific reply was accepted
  Info = 0x81,  ///< who the firmware is: protocol, model, capacities and limits
  Started = 0x83,  ///< reply to START once the controller is ready
  Command = 0x90,  ///< the command for one tick
  Telemetry = 0x91,  ///< what the controller did this tick (after the COMMAND)
  Faults = 0x92,  ///< reply to GET_FAULTS: every counter since power-up
  Log = 0x9F,  ///< a line of text from the device (seq 0); variable length
  Error = 0xEE,  ///< a request was refused; nothing changed
};

/** @brief The catalog name of a message type ("CONFIGURE"), "UNKNOWN" otherwise. */
constexpr const char* to_string(MsgType v) {
  switch (v) {
    case MsgType::Hello: return "HELLO";
    case MsgType::Configure: return "CONFIGURE";
    case MsgType::Start: return "START";
    case MsgType::Stop: return "STOP";
    case MsgType::Estop: return "ESTOP";
    case MsgType::GetFaults: return "GET_FAULTS";
    case MsgType::Reset: return "RESET";
    case MsgType::Measurement: return "MEASUREMENT";
    case MsgType::ReferencePoint: return "REFERENCE_POINT";
    case MsgType::Ack: return "ACK";
    case MsgType::Info: return "INFO";
    case MsgType::Started: return "STARTED";
    case MsgType::Command: return "COMMAND";
    case MsgType::Telemetry: return "TELEMETRY";
    case MsgType::Faults: return "FAULTS";
    case MsgType::Log: return "LOG";
    case MsgType::Error: return "ERROR";
  }
  return "UNKNOWN";
}

/** @brief True iff the device accepts @p v (a host -> device type of the catalog). */
constexpr bool is_request(MsgType v) {
  return v == MsgType::Hello || v == MsgType::Configure || v == MsgType::Start || v == MsgType::Stop || v == MsgType::Estop || v == MsgType::GetFaults || v == MsgType::Reset || v == MsgType::Measurement || v == MsgType::ReferencePoint;
}

/** ERROR `code`: why a request was refused. */
enum class ErrorCode : std::uint8_t {
  BadLength = 1,  ///< payload length wrong for a type the receiver accepts
  UnknownType = 2,  ///< type the receiver does not accept: not in the catalog, or of the other direction (whatever its length)
  BadVersion = 3,  ///< packet version is not this protocol's
  BadValue = 4,  ///< a field out of its range, not finite, an unknown code or a reserved bit set; `field` names it
  BadMode = 5,  ///< request not allowed in the current mode
  NotConfigured = 6,  ///< START without an accepted CONFIGURE
  SolverFailed = 7,  ///< preparation failed (e.g. the full-horizon optimization), or an ESTOP preempted it
  OverCapacity = 8,  ///< a size exceeds what the firmware was built for (e.g. `horizon` > `horizon_capacity`); `field` names it
};

/** @brief True iff @p v is one of the ErrorCode codes. */
constexpr bool is_error_code(std::uint32_t v) { return v == 1 || v == 2 || v == 3 || v == 4 || v == 5 || v == 6 || v == 7 || v == 8; }
/** @brief The snake_case name of a ErrorCode code, "unknown" otherwise. */
constexpr const char* to_string(ErrorCode v) {
  switch (v) {
    case ErrorCode::BadLength: return "bad_length";
    case ErrorCode::UnknownType: return "unknown_type";
    case ErrorCode::BadVersion: return "bad_version";
    case ErrorCode::BadValue: return "bad_value";
    case ErrorCode::BadMode: return "bad_mode";
    case ErrorCode::NotConfigured: return "not_configured";
    case ErrorCode::SolverFailed: return "solver_failed";
    case ErrorCode::OverCapacity: return "over_capacity";
  }
  return "unknown";
}

/** CONFIGURE `controller`, STARTED `controller`. */
enum class Controller : std::uint8_t {
  Ik = 0,  ///< inverse kinematics of the reference
  Lqr = 1,  ///< LQR about the reference, gain from the DARE at the reference's start
  Rhc = 2,  ///< receding-horizon optimization over `horizon` steps
  FullFf = 3,  ///< full-horizon trajectory over `duration_s`, feed-forward
  FullFb = 4,  ///< full-horizon trajectory over `duration_s`, with time-varying feedback
};

/** @brief True iff @p v is one of the Controller codes. */
constexpr bool is_controller(std::uint32_t v) { return v == 0 || v == 1 || v == 2 || v == 3 || v == 4; }
/** @brief The snake_case name of a Controller code, "unknown" otherwise. */
constexpr const char* to_string(Controller v) {
  switch (v) {
    case Controller::Ik: return "ik";
    case Controller::Lqr: return "lqr";
    case Controller::Rhc: return "rhc";
    case Controller::FullFf: return "full_ff";
    case Controller::FullFb: return "full_fb";
  }
  return "unknown";
}

/** COMMAND `mode`: the firmware's mode (section 10). */
enum class Mode : std::uint8_t {
  Idle = 0,
  Run = 1,
  Stop = 2,
  Estop = 3,  ///< latched until RESET
};

/** @brief True iff @p v is one of the Mode codes. */
constexpr bool is_mode(std::uint32_t v) { return v == 0 || v == 1 || v == 2 || v == 3; }
/** @brief The snake_case name of a Mode code, "unknown" otherwise. */
constexpr const char* to_string(Mode v) {
  switch (v) {
    case Mode::Idle: return "idle";
    case Mode::Run: return "run";
    case Mode::Stop: return "stop";
    case Mode::Estop: return "estop";
  }
  return "unknown";
}

/** TELEMETRY `solver_status`, STARTED `status` (there 0 = ok). */
enum class SolverStatus : std::uint8_t {
  None = 0,  ///< not run
  Converged = 1,  ///< abs(dcost) < tolerance
  Budget = 2,  ///< stopped by `budget_us` or `max_iterations` before converging
  Fallback = 3,  ///< no further progress (line search failed, or a VI failure while linearizing); the last feasible iterate was used
  Failed = 4,
};

/** @brief True iff @p v is one of the SolverStatus codes. */
constexpr bool is_solver_status(std::uint32_t v) { return v == 0 || v == 1 || v == 2 || v == 3 || v == 4; }
/** @brief The snake_case name of a SolverStatus code, "unknown" otherwise. */
constexpr const char* to_string(SolverStatus v) {
  switch (v) {
    case SolverStatus::None: return "none";
    case SolverStatus::Converged: return "converged";
    case SolverStatus::Budget: return "budget";
    case SolverStatus::Fallback: return "fallback";
    case SolverStatus::Failed: return "failed";
  }
  return "unknown";
}

/** TELEMETRY `measurement_status`. */
enum class MeasurementStatus : std::uint8_t {
  Fused = 0,  ///< the sample updated the estimate; the first plausible sample after START sets it (at rest there, no innovation: `nis` NaN)
  Missing = 1,  ///< flagged missing, or not sent: predicted only
  Rejected = 2,  ///< implausible, or too far from the prediction
  Resynced = 3,  ///< the estimate restarted at this sample without an update (`nis` NaN), counted in `estimator_resets`: it is the `resync_after`-th in a row too far from the prediction (the ones before were rejected; momenta kept), or the estimate had been lost (at rest)
};

/** @brief True iff @p v is one of the MeasurementStatus codes. */
constexpr bool is_measurement_status(std::uint32_t v) { return v == 0 || v == 1 || v == 2 || v == 3; }
/** @brief The snake_case name of a MeasurementStatus code, "unknown" otherwise. */
constexpr const char* to_string(MeasurementStatus v) {
  switch (v) {
    case MeasurementStatus::Fused: return "fused";
    case MeasurementStatus::Missing: return "missing";
    case MeasurementStatus::Rejected: return "rejected";
    case MeasurementStatus::Resynced: return "resynced";
  }
  return "unknown";
}

/** FAULTS `stop_reason`: why the last run left RUN. */
enum class StopReason : std::uint8_t {
  None = 0,  ///< still running, or never started
  Stop = 1,  ///< STOP from the host
  Estop = 2,  ///< ESTOP
  Watchdog = 3,  ///< no MEASUREMENT for `watchdog_s`
  NoMeasurement = 4,  ///< for more than ceil(`watchdog_s` * `rate_hz`) ticks in a row no measurement was plausible (or all were flagged missing)
};

/** @brief True iff @p v is one of the StopReason codes. */
constexpr bool is_stop_reason(std::uint32_t v) { return v == 0 || v == 1 || v == 2 || v == 3 || v == 4; }
/** @brief The snake_case name of a StopReason code, "unknown" otherwise. */
constexpr const char* to_string(StopReason v) {
  switch (v) {
    case StopReason::None: return "none";
    case StopReason::Stop: return "stop";
    case StopReason::Estop: return "estop";
    case StopReason::Watchdog: return "watchdog";
    case StopReason::NoMeasurement: return "no_measurement";
  }
  return "unknown";
}

/** LOG `level`. */
enum class LogLevel : std::uint8_t {
  Info = 0,
  Warning = 1,
  Fault = 2,
};

/** @brief True iff @p v is one of the LogLevel codes. */
constexpr bool is_log_level(std::uint32_t v) { return v == 0 || v == 1 || v == 2; }
/** @brief The snake_case name of a LogLevel code, "unknown" otherwise. */
constexpr const char* to_string(LogLevel v) {
  switch (v) {
    case LogLevel::Info: return "info";
    case LogLevel::Warning: return "warning";
    case LogLevel::Fault: return "fault";
  }
  return "unknown";
}

/** INFO `target`: what the firmware runs on. */
enum class Target : std::uint8_t {
  Host = 0,  ///< the POSIX build
  Board = 1,  ///< the emulated board
};

/** @brief True iff @p v is one of the Target codes. */
constexpr bool is_target(std::uint32_t v) { return v == 0 || v == 1; }
/** @brief The snake_case name of a Target code, "unknown" otherwise. */
constexpr const char* to_string(Target v) {
  switch (v) {
    case Target::Host: return "host";
    case Target::Board: return "board";
  }
  return "unknown";
}

/** CONFIGURE `flags`. */
constexpr std::uint8_t kCfgColdStart = 0x01;  ///< RHC initial guess by rolling out the reference inputs instead of shifting the previous solution
constexpr std::uint8_t kCfgStreamedReference = 0x02;  ///< follow REFERENCE_POINT messages instead of the model's built-in reference
constexpr std::uint8_t kCfgInputBounds = 0x04;  ///< RHC plans within `limits` and `accel_max` (a force input: within its range) and the model's path constraints, if any (relaxed log barriers in the optimizer, docs/constraints.md) instead of leaving them to the final clamp
constexpr std::uint8_t kCfgTerminalLqr = 0x08;  ///< RHC's terminal cost is the LQR's cost-to-go about rest where the reference starts (the DARE of `q_diag`, `r_diag`) instead of `p_diag`: a short horizon then sees what its final swing still costs
/** Every bit ConfigureFlags defines; the others are reserved and must be 0. */
constexpr std::uint8_t kConfigureFlagsMask = 0x0F;

/** MEASUREMENT `flags`. */
constexpr std::uint8_t kMeasValid = 0x01;  ///< the sample is valid; 0 = missing this tick: the EKF predicts only, `q` is ignored
/** Every bit MeasurementFlags defines; the others are reserved and must be 0. */
constexpr std::uint8_t kMeasurementFlagsMask = 0x01;

/** COMMAND `flags`. */
constexpr std::uint8_t kCmdClamped = 0x01;  ///< the command was clamped by `limits`
constexpr std::uint8_t kCmdWatchdog = 0x02;  ///< measurements stopped for longer than `watchdog_s`
constexpr std::uint8_t kCmdSafe = 0x04;  ///< zero velocity because there is no estimate (no plausible measurement yet, or the prediction was lost) or the controller produced no finite command
constexpr std::uint8_t kCmdFault = 0x08;  ///< this command stopped the run for a fault other than the watchdog (which sets bit 1); FAULTS `stop_reason` says which
/** Every bit CommandFlags defines; the others are reserved and must be 0. */
constexpr std::uint8_t kCommandFlagsMask = 0x0F;

/** Accepted ranges of the scalar CONFIGURE fields (validate() checks them). */
constexpr double kConfigureRateHzMin = 1.0;
constexpr bool kConfigureRateHzMinOpen = false;  ///< true: the bound itself is refused
constexpr double kConfigureRateHzMax = 200.0;
constexpr bool kConfigureRateHzMaxOpen = false;  ///< true: the bound itself is refused
constexpr double kConfigureToleranceMin = 1e-12;
constexpr bool kConfigureToleranceMinOpen = false;  ///< true: the bound itself is refused
constexpr double kConfigureToleranceMax = 1000.0;
constexpr bool kConfigureToleranceMaxOpen = false;  ///< true: the bound itself is refused
constexpr double kConfigureDurationSMin = 0.0;
constexpr bool kConfigureDurationSMinOpen = true;  ///< true: the bound itself is refused
constexpr double kConfigureDurationSMax = 3600.0;
constexpr bool kConfigureDurationSMaxOpen = false;  ///< true: the bound itself is refused
constexpr double kConfigureWatchdogSMin = 0.0;
constexpr bool kConfigureWatchdogSMinOpen = true;  ///< true: the bound itself is refused
constexpr double kConfigureWatchdogSMax = 60.0;
constexpr bool kConfigureWatchdogSMaxOpen = false;  ///< true: the bound itself is refused
constexpr double kConfigureLatencySMin = 0.0;
constexpr bool kConfigureLatencySMinOpen = false;  ///< true: the bound itself is refused
constexpr double kConfigureLatencySMax = 1.0;
constexpr bool kConfigureLatencySMaxOpen = false;  ///< true: the bound itself is refused

/** Accepted ranges of the scalar REFERENCE_POINT fields (validate() checks them). */
constexpr double kReferencePointTimeMin = 0.0;
constexpr bool kReferencePointTimeMinOpen = false;  ///< true: the bound itself is refused
constexpr double kReferencePointTimeMax = 1000000.0;
constexpr bool kReferencePointTimeMaxOpen = false;  ///< true: the bound itself is refused

/** Index of each CONFIGURE field in wire order: what Error::field names. */
enum class ConfigureField : std::uint8_t {
  Controller = 0,
  Flags = 1,
  Horizon = 2,
  MaxIterations = 3,
  RateHz = 4,
  BudgetUs = 5,
  Tolerance = 6,
  DurationS = 7,
  QDiag = 8,
  RDiag = 9,
  PDiag = 10,
  Limits = 11,
  Reference = 12,
  MeasStd = 13,
  ProcStd = 14,
  WatchdogS = 15,
  Params = 16,
  ServoTau = 17,
  LatencyS = 18,
  AccelMax = 19,
  YWeight = 20,
  YWeightTerminal = 21,
  Substeps = 22,
};

/** Index of each MEASUREMENT field in wire order: what Error::field names. */
enum class MeasurementField : std::uint8_t {
  Tick = 0,
  Time = 1,
  Flags = 2,
  Q = 3,
};

/** Index of each REFERENCE_POINT field in wire order: what Error::field names. */
enum class ReferencePointField : std::uint8_t {
  Time = 0,
  Y = 1,
};

}  // namespace virhc::proto
