// GENERATED FILE - DO NOT EDIT. The message catalog: structs, codecs, validators.
// Written by `python -m virhc codegen` (generator version 4) from
// virhc/codegen/protocol/catalog.py; `python -m virhc codegen --check` tells if it is stale.

#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>

#include "frame.hpp"
#include "protocol_enums.hpp"
#include "virhc_model.h"  // the build's model (CMake VIRHC_MODEL)

namespace virhc::proto {

/** Model dimensions the array fields are sized by (INFO reports them). */
constexpr std::size_t kNq = VIRHC_NQ;  ///< configurations
constexpr std::size_t kNx = VIRHC_NX;  ///< states
constexpr std::size_t kNu = VIRHC_NU;  ///< inputs
constexpr std::size_t kNp = VIRHC_NP;  ///< physical parameters (CONFIGURE params, INFO param_names)
constexpr std::size_t kNy = VIRHC_NY;  ///< tracked outputs (REFERENCE_POINT y)
constexpr std::size_t kNr = VIRHC_NR;  ///< parameters of the built-in reference (CONFIGURE reference)
constexpr std::size_t kNyc = VIRHC_NYC;  ///< entries of the cost output (CONFIGURE y_weight, y_weight_terminal)

/** HELLO (host -> device): asks the device who it is; answered by INFO. */
struct Hello {
  static constexpr MsgType kType = MsgType::Hello;
  static constexpr std::size_t kFieldCount = 0;  ///< fields in wire order
  static constexpr std::size_t kSize = 0;
  static constexpr std::size_t kMinSize = kSize, kMaxSize = kSize;  ///< accepted lengths
  static constexpr bool kValidated = false;  ///< validate() exists for it
};
static_assert(Hello::kSize <= kMaxPayload, "HELLO must fit a packet for this model");

/** CONFIGURE (host -> device): everything a run needs; answered by ACK or ERROR. */
struct Configure {
  static constexpr MsgType kType = MsgType::Configure;
  static constexpr std::size_t kFieldCount = 23;  ///< fields in wire order
  static constexpr std::size_t kSize = 1 + 1 + 2 + 2 + 8 + 4 + 8 + 8 + 8 * kNx + 8 * kNu + 8 * kNx + 8 * 3 * kNu + 8 * kNr + 8 * kNq + 8 * kNx + 8 + 8 * kNp + 8 * kNu + 8 + 8 * kNu + 8 * kNyc + 8 * kNyc + 1;
  static constexpr std::size_t kMinSize = kSize, kMaxSize = kSize;  ///< accepted lengths
  static constexpr bool kValidated = true;  ///< validate() exists for it
  std::uint8_t controller;  ///< which controller runs
  std::uint8_t flags;  ///< options of the run
  std::uint16_t horizon;  ///< RHC window N [steps]
  std::uint16_t max_iterations;  ///< optimizer iteration cap per tick, 0 = no cap
  double rate_hz;  ///< control rate [Hz]
  std::uint32_t budget_us;  ///< optimizer time per tick, counted from the MEASUREMENT's arrival; 0 = 80 % of the period [us]
  double tolerance;  ///< RHC stops iterating when abs(dcost) < tolerance [cost]
  double duration_s;  ///< length of the full-horizon plan, bound of `watchdog_s` [s]
  double q_diag[kNx];  ///< state cost weights, diagonal of Q, in state order [1/state unit^2]
  double r_diag[kNu];  ///< input cost weights, diagonal of R, in input order [1/input unit^2]
  double p_diag[kNx];  ///< terminal cost weights, diagonal of P [1/state unit^2]
  double limits[3 * kNu];  ///< per input: min, max (a position; for a force input the force), then per input the speed (rate) limit [input units, per s]
  double reference[kNr];  ///< parameters of the model's built-in reference of the tracked output (docs/models.md lists each model's) [reference units]
  double meas_std[kNq];  ///< EKF measurement noise standard deviation per configuration [m]
  double proc_std[kNx];  ///< EKF process noise standard deviation per state and step, in the state's units (m for positions, kg m/s for momenta, m/s for velocities) [state unit]
  double watchdog_s;  ///< measurement silence that stops the run [s]
  double params[kNp];  ///< the model's physical parameters the controller, the estimator and the reference use, in INFO `param_names` order: calibrates the model without a rebuild; physical parameters (masses, lengths, gravity, damping) are never negative [param units]
  double servo_tau[kNu];  ///< the prediction's actuator model: per input, the time constant of the first-order velocity servo that follows a kinematic input's commanded velocity; 0 = an ideal actuator (the command's velocity at once) [s]
  double latency_s;  ///< age of each MEASUREMENT's sample when it arrives; the estimator fuses it as the configuration that long before the tick [s]
  double accel_max[kNu];  ///< per input the actuator's acceleration limit, a planning bound: with `flags` input_bounds RHC keeps each step's change of a kinematic input's velocity (with `servo_tau`, the servo's) within accel_max * dt; the final clamp does not apply it; 0 = none [input units/s^2]
  double y_weight[kNyc];  ///< output cost weights, diagonal of W in the stage cost's 1/2 abs(y(x, u) - y_ref)_W^2, per entry of the model's cost output (by default its tracked output); 0 = no output cost. Default: the model's tuning, else 0 if it weighs the state, else from its output_range (docs/models.md, "The cost") [1/output unit^2]
  double y_weight_terminal[kNyc];  ///< terminal output cost weights, diagonal of W_N in 1/2 abs(y_N - y_ref,N)_W_N^2, beside `p_diag` (or `flags` terminal_lqr); default: the model's tuning, else `y_weight`'s default [1/output unit^2]
  std::uint8_t substeps;  ///< VI steps per control interval: the controller's model steps 1 / (`rate_hz` * substeps) at a time, its kinematic inputs on a straight path to the commanded ones and its force inputs held, so a model with a mode faster than the period can run at a low rate; the optimizer and the estimator see one map per interval [steps]
};
static_assert(Configure::kSize <= kMaxPayload, "CONFIGURE must fit a packet for this model");

/** START (host -> device): IDLE/STOP -> RUN once the controller is prepared; answered by STARTED or ERROR. */
struct Start {
  static constexpr MsgType kType = MsgType::Start;
  static constexpr std::size_t kFieldCount = 0;  ///< fields in wire order
  static constexpr std::size_t kSize = 0;
  static constexpr std::size_t kMinSize = kSize, kMaxSize = kSize;  ///< accepted lengths
  static constexpr bool kValidated = false;  ///< validate() exists for it
};
static_assert(Start::kSize <= kMaxPayload, "START must fit a packet for this model");

/** STOP (host -> device): RUN -> STOP (zero velocity); answered by ACK or ERROR. */
struct Stop {
  static constexpr MsgType kType = MsgType::Stop;
  static constexpr std::size_t kFieldCount = 0;  ///< fields in wire order
  static constexpr std::size_t kSize = 0;
  static constexpr std::size_t kMinSize = kSize, kMaxSize = kSize;  ///< accepted lengths
  static constexpr bool kValidated = false;  ///< validate() exists for it
};
static_assert(Stop::kSize <= kMaxPayload, "STOP must fit a packet for this model");

/** ESTOP (host -> device): any mode -> ESTOP, latched; acted on as soon as it is read; answered by ACK. */
struct Estop {
  static constexpr MsgType kType = MsgType::Estop;
  static constexpr std::size_t kFieldCount = 0;  ///< fields in wire order
  static constexpr std::size_t kSize = 0;
  static constexpr std::size_t kMinSize = kSize, kMaxSize = kSize;  ///< accepted lengths
  static constexpr bool kValidated = false;  ///< validate() exists for it
};
static_assert(Estop::kSize <= kMaxPayload, "ESTOP must fit a packet for this model");

/** GET_FAULTS (host -> device): asks for the fault counters; answered by FAULTS. */
struct GetFaults {
  static constexpr MsgType kType = MsgType::GetFaults;
  static constexpr std::size_t kFieldCount = 0;  ///< fields in wire order
  static constexpr std::size_t kSize = 0;
  static constexpr std::size_t kMinSize = kSize, kMaxSize = kSize;  ///< accepted lengths
  static constexpr bool kValidated = false;  ///< validate() exists for it
};
static_assert(GetFaults::kSize <= kMaxPayload, "GET_FAULTS must fit a packet for this model");

/** RESET (host -> device): ESTOP/STOP/IDLE -> IDLE; forgets streamed reference points; answered by ACK or ERROR. */
struct Reset {
  static constexpr MsgType kType = MsgType::Reset;
  static constexpr std::size_t kFieldCount = 0;  ///< fields in wire order
  static constexpr std::size_t kSize = 0;
  static constexpr std::size_t kMinSize = kSize, kMaxSize = kSize;  ///< accepted lengths
  static constexpr bool kValidated = false;  ///< validate() exists for it
};
static_assert(Reset::kSize <= kMaxPayload, "RESET must fit a packet for this model");

/** MEASUREMENT (host -> device): one sensor sample per control tick; answered by COMMAND (and TELEMETRY in RUN); with reserved flag bits ERROR first. */
struct Measurement {
  static constexpr MsgType kType = MsgType::Measurement;
  static constexpr std::size_t kFieldCount = 4;  ///< fields in wire order
  static constexpr std::size_t kSize = 4 + 8 + 1 + 8 * kNq;
  static constexpr std::size_t kMinSize = kSize, kMaxSize = kSize;  ///< accepted lengths
  static constexpr bool kValidated = true;  ///< validate() exists for it
  std::uint32_t tick;  ///< control tick: counts periods from 0 at START; a gap of d says d - 1 measurements were lost [periods]
  double time;  ///< run time of the sample: tick / rate_hz for a host that keeps to the rate; the built-in and streamed references are evaluated at it [s]
  std::uint8_t flags;  ///< sample flags
  double q[kNq];  ///< measured configuration [configuration units]
};
static_assert(Measurement::kSize <= kMaxPayload, "MEASUREMENT must fit a packet for this model");

/** REFERENCE_POINT (host -> device): one point of a streamed reference (no ACK); answered by nothing, or ERROR. */
struct ReferencePoint {
  static constexpr MsgType kType = MsgType::ReferencePoint;
  static constexpr std::size_t kFieldCount = 2;  ///< fields in wire order
  static constexpr std::size_t kSize = 8 + 8 * kNy;
  static constexpr std::size_t kMinSize = kSize, kMaxSize = kSize;  ///< accepted lengths
  static constexpr bool kValidated = true;  ///< validate() exists for it
  double time;  ///< run time of the point [s]
  double y[kNy];  ///< the tracked output at `time` [output units]
};
static_assert(ReferencePoint::kSize <= kMaxPayload, "REFERENCE_POINT must fit a packet for this model");

/** ACK (device -> host): a request without a specific reply was accepted. */
struct Ack {
  static constexpr MsgType kType = MsgType::Ack;
  static constexpr std::size_t kFieldCount = 2;  ///< fields in wire order
  static constexpr std::size_t kSize = 1 + 1;
  static constexpr std::size_t kMinSize = kSize, kMaxSize = kSize;  ///< accepted lengths
  static constexpr bool kValidated = false;  ///< validate() exists for it
  std::uint8_t acked_type;  ///< type of the accepted request
  std::uint8_t acked_seq;  ///< seq of the accepted request
};
static_assert(Ack::kSize <= kMaxPayload, "ACK must fit a packet for this model");

/** INFO (device -> host): who the firmware is: protocol, model, capacities and limits. */
struct Info {
  static constexpr MsgType kType = MsgType::Info;
  static constexpr std::size_t kFieldCount = 21;  ///< fields in wire order
  static constexpr std::size_t kModelNameLen = 16;
  static constexpr std::size_t kParamNamesLen = 48;
  static constexpr std::size_t kDiscretizationLen = 8;
  static constexpr std::size_t kSize = 1 + 2 + 16 + 8 + 1 + 1 + 1 + 1 + 1 + 1 + 2 + 2 + 1 + 8 + 8 + 48 + 8 * kNu + 8 * kNu + 8 * kNu + 8 + 1;
  static constexpr std::size_t kMinSize = kSize, kMaxSize = kSize;  ///< accepted lengths
  static constexpr bool kValidated = false;  ///< validate() exists for it
  std::uint8_t protocol_version;  ///< protocol version the firmware speaks
  std::uint16_t generator_version;  ///< interface version of the generated model code
  char model_name[kModelNameLen + 1];  ///< model name, NUL-padded ASCII (NUL-terminated)
  std::uint64_t model_hash;  ///< hash of the symbolic model the VI was generated from
  std::uint8_t nq;  ///< configurations of the model
  std::uint8_t nx;  ///< states of the model
  std::uint8_t nu;  ///< inputs of the model
  std::uint8_t ny;  ///< tracked outputs of the model
  std::uint8_t nr;  ///< parameters of the model's built-in reference
  std::uint8_t nyc;  ///< entries of the model's cost output (CONFIGURE `y_weight`)
  std::uint16_t horizon_capacity;  ///< largest RHC horizon and full-horizon plan [steps]
  std::uint16_t reference_capacity;  ///< streamed reference points held [points]
  std::uint8_t target;  ///< what the firmware runs on
  double workspace_m;  ///< bound of every accepted position: abs(value) <= workspace_m [m]
  double plausible_margin_m;  ///< a measured kinematic configuration further than this outside its limits is implausible [m]
  char param_names[kParamNamesLen + 1];  ///< names of CONFIGURE `params`, comma-separated ASCII (NUL-terminated)
  double input_min[kNu];  ///< the model's lower limit of each input (kinematic: position; force: force), CONFIGURE `limits`' default [input units]
  double input_max[kNu];  ///< the model's upper limit of each input [input units]
  double input_speed_max[kNu];  ///< the model's limit of each input's abs(rate); CONFIGURE `limits` may not exceed it [input units/s]
  char discretization[kDiscretizationLen + 1];  ///< the discrete map the controller's model steps with: vi, vi-left, euler or rk4 (python -m virhc codegen --discretization) (NUL-terminated)
  std::uint8_t max_substeps;  ///< largest CONFIGURE `substeps` this build holds [steps]
};
static_assert(Info::kSize <= kMaxPayload, "INFO must fit a packet for this model");

/** STARTED (device -> host): reply to START once the controller is ready. */
struct Started {
  static constexpr MsgType kType = MsgType::Started;
  static constexpr std::size_t kFieldCount = 7;  ///< fields in wire order
  static constexpr std::size_t kSize = 1 + 1 + 2 + 8 + 8 + 4 + 1;
  static constexpr std::size_t kMinSize = kSize, kMaxSize = kSize;  ///< accepted lengths
  static constexpr bool kValidated = false;  ///< validate() exists for it
  std::uint8_t controller;  ///< the controller that is now running
  std::uint8_t status;  ///< 0 ok (converged, or nothing to prepare), else the SolverStatus of the preparation
  std::uint16_t iterations;  ///< optimizer iterations spent preparing
  double cost;  ///< cost of the prepared trajectory [cost]
  double dcost;  ///< last cost change of that optimization [cost]
  std::uint32_t compute_us;  ///< time spent preparing [us]
  std::uint8_t substeps;  ///< VI steps per control interval the controller runs with (CONFIGURE `substeps`) [steps]
};
static_assert(Started::kSize <= kMaxPayload, "STARTED must fit a packet for this model");

/** COMMAND (device -> host): the command for one tick. */
struct Command {
  static constexpr MsgType kType = MsgType::Command;
  static constexpr std::size_t kFieldCount = 5;  ///< fields in wire order
  static constexpr std::size_t kSize = 4 + 1 + 1 + 8 * kNu + 8 * kNu;
  static constexpr std::size_t kMinSize = kSize, kMaxSize = kSize;  ///< accepted lengths
  static constexpr bool kValidated = false;  ///< validate() exists for it
  std::uint32_t tick;  ///< tick of the MEASUREMENT this answers [periods]
  std::uint8_t mode;  ///< the firmware's mode after this tick
  std::uint8_t flags;  ///< what shaped the command
  double velocity[kNu];  ///< input velocity for the next period = (target - estimate) * rate_hz (a force input: the rate of change from the last force) [input units/s]
  double target[kNu];  ///< inputs expected at the next tick (a force input: the force to apply until then) [input units]
};
static_assert(Command::kSize <= kMaxPayload, "COMMAND must fit a packet for this model");

/** TELEMETRY (device -> host): what the controller did this tick (after the COMMAND). */
struct Telemetry {
  static constexpr MsgType kType = MsgType::Telemetry;
  static constexpr std::size_t kFieldCount = 12;  ///< fields in wire order
  static constexpr std::size_t kSize = 4 + 8 * kNx + 2 + 8 + 8 + 1 + 1 + 8 + 4 + 4 + 4 + 1;
  static constexpr std::size_t kMinSize = kSize, kMaxSize = kSize;  ///< accepted lengths
  static constexpr bool kValidated = false;  ///< validate() exists for it
  std::uint32_t tick;  ///< tick of the MEASUREMENT this reports on [periods]
  double estimate[kNx];  ///< EKF state estimate, in state order [state unit]
  std::uint16_t iterations;  ///< optimizer iterations this tick
  double cost;  ///< cost after the iterations [cost]
  double dcost;  ///< last cost change [cost]
  std::uint8_t solver_status;  ///< how the optimization ended
  std::uint8_t measurement_status;  ///< what the EKF did with the measurement
  double nis;  ///< normalized innovation squared of the measurement fused this tick, e'S^-1 e (e the innovation, S its covariance under the filter's noise model): chi-square with nq degrees of freedom when that model is right; NaN when no innovation was formed: nothing fused, or the sample (re)started the estimate (measurement_status resynced, or fused on the first after START) (docs/estimator.md)
  std::uint32_t compute_us;  ///< optimizer time this tick [us]
  std::uint32_t tick_us;  ///< whole handling time of this measurement [us]
  std::uint32_t budget_us;  ///< budget that applied [us]
  std::uint8_t deadline_missed;  ///< 1 if tick_us exceeded the period
};
static_assert(Telemetry::kSize <= kMaxPayload, "TELEMETRY must fit a packet for this model");

/** FAULTS (device -> host): reply to GET_FAULTS: every counter since power-up. */
struct Faults {
  static constexpr MsgType kType = MsgType::Faults;
  static constexpr std::size_t kFieldCount = 24;  ///< fields in wire order
  static constexpr std::size_t kSize = 4 + 4 + 4 + 4 + 4 + 4 + 4 + 4 + 4 + 4 + 4 + 4 + 4 + 4 + 4 + 4 + 4 + 4 + 4 + 4 + 4 + 4 + 4 + 4;
  static constexpr std::size_t kMinSize = kSize, kMaxSize = kSize;  ///< accepted lengths
  static constexpr bool kValidated = false;  ///< validate() exists for it
  std::uint32_t frames_ok;  ///< CRC-good packets received
  std::uint32_t cobs_errors;  ///< frames that are not canonical COBS
  std::uint32_t crc_errors;  ///< packets with a CRC mismatch
  std::uint32_t short_frames;  ///< packets shorter than 5 bytes
  std::uint32_t oversize_frames;  ///< frames over 1029 COBS bytes or packets over 1024 bytes
  std::uint32_t version_errors;  ///< CRC-good packets of another protocol version
  std::uint32_t unknown_type;  ///< CRC-good packets with a type the firmware does not accept
  std::uint32_t bad_length;  ///< requests with a payload length wrong for the type
  std::uint32_t bad_value;  ///< requests refused with bad_value or over_capacity
  std::uint32_t bad_mode;  ///< requests refused with bad_mode
  std::uint32_t rejected_measurements;  ///< measurements rejected (TELEMETRY measurement_status 2)
  std::uint32_t missing_measurements;  ///< in RUN: measurements flagged missing or refused for their flags, and ticks never sent (a `tick` gap of d counts min(d - 1, `max_catch_up_ticks` + 1); a repeated or earlier `tick` counts none); saturates at 2^32 - 1
  std::uint32_t watchdog_trips;  ///< times the measurement watchdog fired
  std::uint32_t vi_failures;  ///< VI steps whose Newton solve failed
  std::uint32_t solver_failures;  ///< ticks in RUN whose controller gave no finite command (a safe command was sent); a refused START is not counted (its ERROR reports it)
  std::uint32_t deadline_misses;  ///< ticks whose handling exceeded the period
  std::uint32_t reference_overflow;  ///< streamed points dropped from a full ring while still needed: the dropped point is the left end of the segment around the current run time, or that time is before the first point held (section 10)
  std::uint32_t stack_high_water_bytes;  ///< deepest stack use seen (0 = unknown) [bytes]
  std::uint32_t stack_size_bytes;  ///< stack size (0 = unknown) [bytes]
  std::uint32_t estimator_resets;  ///< estimates restarted at a measurement in RUN (TELEMETRY measurement_status resynced): after being lost, or after `resync_after` samples in a row too far from the prediction
  std::uint32_t nonfinite_faults;  ///< non-finite estimates or predictions caught (a safe command was sent)
  std::uint32_t stop_reason;  ///< why the last run left RUN
  std::uint32_t input_gap_max_us;  ///< longest time the busy firmware did not look at its input while handling a request. It looks every 100 us of its own clock and every 8 stages of a loop over the horizon: on the board (INFO `target` 1) that keeps it within 1 ms; on a POSIX host the operating system may deschedule the process, so it reads from about 0.1 ms on a quiet machine to milliseconds on a busy one: no bound holds there [us]
  std::uint32_t clamped_commands;  ///< commands the final clamp changed to keep them within the limits (COMMAND flag clamped; a safe hold is not counted): the optimizer's plan went beyond a limit
};
static_assert(Faults::kSize <= kMaxPayload, "FAULTS must fit a packet for this model");

/** LOG (device -> host): a line of text from the device (seq 0); variable length. */
struct Log {
  static constexpr MsgType kType = MsgType::Log;
  static constexpr std::size_t kFieldCount = 2;  ///< fields in wire order
  static constexpr std::size_t kTextLen = 120;
  static constexpr std::size_t kMinSize = 1;
  static constexpr std::size_t kMaxSize = 1 + 120;
  static constexpr bool kValidated = false;  ///< validate() exists for it
  std::uint8_t level;  ///< severity
  char text[kTextLen + 1];  ///< ASCII, 0..120 bytes = payload length - 1, no NUL needed (a receiver stops at the first NUL) (NUL-terminated)
};
static_assert(Log::kMaxSize <= kMaxPayload, "LOG must fit a packet for this model");

/** ERROR (device -> host): a request was refused; nothing changed. */
struct Error {
  static constexpr MsgType kType = MsgType::Error;
  static constexpr std::size_t kFieldCount = 5;  ///< fields in wire order
  static constexpr std::size_t kMessageLen = 48;
  static constexpr std::size_t kSize = 1 + 1 + 1 + 1 + 48;
  static constexpr std::size_t kMinSize = kSize, kMaxSize = kSize;  ///< accepted lengths
  static constexpr bool kValidated = false;  ///< validate() exists for it
  std::uint8_t request_type;  ///< type of the refused request
  std::uint8_t request_seq;  ///< seq of the refused request
  std::uint8_t code;  ///< why
  std::uint8_t field;  ///< for bad_value / over_capacity: index of the refused field in the request's wire order (section 8); else 255
  char message[kMessageLen + 1];  ///< short fixed text naming what was wrong, NUL-padded ASCII (NUL-terminated)
};
static_assert(Error::kSize <= kMaxPayload, "ERROR must fit a packet for this model");

/** The longest payload a device sends, for this model: a transmit buffer of
 * kMaxFrame bytes is mostly unused on a device (the 1024-byte limit is CONFIGURE's
 * room to grow with the model), so the firmware's is sized by this. */
constexpr std::size_t kMaxDevicePayload = std::max({Ack::kMaxSize, Info::kMaxSize, Started::kMaxSize, Command::kMaxSize, Telemetry::kMaxSize, Faults::kMaxSize, Log::kMaxSize, Error::kMaxSize});

/** Why validate() refused a message: the field (its wire index) and a short text. */
struct Refusal {
  std::uint8_t field = kNoField;
  const char* message = "";
};

/**
 * @brief encode(): write the payload of @p msg (at least kMaxPayload bytes) and return its
 * length; values are written as they are (NaN included). decode(): false (and @p out
 * untouched) unless @p len is exactly the message's size; text fields come out
 * NUL-terminated and zero-filled after the text.
 * @{
 */
std::size_t encode(const Hello& msg, std::uint8_t* payload);
bool decode(const std::uint8_t* payload, std::size_t len, Hello* out);
std::size_t encode(const Configure& msg, std::uint8_t* payload);
bool decode(const std::uint8_t* payload, std::size_t len, Configure* out);
std::size_t encode(const Start& msg, std::uint8_t* payload);
bool decode(const std::uint8_t* payload, std::size_t len, Start* out);
std::size_t encode(const Stop& msg, std::uint8_t* payload);
bool decode(const std::uint8_t* payload, std::size_t len, Stop* out);
std::size_t encode(const Estop& msg, std::uint8_t* payload);
bool decode(const std::uint8_t* payload, std::size_t len, Estop* out);
std::size_t encode(const GetFaults& msg, std::uint8_t* payload);
bool decode(const std::uint8_t* payload, std::size_t len, GetFaults* out);
std::size_t encode(const Reset& msg, std::uint8_t* payload);
bool decode(const std::uint8_t* payload, std::size_t len, Reset* out);
std::size_t encode(const Measurement& msg, std::uint8_t* payload);
bool decode(const std::uint8_t* payload, std::size_t len, Measurement* out);
std::size_t encode(const ReferencePoint& msg, std::uint8_t* payload);
bool decode(const std::uint8_t* payload, std::size_t len, ReferencePoint* out);
std::size_t encode(const Ack& msg, std::uint8_t* payload);
bool decode(const std::uint8_t* payload, std::size_t len, Ack* out);
std::size_t encode(const Info& msg, std::uint8_t* payload);
bool decode(const std::uint8_t* payload, std::size_t len, Info* out);
std::size_t encode(const Started& msg, std::uint8_t* payload);
bool decode(const std::uint8_t* payload, std::size_t len, Started* out);
std::size_t encode(const Command& msg, std::uint8_t* payload);
bool decode(const std::uint8_t* payload, std::size_t len, Command* out);
std::size_t encode(const Telemetry& msg, std::uint8_t* payload);
bool decode(const std::uint8_t* payload, std::size_t len, Telemetry* out);
std::size_t encode(const Faults& msg, std::uint8_t* payload);
bool decode(const std::uint8_t* payload, std::size_t len, Faults* out);
std::size_t encode(const Log& msg, std::uint8_t* payload);
bool decode(const std::uint8_t* payload, std::size_t len, Log* out);
std::size_t encode(const Error& msg, std::uint8_t* payload);
bool decode(const std::uint8_t* payload, std::size_t len, Error* out);
/** @} */

/**
 * @brief validate(): true if every field of a request is within its own range, code
 * set and flag bits (protocol.md section 9); else false and @p why names the first
 * field in wire order that is not. Relations between fields are the core's to check.
 * @{
 */
bool validate(const Configure& msg, Refusal* why);
bool validate(const Measurement& msg, Refusal* why);
bool validate(const ReferencePoint& msg, Refusal* why);
/** @} */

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

/** X-macro over every message struct, for code that treats them all alike (tests, fuzzers). */
#define VIRHC_PROTO_MESSAGES(X) \
  X(Hello) \
  X(Configure) \
  X(Start) \
  X(Stop) \
  X(Estop) \
  X(GetFaults) \
  X(Reset) \
  X(Measurement) \
  X(ReferencePoint) \
  X(Ack) \
  X(Info) \
  X(Started) \
  X(Command) \
  X(Telemetry) \
  X(Faults) \
  X(Log) \
  X(Error)

/** A message struct as a value: what for_each_message() and visit_message() pass. */
template <class T>
struct MessageTag {
  using type = T;
};

/** @brief Call @p f with MessageTag<T>{} for every message struct T of the catalog. */
template <class F>
void for_each_message(F&& f) {
#define VIRHC_PROTO_EACH(T) f(MessageTag<T>{});
  VIRHC_PROTO_MESSAGES(VIRHC_PROTO_EACH)
#undef VIRHC_PROTO_EACH
}

/** @brief Call @p f with MessageTag<T>{} for the struct of @p type; false if it is not in the catalog. */
template <class F>
bool visit_message(MsgType type, F&& f) {
  switch (type) {
#define VIRHC_PROTO_CASE(T) \
  case T::kType:            \
    f(MessageTag<T>{});      \
    return true;
    VIRHC_PROTO_MESSAGES(VIRHC_PROTO_CASE)
#undef VIRHC_PROTO_CASE
  }
  return false;
}

}  // namespace virhc::proto
