// GENERATED FILE - DO NOT EDIT. Encoders, decoders and validators of every message.
// Written by `python -m virhc codegen` (generator version 4) from
// virhc/codegen/protocol/catalog.py; `python -m virhc codegen --check` tells if it is stale.

#include "messages.hpp"

#include <cstring>

#include "wire.hpp"

namespace virhc::proto {
namespace {

// A size mismatch is a generator bug; report an empty payload rather than a malformed one.
std::size_t finish(const Writer& w, std::size_t expected) {
  return (w.ok() && w.size() == expected) ? w.size() : 0;
}

[[maybe_unused]] std::size_t text_length(const char* s, std::size_t cap) {
  std::size_t n = 0;
  while (n < cap && s[n] != '\0') ++n;
  return n;
}

// NaN fails every comparison, so it is outside every range.
[[maybe_unused]] bool within(double v, double lo, double hi, bool lo_open, bool hi_open) {
  const bool above = lo_open ? v > lo : v >= lo;
  const bool below = hi_open ? v < hi : v <= hi;
  return above && below;
}

template <class FieldId>
bool refuse(Refusal* why, FieldId field, const char* message) {
  why->field = static_cast<std::uint8_t>(field);
  why->message = message;
  return false;
}

}  // namespace

// --- HELLO -------------------------------------------------------------------
std::size_t encode(const Hello&, std::uint8_t*) {
  return 0;
}

bool decode(const std::uint8_t*, std::size_t len, Hello*) {
  return len == 0;
}

// --- CONFIGURE ---------------------------------------------------------------
std::size_t encode(const Configure& m, std::uint8_t* payload) {
  Writer w(payload, kMaxPayload);
  w.u8(m.controller);
  w.u8(m.flags);
  w.u16(m.horizon);
  w.u16(m.max_iterations);
  w.f64(m.rate_hz);
  w.u32(m.budget_us);
  w.f64(m.tolerance);
  w.f64(m.duration_s);
  for (std::size_t i = 0; i < kNx; ++i) w.f64(m.q_diag[i]);
  for (std::size_t i = 0; i < kNu; ++i) w.f64(m.r_diag[i]);
  for (std::size_t i = 0; i < kNx; ++i) w.f64(m.p_diag[i]);
  for (std::size_t i = 0; i < 3 * kNu; ++i) w.f64(m.limits[i]);
  for (std::size_t i = 0; i < kNr; ++i) w.f64(m.reference[i]);
  for (std::size_t i = 0; i < kNq; ++i) w.f64(m.meas_std[i]);
  for (std::size_t i = 0; i < kNx; ++i) w.f64(m.proc_std[i]);
  w.f64(m.watchdog_s);
  for (std::size_t i = 0; i < kNp; ++i) w.f64(m.params[i]);
  for (std::size_t i = 0; i < kNu; ++i) w.f64(m.servo_tau[i]);
  w.f64(m.latency_s);
  for (std::size_t i = 0; i < kNu; ++i) w.f64(m.accel_max[i]);
  for (std::size_t i = 0; i < kNyc; ++i) w.f64(m.y_weight[i]);
  for (std::size_t i = 0; i < kNyc; ++i) w.f64(m.y_weight_terminal[i]);
  w.u8(m.substeps);
  return finish(w, Configure::kSize);
}

bool decode(const std::uint8_t* payload, std::size_t len, Configure* out) {
  if (len != Configure::kSize) return false;
  Reader r(payload, len);
  out->controller = r.u8();
  out->flags = r.u8();
  out->horizon = r.u16();
  out->max_iterations = r.u16();
  out->rate_hz = r.f64();
  out->budget_us = r.u32();
  out->tolerance = r.f64();
  out->duration_s = r.f64();
  for (std::size_t i = 0; i < kNx; ++i) out->q_diag[i] = r.f64();
  for (std::size_t i = 0; i < kNu; ++i) out->r_diag[i] = r.f64();
  for (std::size_t i = 0; i < kNx; ++i) out->p_diag[i] = r.f64();
  for (std::size_t i = 0; i < 3 * kNu; ++i) out->limits[i] = r.f64();
  for (std::size_t i = 0; i < kNr; ++i) out->reference[i] = r.f64();
  for (std::size_t i = 0; i < kNq; ++i) out->meas_std[i] = r.f64();
  for (std::size_t i = 0; i < kNx; ++i) out->proc_std[i] = r.f64();
  out->watchdog_s = r.f64();
  for (std::size_t i = 0; i < kNp; ++i) out->params[i] = r.f64();
  for (std::size_t i = 0; i < kNu; ++i) out->servo_tau[i] = r.f64();
  out->latency_s = r.f64();
  for (std::size_t i = 0; i < kNu; ++i) out->accel_max[i] = r.f64();
  for (std::size_t i = 0; i < kNyc; ++i) out->y_weight[i] = r.f64();
  for (std::size_t i = 0; i < kNyc; ++i) out->y_weight_terminal[i] = r.f64();
  out->substeps = r.u8();
  return r.ok() && r.remaining() == 0;
}

// --- START -------------------------------------------------------------------
std::size_t encode(const Start&, std::uint8_t*) {
  return 0;
}

bool decode(const std::uint8_t*, std::size_t len, Start*) {
  return len == 0;
}

// --- STOP --------------------------------------------------------------------
std::size_t encode(const Stop&, std::uint8_t*) {
  return 0;
}

bool decode(const std::uint8_t*, std::size_t len, Stop*) {
  return len == 0;
}

// --- ESTOP -------------------------------------------------------------------
std::size_t encode(const Estop&, std::uint8_t*) {
  return 0;
}

bool decode(const std::uint8_t*, std::size_t len, Estop*) {
  return len == 0;
}

// --- GET_FAULTS --------------------------------------------------------------
std::size_t encode(const GetFaults&, std::uint8_t*) {
  return 0;
}

bool decode(const std::uint8_t*, std::size_t len, GetFaults*) {
  return len == 0;
}

// --- RESET -------------------------------------------------------------------
std::size_t encode(const Reset&, std::uint8_t*) {
  return 0;
}

bool decode(const std::uint8_t*, std::size_t len, Reset*) {
  return len == 0;
}

// --- MEASUREMENT -------------------------------------------------------------
std::size_t encode(const Measurement& m, std::uint8_t* payload) {
  Writer w(payload, kMaxPayload);
  w.u32(m.tick);
  w.f64(m.time);
  w.u8(m.flags);
  for (std::size_t i = 0; i < kNq; ++i) w.f64(m.q[i]);
  return finish(w, Measurement::kSize);
}

bool decode(const std::uint8_t* payload, std::size_t len, Measurement* out) {
  if (len != Measurement::kSize) return false;
  Reader r(payload, len);
  out->tick = r.u32();
  out->time = r.f64();
  out->flags = r.u8();
  for (std::size_t i = 0; i < kNq; ++i) out->q[i] = r.f64();
  return r.ok() && r.remaining() == 0;
}

// --- REFERENCE_POINT ---------------------------------------------------------
std::size_t encode(const ReferencePoint& m, std::uint8_t* payload) {
  Writer w(payload, kMaxPayload);
  w.f64(m.time);
  for (std::size_t i = 0; i < kNy; ++i) w.f64(m.y[i]);
  return finish(w, ReferencePoint::kSize);
}

bool decode(const std::uint8_t* payload, std::size_t len, ReferencePoint* out) {
  if (len != ReferencePoint::kSize) return false;
  Reader r(payload, len);
  out->time = r.f64();
  for (std::size_t i = 0; i < kNy; ++i) out->y[i] = r.f64();
  return r.ok() && r.remaining() == 0;
}

// --- ACK ---------------------------------------------------------------------
std::size_t encode(const Ack& m, std::uint8_t* payload) {
  Writer w(payload, kMaxPayload);
  w.u8(m.acked_type);
  w.u8(m.acked_seq);
  return finish(w, Ack::kSize);
}

bool decode(const std::uint8_t* payload, std::size_t len, Ack* out) {
  if (len != Ack::kSize) return false;
  Reader r(payload, len);
  out->acked_type = r.u8();
  out->acked_seq = r.u8();
  return r.ok() && r.remaining() == 0;
}

// --- INFO --------------------------------------------------------------------
std::size_t encode(const Info& m, std::uint8_t* payload) {
  Writer w(payload, kMaxPayload);
  w.u8(m.protocol_version);
  w.u16(m.generator_version);
  w.chars(m.model_name, Info::kModelNameLen);
  w.u64(m.model_hash);
  w.u8(m.nq);
  w.u8(m.nx);
  w.u8(m.nu);
  w.u8(m.ny);
  w.u8(m.nr);
  w.u8(m.nyc);
  w.u16(m.horizon_capacity);
  w.u16(m.reference_capacity);
  w.u8(m.target);
  w.f64(m.workspace_m);
  w.f64(m.plausible_margin_m);
  w.chars(m.param_names, Info::kParamNamesLen);
  for (std::size_t i = 0; i < kNu; ++i) w.f64(m.input_min[i]);
  for (std::size_t i = 0; i < kNu; ++i) w.f64(m.input_max[i]);
  for (std::size_t i = 0; i < kNu; ++i) w.f64(m.input_speed_max[i]);
  w.chars(m.discretization, Info::kDiscretizationLen);
  w.u8(m.max_substeps);
  return finish(w, Info::kSize);
}

bool decode(const std::uint8_t* payload, std::size_t len, Info* out) {
  if (len != Info::kSize) return false;
  Reader r(payload, len);
  out->protocol_version = r.u8();
  out->generator_version = r.u16();
  r.chars(out->model_name, Info::kModelNameLen);
  out->model_hash = r.u64();
  out->nq = r.u8();
  out->nx = r.u8();
  out->nu = r.u8();
  out->ny = r.u8();
  out->nr = r.u8();
  out->nyc = r.u8();
  out->horizon_capacity = r.u16();
  out->reference_capacity = r.u16();
  out->target = r.u8();
  out->workspace_m = r.f64();
  out->plausible_margin_m = r.f64();
  r.chars(out->param_names, Info::kParamNamesLen);
  for (std::size_t i = 0; i < kNu; ++i) out->input_min[i] = r.f64();
  for (std::size_t i = 0; i < kNu; ++i) out->input_max[i] = r.f64();
  for (std::size_t i = 0; i < kNu; ++i) out->input_speed_max[i] = r.f64();
  r.chars(out->discretization, Info::kDiscretizationLen);
  out->max_substeps = r.u8();
  return r.ok() && r.remaining() == 0;
}

// --- STARTED -----------------------------------------------------------------
std::size_t encode(const Started& m, std::uint8_t* payload) {
  Writer w(payload, kMaxPayload);
  w.u8(m.controller);
  w.u8(m.status);
  w.u16(m.iterations);
  w.f64(m.cost);
  w.f64(m.dcost);
  w.u32(m.compute_us);
  w.u8(m.substeps);
  return finish(w, Started::kSize);
}

bool decode(const std::uint8_t* payload, std::size_t len, Started* out) {
  if (len != Started::kSize) return false;
  Reader r(payload, len);
  out->controller = r.u8();
  out->status = r.u8();
  out->iterations = r.u16();
  out->cost = r.f64();
  out->dcost = r.f64();
  out->compute_us = r.u32();
  out->substeps = r.u8();
  return r.ok() && r.remaining() == 0;
}

// --- COMMAND -----------------------------------------------------------------
std::size_t encode(const Command& m, std::uint8_t* payload) {
  Writer w(payload, kMaxPayload);
  w.u32(m.tick);
  w.u8(m.mode);
  w.u8(m.flags);
  for (std::size_t i = 0; i < kNu; ++i) w.f64(m.velocity[i]);
  for (std::size_t i = 0; i < kNu; ++i) w.f64(m.target[i]);
  return finish(w, Command::kSize);
}

bool decode(const std::uint8_t* payload, std::size_t len, Command* out) {
  if (len != Command::kSize) return false;
  Reader r(payload, len);
  out->tick = r.u32();
  out->mode = r.u8();
  out->flags = r.u8();
  for (std::size_t i = 0; i < kNu; ++i) out->velocity[i] = r.f64();
  for (std::size_t i = 0; i < kNu; ++i) out->target[i] = r.f64();
  return r.ok() && r.remaining() == 0;
}

// --- TELEMETRY ---------------------------------------------------------------
std::size_t encode(const Telemetry& m, std::uint8_t* payload) {
  Writer w(payload, kMaxPayload);
  w.u32(m.tick);
  for (std::size_t i = 0; i < kNx; ++i) w.f64(m.estimate[i]);
  w.u16(m.iterations);
  w.f64(m.cost);
  w.f64(m.dcost);
  w.u8(m.solver_status);
  w.u8(m.measurement_status);
  w.f64(m.nis);
  w.u32(m.compute_us);
  w.u32(m.tick_us);
  w.u32(m.budget_us);
  w.u8(m.deadline_missed);
  return finish(w, Telemetry::kSize);
}

bool decode(const std::uint8_t* payload, std::size_t len, Telemetry* out) {
  if (len != Telemetry::kSize) return false;
  Reader r(payload, len);
  out->tick = r.u32();
  for (std::size_t i = 0; i < kNx; ++i) out->estimate[i] = r.f64();
  out->iterations = r.u16();
  out->cost = r.f64();
  out->dcost = r.f64();
  out->solver_status = r.u8();
  out->measurement_status = r.u8();
  out->nis = r.f64();
  out->compute_us = r.u32();
  out->tick_us = r.u32();
  out->budget_us = r.u32();
  out->deadline_missed = r.u8();
  return r.ok() && r.remaining() == 0;
}

// --- FAULTS ------------------------------------------------------------------
std::size_t encode(const Faults& m, std::uint8_t* payload) {
  Writer w(payload, kMaxPayload);
  w.u32(m.frames_ok);
  w.u32(m.cobs_errors);
  w.u32(m.crc_errors);
  w.u32(m.short_frames);
  w.u32(m.oversize_frames);
  w.u32(m.version_errors);
  w.u32(m.unknown_type);
  w.u32(m.bad_length);
  w.u32(m.bad_value);
  w.u32(m.bad_mode);
  w.u32(m.rejected_measurements);
  w.u32(m.missing_measurements);
  w.u32(m.watchdog_trips);
  w.u32(m.vi_failures);
  w.u32(m.solver_failures);
  w.u32(m.deadline_misses);
  w.u32(m.reference_overflow);
  w.u32(m.stack_high_water_bytes);
  w.u32(m.stack_size_bytes);
  w.u32(m.estimator_resets);
  w.u32(m.nonfinite_faults);
  w.u32(m.stop_reason);
  w.u32(m.input_gap_max_us);
  w.u32(m.clamped_commands);
  return finish(w, Faults::kSize);
}

bool decode(const std::uint8_t* payload, std::size_t len, Faults* out) {
  if (len != Faults::kSize) return false;
  Reader r(payload, len);
  out->frames_ok = r.u32();
  out->cobs_errors = r.u32();
  out->crc_errors = r.u32();
  out->short_frames = r.u32();
  out->oversize_frames = r.u32();
  out->version_errors = r.u32();
  out->unknown_type = r.u32();
  out->bad_length = r.u32();
  out->bad_value = r.u32();
  out->bad_mode = r.u32();
  out->rejected_measurements = r.u32();
  out->missing_measurements = r.u32();
  out->watchdog_trips = r.u32();
  out->vi_failures = r.u32();
  out->solver_failures = r.u32();
  out->deadline_misses = r.u32();
  out->reference_overflow = r.u32();
  out->stack_high_water_bytes = r.u32();
  out->stack_size_bytes = r.u32();
  out->estimator_resets = r.u32();
  out->nonfinite_faults = r.u32();
  out->stop_reason = r.u32();
  out->input_gap_max_us = r.u32();
  out->clamped_commands = r.u32();
  return r.ok() && r.remaining() == 0;
}

// --- LOG ---------------------------------------------------------------------
std::size_t encode(const Log& m, std::uint8_t* payload) {
  Writer w(payload, kMaxPayload);
  w.u8(m.level);
  const std::size_t n = text_length(m.text, Log::kTextLen);
  w.bytes(reinterpret_cast<const std::uint8_t*>(m.text), n);
  return finish(w, Log::kMinSize + n);
}

bool decode(const std::uint8_t* payload, std::size_t len, Log* out) {
  if (len < Log::kMinSize || len > Log::kMaxSize) return false;
  Reader r(payload, len);
  out->level = r.u8();
  const std::size_t n = len - Log::kMinSize;
  r.chars(out->text, n);
  std::memset(out->text + n, 0, Log::kTextLen + 1 - n);
  return r.ok() && r.remaining() == 0;
}

// --- ERROR -------------------------------------------------------------------
std::size_t encode(const Error& m, std::uint8_t* payload) {
  Writer w(payload, kMaxPayload);
  w.u8(m.request_type);
  w.u8(m.request_seq);
  w.u8(m.code);
  w.u8(m.field);
  w.chars(m.message, Error::kMessageLen);
  return finish(w, Error::kSize);
}

bool decode(const std::uint8_t* payload, std::size_t len, Error* out) {
  if (len != Error::kSize) return false;
  Reader r(payload, len);
  out->request_type = r.u8();
  out->request_seq = r.u8();
  out->code = r.u8();
  out->field = r.u8();
  r.chars(out->message, Error::kMessageLen);
  return r.ok() && r.remaining() == 0;
}

// --- validators ----------------------------------------------------------------
bool validate(const Configure& m, Refusal* why) {
  if (!is_controller(m.controller)) return refuse(why, ConfigureField::Controller, "controller: unknown code");
  if ((m.flags & ~kConfigureFlagsMask) != 0) return refuse(why, ConfigureField::Flags, "flags: reserved bits set");
  if (!within(m.rate_hz, 1.0, 200.0, false, false)) return refuse(why, ConfigureField::RateHz, "rate_hz must be in [1, 200] Hz");
  if (!within(m.tolerance, 1e-12, 1000.0, false, false)) return refuse(why, ConfigureField::Tolerance, "tolerance must be in [1e-12, 1000]");
  if (!within(m.duration_s, 0.0, 3600.0, true, false)) return refuse(why, ConfigureField::DurationS, "duration_s must be in (0, 3600] s");
  for (std::size_t i = 0; i < kNx; ++i)
    if (!within(m.q_diag[i], 0.0, 1000000.0, false, false)) return refuse(why, ConfigureField::QDiag, "q_diag must be in [0, 1e6]");
  for (std::size_t i = 0; i < kNu; ++i)
    if (!within(m.r_diag[i], 1e-09, 1000000.0, false, false)) return refuse(why, ConfigureField::RDiag, "r_diag must be in [1e-9, 1e6]");
  for (std::size_t i = 0; i < kNx; ++i)
    if (!within(m.p_diag[i], 0.0, 1000000.0, false, false)) return refuse(why, ConfigureField::PDiag, "p_diag must be in [0, 1e6]");
  for (std::size_t i = 0; i < 2 * kNu; ++i)
    if (!within(m.limits[i], -1000.0, 1000.0, false, false)) return refuse(why, ConfigureField::Limits, "limits: a value is outside [-1000, 1000]");
  for (std::size_t i = 2 * kNu; i < 2 * kNu + kNu; ++i)
    if (!within(m.limits[i], 0.0, 10000.0, true, false)) return refuse(why, ConfigureField::Limits, "limits: a value is outside (0, 10000]");
  for (std::size_t i = 0; i < kNr; ++i)
    if (!within(m.reference[i], -1000000.0, 1000000.0, false, false)) return refuse(why, ConfigureField::Reference, "reference must be in [-1e6, 1e6]");
  for (std::size_t i = 0; i < kNq; ++i)
    if (!within(m.meas_std[i], 1e-09, 1.0, false, false)) return refuse(why, ConfigureField::MeasStd, "meas_std must be in [1e-9, 1] m");
  for (std::size_t i = 0; i < kNx; ++i)
    if (!within(m.proc_std[i], 0.0, 10.0, false, false)) return refuse(why, ConfigureField::ProcStd, "proc_std must be in [0, 10]");
  if (!within(m.watchdog_s, 0.0, 60.0, true, false)) return refuse(why, ConfigureField::WatchdogS, "watchdog_s must be in (0, 60] s");
  for (std::size_t i = 0; i < kNp; ++i)
    if (!within(m.params[i], 0.0, 1000000.0, false, false)) return refuse(why, ConfigureField::Params, "params must be in [0, 1e6]");
  for (std::size_t i = 0; i < kNu; ++i)
    if (!within(m.servo_tau[i], 0.0, 1.0, false, false)) return refuse(why, ConfigureField::ServoTau, "servo_tau must be in [0, 1] s");
  if (!within(m.latency_s, 0.0, 1.0, false, false)) return refuse(why, ConfigureField::LatencyS, "latency_s must be in [0, 1] s");
  for (std::size_t i = 0; i < kNu; ++i)
    if (!within(m.accel_max[i], 0.0, 10000.0, false, false)) return refuse(why, ConfigureField::AccelMax, "accel_max must be in [0, 10000]");
  for (std::size_t i = 0; i < kNyc; ++i)
    if (!within(m.y_weight[i], 0.0, 1000000.0, false, false)) return refuse(why, ConfigureField::YWeight, "y_weight must be in [0, 1e6]");
  for (std::size_t i = 0; i < kNyc; ++i)
    if (!within(m.y_weight_terminal[i], 0.0, 1000000.0, false, false)) return refuse(why, ConfigureField::YWeightTerminal, "y_weight_terminal must be in [0, 1e6]");
  return true;
}

bool validate(const Measurement& m, Refusal* why) {
  if ((m.flags & ~kMeasurementFlagsMask) != 0) return refuse(why, MeasurementField::Flags, "flags: reserved bits set");
  return true;
}

bool validate(const ReferencePoint& m, Refusal* why) {
  if (!within(m.time, 0.0, 1000000.0, false, false)) return refuse(why, ReferencePointField::Time, "time must be in [0, 1e6] s");
  for (std::size_t i = 0; i < kNy; ++i)
    if (!within(m.y[i], -5.0, 5.0, false, false)) return refuse(why, ReferencePointField::Y, "y must be in [-5, 5]");
  return true;
}

}  // namespace virhc::proto
