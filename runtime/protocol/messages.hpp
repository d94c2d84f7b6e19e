/**
 * @file messages.hpp
 * @brief The message catalog of protocol v1: one plain struct per message, each with a
 * payload encoder and a length-checking decoder, and encode_message() for whole frames.
 *
 * The byte layout of every payload is specified in runtime/protocol.md; the wire sizes
 * (kSize) are fixed by the protocol version, not by the model, so they are checked
 * against the generated model dimensions at compile time.
 *
 * Decoders check only the length: values (ranges, NaN, enum codes) are the firmware's
 * to validate, so that it can name the offending field in its ERROR reply.
 */
#pragma once

#include <cstddef>
#include <cstdint>

#include "crane_dims.h"
#include "frame.hpp"
#include "msg_types.hpp"

namespace virhc::proto {

/** Configurations (xm, ym, xr, r), states and inputs of the crane model. */
constexpr std::size_t kNq = CRANE_NQ;
constexpr std::size_t kNx = CRANE_NX;
constexpr std::size_t kNu = CRANE_NU;
static_assert(kNq == 4 && kNx == 8 && kNu == 2,
              "the v1 wire layout fixes nq=4, nx=8, nu=2: another model needs a new protocol version");
/** Entries of Configure::limits and Configure::reference. */
constexpr std::size_t kNumLimits = 6;
constexpr std::size_t kNumReference = 5;

/** HELLO (host -> device, empty): asks for INFO. */
struct Hello {
  static constexpr MsgType kType = MsgType::Hello;
  static constexpr std::size_t kSize = 0;
};

/** START (host -> device, empty): IDLE/STOP -> RUN; answered by STARTED or ERROR. */
struct Start {
  static constexpr MsgType kType = MsgType::Start;
  static constexpr std::size_t kSize = 0;
};

/** STOP (host -> device, empty): RUN -> STOP; answered by ACK. */
struct Stop {
  static constexpr MsgType kType = MsgType::Stop;
  static constexpr std::size_t kSize = 0;
};

/** ESTOP (host -> device, empty): any mode -> ESTOP (latched); answered by ACK. */
struct Estop {
  static constexpr MsgType kType = MsgType::Estop;
  static constexpr std::size_t kSize = 0;
};

/** GET_FAULTS (host -> device, empty): answered by FAULTS. */
struct GetFaults {
  static constexpr MsgType kType = MsgType::GetFaults;
  static constexpr std::size_t kSize = 0;
};

/** RESET (host -> device, empty): ESTOP/STOP -> IDLE; answered by ACK. */
struct Reset {
  static constexpr MsgType kType = MsgType::Reset;
  static constexpr std::size_t kSize = 0;
};

/** INFO (device -> host): reply to HELLO, identifies the firmware and its model. */
struct Info {
  static constexpr MsgType kType = MsgType::Info;
  static constexpr std::size_t kSize = 33;
  static constexpr std::size_t kModelNameLen = 16;
  std::uint8_t protocol_version;
  std::uint16_t generator_version;
  char model_name[kModelNameLen + 1];  ///< NUL-terminated; up to 16 chars on the wire
  std::uint64_t model_hash;
  std::uint8_t nq;
  std::uint8_t nx;
  std::uint8_t nu;
  std::uint16_t horizon_capacity;  ///< largest RHC horizon N the firmware can hold
  std::uint8_t target;             ///< 0 host POSIX build, 1 board build
};

/** CONFIGURE (host -> device): everything a run needs; answered by ACK or ERROR. */
struct Configure {
  static constexpr MsgType kType = MsgType::Configure;
  static constexpr std::size_t kSize = 370;
  std::uint8_t controller;        ///< Controller
  std::uint8_t flags;             ///< kCfgColdStart | kCfgStreamedReference
  std::uint16_t horizon;          ///< RHC window steps N
  std::uint16_t max_iterations;   ///< 0 = no cap
  double rate_hz;                 ///< control rate
  std::uint32_t budget_us;        ///< optimizer time per tick, 0 = the whole period
  double tolerance;               ///< RHC stops when |dcost| < tolerance
  double duration_s;              ///< length of the run / of the full-horizon trajectory
  double q_diag[kNx];             ///< state cost weights
  double r_diag[kNu];             ///< input cost weights
  double p_diag[kNx];             ///< terminal cost weights
  double limits[kNumLimits];      ///< xr_min, xr_max, r_min, r_max (m), v_xr_max, v_r_max (m/s)
  double reference[kNumReference];///< superellipse rx, ry (m), n, tper (s), r0 (m)
  double meas_std[kNq];           ///< EKF measurement noise std of xm, ym, xr, r (m)
  double proc_std[kNx];           ///< EKF process noise std per state
  double watchdog_s;              ///< measurement silence that trips the watchdog
};

/** STARTED (device -> host): reply to START once the controller is ready. */
struct Started {
  static constexpr MsgType kType = MsgType::Started;
  static constexpr std::size_t kSize = 24;
  std::uint8_t controller;
  std::uint8_t status;      ///< 0 ok, else a SolverStatus code
  std::uint16_t iterations;
  double cost;
  double dcost;
  std::uint32_t compute_us; ///< preparation time (e.g. the full-horizon optimization)
};

/** ACK (device -> host): a request without a specific reply was accepted. */
struct Ack {
  static constexpr MsgType kType = MsgType::Ack;
  static constexpr std::size_t kSize = 2;
  MsgType acked_type;
  std::uint8_t acked_seq;
};

/** MEASUREMENT (host -> device): one tick of the sensor. */
struct Measurement {
  static constexpr MsgType kType = MsgType::Measurement;
  static constexpr std::size_t kSize = 45;
  std::uint32_t tick;
  double time;       ///< s
  std::uint8_t flags;///< kMeasValid; 0 = missing this tick (predict only)
  double q[kNq];     ///< xm, ym, xr, r (m)
};

/** REFERENCE_POINT (host -> device): one sample of a streamed reference. */
struct ReferencePoint {
  static constexpr MsgType kType = MsgType::ReferencePoint;
  static constexpr std::size_t kSize = 24;
  double time;  ///< s
  double xm;    ///< m
  double ym;    ///< m
};

/** COMMAND (device -> host): the velocity command for this tick. */
struct Command {
  static constexpr MsgType kType = MsgType::Command;
  static constexpr std::size_t kSize = 38;
  std::uint32_t tick;
  std::uint8_t mode;     ///< Mode
  std::uint8_t flags;    ///< kCmdClamped | kCmdWatchdog | kCmdSafe | kCmdFault
  double velocity[kNu];  ///< v_xr, v_r (m/s)
  double target[kNu];    ///< xr, r expected at the next tick (m)
};

/** TELEMETRY (device -> host): what the controller did this tick. */
struct Telemetry {
  static constexpr MsgType kType = MsgType::Telemetry;
  static constexpr std::size_t kSize = 101;
  std::uint32_t tick;
  double estimate[kNx];
  std::uint16_t iterations;
  double cost;
  double dcost;
  std::uint8_t solver_status;      ///< SolverStatus
  std::uint8_t measurement_status; ///< MeasurementStatus
  std::uint32_t compute_us;        ///< optimizer time this tick
  std::uint32_t tick_us;           ///< whole handling time of this measurement
  std::uint32_t budget_us;         ///< budget that applied
  std::uint8_t deadline_missed;    ///< 1 if tick_us exceeded the period
};

/** FAULTS (device -> host): reply to GET_FAULTS; every counter since power-up. */
struct Faults {
  static constexpr MsgType kType = MsgType::Faults;
  static constexpr std::size_t kSize = 92;
  std::uint32_t frames_ok;
  std::uint32_t cobs_errors;
  std::uint32_t crc_errors;
  std::uint32_t short_frames;
  std::uint32_t oversize_frames;
  std::uint32_t version_errors;
  std::uint32_t unknown_type;
  std::uint32_t bad_length;
  std::uint32_t bad_value;
  std::uint32_t bad_mode;
  std::uint32_t rejected_measurements;
  std::uint32_t missing_measurements;
  std::uint32_t watchdog_trips;
  std::uint32_t vi_failures;
  std::uint32_t solver_failures;
  std::uint32_t deadline_misses;
  std::uint32_t reference_overflow;
  std::uint32_t stack_high_water_bytes;
  std::uint32_t stack_size_bytes;
  std::uint32_t estimator_resets;   ///< estimates re-initialized after being lost
  std::uint32_t nonfinite_faults;   ///< non-finite estimate or prediction caught (safe command sent)
  std::uint32_t stop_reason;        ///< StopReason of the last run: why it left RUN
  std::uint32_t input_gap_max_us;   ///< longest time the busy firmware did not look at its input
};

/** LOG (device -> host, seq 0): a line of text; variable length. */
struct Log {
  static constexpr MsgType kType = MsgType::Log;
  static constexpr std::size_t kMaxText = 120;
  static constexpr std::size_t kMinSize = 1;
  static constexpr std::size_t kMaxSize = 1 + kMaxText;
  std::uint8_t level;         ///< LogLevel
  char text[kMaxText + 1];    ///< NUL-terminated; at most 120 chars are sent
};

/** ERROR (device -> host): a request was refused. */
struct Error {
  static constexpr MsgType kType = MsgType::Error;
  static constexpr std::size_t kSize = 52;
  static constexpr std::size_t kMessageLen = 48;
  MsgType request_type;       ///< type byte of the refused request (any value)
  std::uint8_t request_seq;
  ErrorCode code;
  std::uint8_t field;         ///< ConfigureField for bad_value/over_capacity, else kNoField
  char message[kMessageLen + 1]; ///< NUL-terminated; at most 48 chars are sent
};

/**
 * @brief Encode an empty message: writes nothing, returns 0.
 * @{
 */
std::size_t encode(const Hello&, std::uint8_t* payload);
std::size_t encode(const Start&, std::uint8_t* payload);
std::size_t encode(const Stop&, std::uint8_t* payload);
std::size_t encode(const Estop&, std::uint8_t* payload);
std::size_t encode(const GetFaults&, std::uint8_t* payload);
std::size_t encode(const Reset&, std::uint8_t* payload);
/** @} */

/**
 * @brief Encode the payload of @p msg into @p payload (at least kMaxPayload bytes);
 * returns its length, T::kSize. Values are written as they are (NaN included).
 * @{
 */
std::size_t encode(const Info& msg, std::uint8_t* payload);
std::size_t encode(const Configure& msg, std::uint8_t* payload);
std::size_t encode(const Started& msg, std::uint8_t* payload);
std::size_t encode(const Ack& msg, std::uint8_t* payload);
std::size_t encode(const Measurement& msg, std::uint8_t* payload);
std::size_t encode(const ReferencePoint& msg, std::uint8_t* payload);
std::size_t encode(const Command& msg, std::uint8_t* payload);
std::size_t encode(const Telemetry& msg, std::uint8_t* payload);
std::size_t encode(const Faults& msg, std::uint8_t* payload);
std::size_t encode(const Error& msg, std::uint8_t* payload);
/** @} */

/** @brief Encode a LOG: level and strnlen(text, 120) bytes of text (no NUL); 1..121 bytes. */
std::size_t encode(const Log& msg, std::uint8_t* payload);

/**
 * @brief Decode an empty message: true iff @p len is 0.
 * @{
 */
bool decode(const std::uint8_t* payload, std::size_t len, Hello* out);
bool decode(const std::uint8_t* payload, std::size_t len, Start* out);
bool decode(const std::uint8_t* payload, std::size_t len, Stop* out);
bool decode(const std::uint8_t* payload, std::size_t len, Estop* out);
bool decode(const std::uint8_t* payload, std::size_t len, GetFaults* out);
bool decode(const std::uint8_t* payload, std::size_t len, Reset* out);
/** @} */

/**
 * @brief Decode a payload into @p out; false (and @p out untouched) unless @p len is
 * exactly T::kSize. char fields come out NUL-terminated and zero-filled after the text.
 * @{
 */
bool decode(const std::uint8_t* payload, std::size_t len, Info* out);
bool decode(const std::uint8_t* payload, std::size_t len, Configure* out);
bool decode(const std::uint8_t* payload, std::size_t len, Started* out);
bool decode(const std::uint8_t* payload, std::size_t len, Ack* out);
bool decode(const std::uint8_t* payload, std::size_t len, Measurement* out);
bool decode(const std::uint8_t* payload, std::size_t len, ReferencePoint* out);
bool decode(const std::uint8_t* payload, std::size_t len, Command* out);
bool decode(const std::uint8_t* payload, std::size_t len, Telemetry* out);
bool decode(const std::uint8_t* payload, std::size_t len, Faults* out);
bool decode(const std::uint8_t* payload, std::size_t len, Error* out);
/** @} */

/**
 * @brief Decode a LOG of 1..121 bytes (false otherwise); the text ends at the first NUL
 * if there is one and is always NUL-terminated.
 */
bool decode(const std::uint8_t* payload, std::size_t len, Log* out);

/**
 * @brief Encode @p msg as a complete frame (COBS and the trailing 0x00) into @p out.
 * @return bytes written, or 0 if they do not fit in @p cap (kMaxFrame always suffices).
 */
template <class T>
std::size_t encode_message(const T& msg, std::uint8_t seq, std::uint8_t* out, std::size_t cap) {
  std::uint8_t payload[kMaxPayload];
  const std::size_t len = encode(msg, payload);
  return encode_frame(T::kType, seq, payload, len, out, cap);
}

/**
 * @brief INFO for this build: protocol and generator version, model name and hash and
 * sizes from crane_dims.h, plus the two facts only the firmware knows.
 */
Info make_info(std::uint16_t horizon_capacity, std::uint8_t target);

/** @brief An ERROR reply; @p text is cut to 48 chars. */
Error make_error(MsgType request_type, std::uint8_t request_seq, ErrorCode code,
                 std::uint8_t field, const char* text);

/** @brief A LOG message; @p text is cut to 120 chars. */
Log make_log(LogLevel level, const char* text);

}  // namespace virhc::proto
