/**
 * @file msg_types.hpp
 * @brief Protocol-wide constants and the one-byte identifiers that appear on the wire.
 *
 * Kept apart from messages.hpp so that frame.hpp (which only needs the sizes and the
 * message type) and messages.hpp (which needs encode_frame) do not include each other.
 * Include messages.hpp: it pulls this file in. The normative description is
 * runtime/protocol.md.
 */
#pragma once

#include <cstddef>
#include <cstdint>

namespace virhc::proto {

/** Protocol version carried in the first byte of every packet. */
constexpr std::uint8_t kVersion = 1;
/** Largest packet before COBS: version, type, seq, payload and CRC. */
constexpr std::size_t kMaxPacket = 512;
/** Bytes of header (version, type, seq) in front of the payload. */
constexpr std::size_t kHeaderSize = 3;
/** Bytes of CRC behind the payload. */
constexpr std::size_t kCrcSize = 2;
/** Smallest valid packet: header and CRC around an empty payload. */
constexpr std::size_t kMinPacket = kHeaderSize + kCrcSize;
/** Largest payload that fits in kMaxPacket. */
constexpr std::size_t kMaxPayload = kMaxPacket - kMinPacket;
static_assert(kMaxPayload == 507, "protocol v1 fixes the payload limit");

/** Message type byte. Host -> device is 0x01..0x3F, device -> host is 0x80..0xFF. */
enum class MsgType : std::uint8_t {
  Hello = 0x01,
  Configure = 0x02,
  Start = 0x03,
  Stop = 0x04,
  Estop = 0x05,
  GetFaults = 0x06,
  Reset = 0x07,
  Measurement = 0x10,
  ReferencePoint = 0x11,
  Ack = 0x80,
  Info = 0x81,
  Started = 0x83,
  Command = 0x90,
  Telemetry = 0x91,
  Faults = 0x92,
  Log = 0x9F,
  Error = 0xEE,
};

/** Reason codes of an ERROR reply. */
enum class ErrorCode : std::uint8_t {
  BadLength = 1,      ///< payload length wrong for the type
  UnknownType = 2,    ///< type byte not in the catalog (or not host -> device)
  BadVersion = 3,     ///< packet version != kVersion
  BadValue = 4,       ///< a field is out of range or not finite (see Error::field)
  BadMode = 5,        ///< request not allowed in the current mode
  NotConfigured = 6,  ///< START before a successful CONFIGURE
  SolverFailed = 7,   ///< preparation (e.g. the full-horizon optimization) failed
  OverCapacity = 8,   ///< a size exceeds what the firmware was built for
};

/** Error::field value when no CONFIGURE field is to blame. */
constexpr std::uint8_t kNoField = 255;

/** Configure::controller values. */
enum class Controller : std::uint8_t { Ik = 0, Lqr = 1, Rhc = 2, FullFf = 3, FullFb = 4 };

/** Command::mode values (the firmware's mode state machine). */
enum class Mode : std::uint8_t { Idle = 0, Run = 1, Stop = 2, Estop = 3 };

/** Telemetry::solver_status and Started::status (0 there means ok). */
enum class SolverStatus : std::uint8_t { None = 0, Converged = 1, Budget = 2, Fallback = 3, Failed = 4 };

/** Telemetry::measurement_status values. */
enum class MeasurementStatus : std::uint8_t { Fused = 0, Missing = 1, Rejected = 2, Resynced = 3 };

/** Log::level values. */
enum class LogLevel : std::uint8_t { Info = 0, Warning = 1, Fault = 2 };

/** Configure::flags bits. */
constexpr std::uint8_t kCfgColdStart = 0x01;
constexpr std::uint8_t kCfgStreamedReference = 0x02;
/** Measurement::flags bits. */
constexpr std::uint8_t kMeasValid = 0x01;
/** Command::flags bits. */
constexpr std::uint8_t kCmdClamped = 0x01;
constexpr std::uint8_t kCmdWatchdog = 0x02;
constexpr std::uint8_t kCmdSafe = 0x04;
constexpr std::uint8_t kCmdFault = 0x08;

/**
 * Index of each CONFIGURE field in wire order (arrays count as one field); this is
 * what Error::field names for bad_value / over_capacity.
 */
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
};

/** @brief The snake_case name of an error code ("bad_length", ...), "unknown" otherwise. */
const char* to_string(ErrorCode code);

/** @brief The catalog name of a message type ("CONFIGURE", ...), "UNKNOWN" otherwise. */
const char* to_string(MsgType type);

}  // namespace virhc::proto
