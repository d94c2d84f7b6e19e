#include "messages.hpp"

#include <cstring>

#include "wire.hpp"

namespace virhc::proto {
namespace {

// Field order below is the wire order of runtime/protocol.md; each encoder is followed
// by its decoder so the two can be read side by side.

std::size_t finish(const Writer& w, std::size_t expected) {
  // A mismatch is a codec bug (the static sizes below disagree with the fields); report
  // an empty payload rather than a malformed one.
  return (w.ok() && w.size() == expected) ? w.size() : 0;
}

std::size_t text_length(const char* s, std::size_t cap) {
  std::size_t n = 0;
  while (n < cap && s[n] != '\0') ++n;
  return n;
}

void copy_text(char* dst, std::size_t cap, const char* src) {
  const std::size_t n = src ? text_length(src, cap) : 0;
  std::memset(dst, 0, cap + 1);
  if (n > 0) std::memcpy(dst, src, n);
}

}  // namespace

// --- empty messages ------------------------------------------------------------------
std::size_t encode(const Hello&, std::uint8_t*) { return 0; }
std::size_t encode(const Start&, std::uint8_t*) { return 0; }
std::size_t encode(const Stop&, std::uint8_t*) { return 0; }
std::size_t encode(const Estop&, std::uint8_t*) { return 0; }
std::size_t encode(const GetFaults&, std::uint8_t*) { return 0; }
std::size_t encode(const Reset&, std::uint8_t*) { return 0; }
bool decode(const std::uint8_t*, std::size_t len, Hello*) { return len == 0; }
bool decode(const std::uint8_t*, std::size_t len, Start*) { return len == 0; }
bool decode(const std::uint8_t*, std::size_t len, Stop*) { return len == 0; }
bool decode(const std::uint8_t*, std::size_t len, Estop*) { return len == 0; }
bool decode(const std::uint8_t*, std::size_t len, GetFaults*) { return len == 0; }
bool decode(const std::uint8_t*, std::size_t len, Reset*) { return len == 0; }

// --- INFO ------------------------------------------------------------------------------
std::size_t encode(const Info& m, std::uint8_t* payload) {
  Writer w(payload, kMaxPayload);
  w.u8(m.protocol_version);
  w.u16(m.generator_version);
  w.chars(m.model_name, Info::kModelNameLen);
  w.u64(m.model_hash);
  w.u8(m.nq);
  w.u8(m.nx);
  w.u8(m.nu);
  w.u16(m.horizon_capacity);
  w.u8(m.target);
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
  out->horizon_capacity = r.u16();
  out->target = r.u8();
  return r.ok() && r.remaining() == 0;
}

// --- CONFIGURE -------------------------------------------------------------------------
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
  w.f64s(m.q_diag, kNx);
  w.f64s(m.r_diag, kNu);
  w.f64s(m.p_diag, kNx);
  w.f64s(m.limits, kNumLimits);
  w.f64s(m.reference, kNumReference);
  w.f64s(m.meas_std, kNq);
  w.f64s(m.proc_std, kNx);
  w.f64(m.watchdog_s);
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
  r.f64s(out->q_diag, kNx);
  r.f64s(out->r_diag, kNu);
  r.f64s(out->p_diag, kNx);
  r.f64s(out->limits, kNumLimits);
  r.f64s(out->reference, kNumReference);
  r.f64s(out->meas_std, kNq);
  r.f64s(out->proc_std, kNx);
  out->watchdog_s = r.f64();
  return r.ok() && r.remaining() == 0;
}

// --- STARTED ---------------------------------------------------------------------------
std::size_t encode(const Started& m, std::uint8_t* payload) {
  Writer w(payload, kMaxPayload);
  w.u8(m.controller);
  w.u8(m.status);
  w.u16(m.iterations);
  w.f64(m.cost);
  w.f64(m.dcost);
  w.u32(m.compute_us);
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
  return r.ok() && r.remaining() == 0;
}

// --- ACK -------------------------------------------------------------------------------
std::size_t encode(const Ack& m, std::uint8_t* payload) {
  Writer w(payload, kMaxPayload);
  w.u8(static_cast<std::uint8_t>(m.acked_type));
  w.u8(m.acked_seq);
  return finish(w, Ack::kSize);
}

bool decode(const std::uint8_t* payload, std::size_t len, Ack* out) {
  if (len != Ack::kSize) return false;
  Reader r(payload, len);
  out->acked_type = static_cast<MsgType>(r.u8());
  out->acked_seq = r.u8();
  return r.ok() && r.remaining() == 0;
}

// --- MEASUREMENT -----------------------------------------------------------------------
std::size_t encode(const Measurement& m, std::uint8_t* payload) {
  Writer w(payload, kMaxPayload);
  w.u32(m.tick);
  w.f64(m.time);
  w.u8(m.flags);
  w.f64s(m.q, kNq);
  return finish(w, Measurement::kSize);
}

bool decode(const std::uint8_t* payload, std::size_t len, Measurement* out) {
  if (len != Measurement::kSize) return false;
  Reader r(payload, len);
  out->tick = r.u32();
  out->time = r.f64();
  out->flags = r.u8();
  r.f64s(out->q, kNq);
  return r.ok() && r.remaining() == 0;
}

// --- REFERENCE_POINT -------------------------------------------------------------------
std::size_t encode(const ReferencePoint& m, std::uint8_t* payload) {
  Writer w(payload, kMaxPayload);
  w.f64(m.time);
  w.f64(m.xm);
  w.f64(m.ym);
  return finish(w, ReferencePoint::kSize);
}

bool decode(const std::uint8_t* payload, std::size_t len, ReferencePoint* out) {
  if (len != ReferencePoint::kSize) return false;
  Reader r(payload, len);
  out->time = r.f64();
  out->xm = r.f64();
  out->ym = r.f64();
  return r.ok() && r.remaining() == 0;
}

// --- COMMAND ---------------------------------------------------------------------------
std::size_t encode(const Command& m, std::uint8_t* payload) {
  Writer w(payload, kMaxPayload);
  w.u32(m.tick);
  w.u8(m.mode);
  w.u8(m.flags);
  w.f64s(m.velocity, kNu);
  w.f64s(m.target, kNu);
  return finish(w, Command::kSize);
}

bool decode(const std::uint8_t* payload, std::size_t len, Command* out) {
  if (len != Command::kSize) return false;
  Reader r(payload, len);
  out->tick = r.u32();
  out->mode = r.u8();
  out->flags = r.u8();
  r.f64s(out->velocity, kNu);
  r.f64s(out->target, kNu);
  return r.ok() && r.remaining() == 0;
}

// --- TELEMETRY -------------------------------------------------------------------------
std::size_t encode(const Telemetry& m, std::uint8_t* payload) {
  Writer w(payload, kMaxPayload);
  w.u32(m.tick);
  w.f64s(m.estimate, kNx);
  w.u16(m.iterations);
  w.f64(m.cost);
  w.f64(m.dcost);
  w.u8(m.solver_status);
  w.u8(m.measurement_status);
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
  r.f64s(out->estimate, kNx);
  out->iterations = r.u16();
  out->cost = r.f64();
  out->dcost = r.f64();
  out->solver_status = r.u8();
  out->measurement_status = r.u8();
  out->compute_us = r.u32();
  out->tick_us = r.u32();
  out->budget_us = r.u32();
  out->deadline_missed = r.u8();
  return r.ok() && r.remaining() == 0;
}

// --- FAULTS ----------------------------------------------------------------------------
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
  return r.ok() && r.remaining() == 0;
}

// --- LOG -------------------------------------------------------------------------------
std::size_t encode(const Log& m, std::uint8_t* payload) {
  Writer w(payload, kMaxPayload);
  w.u8(m.level);
  const std::size_t n = text_length(m.text, Log::kMaxText);
  // No NUL and no padding: the payload length carries the text length.
  w.bytes(reinterpret_cast<const std::uint8_t*>(m.text), n);
  return finish(w, 1 + n);
}

bool decode(const std::uint8_t* payload, std::size_t len, Log* out) {
  if (len < Log::kMinSize || len > Log::kMaxSize) return false;
  Reader r(payload, len);
  out->level = r.u8();
  r.chars(out->text, len - 1);
  std::memset(out->text + len - 1, 0, Log::kMaxText + 1 - (len - 1));
  return r.ok() && r.remaining() == 0;
}

// --- ERROR -----------------------------------------------------------------------------
std::size_t encode(const Error& m, std::uint8_t* payload) {
  Writer w(payload, kMaxPayload);
  w.u8(static_cast<std::uint8_t>(m.request_type));
  w.u8(m.request_seq);
  w.u8(static_cast<std::uint8_t>(m.code));
  w.u8(m.field);
  w.chars(m.message, Error::kMessageLen);
  return finish(w, Error::kSize);
}

bool decode(const std::uint8_t* payload, std::size_t len, Error* out) {
  if (len != Error::kSize) return false;
  Reader r(payload, len);
  out->request_type = static_cast<MsgType>(r.u8());
  out->request_seq = r.u8();
  out->code = static_cast<ErrorCode>(r.u8());
  out->field = r.u8();
  r.chars(out->message, Error::kMessageLen);
  return r.ok() && r.remaining() == 0;
}

// --- helpers ---------------------------------------------------------------------------
Info make_info(std::uint16_t horizon_capacity, std::uint8_t target) {
  Info info{};
  info.protocol_version = kVersion;
  info.generator_version = static_cast<std::uint16_t>(CRANE_GENERATOR_VERSION);
  copy_text(info.model_name, Info::kModelNameLen, CRANE_MODEL_NAME);
  info.model_hash = CRANE_MODEL_HASH_U64;
  info.nq = static_cast<std::uint8_t>(kNq);
  info.nx = static_cast<std::uint8_t>(kNx);
  info.nu = static_cast<std::uint8_t>(kNu);
  info.horizon_capacity = horizon_capacity;
  info.target = target;
  return info;
}

Error make_error(MsgType request_type, std::uint8_t request_seq, ErrorCode code,
                 std::uint8_t field, const char* text) {
  Error e{};
  e.request_type = request_type;
  e.request_seq = request_seq;
  e.code = code;
  e.field = field;
  copy_text(e.message, Error::kMessageLen, text);
  return e;
}

Log make_log(LogLevel level, const char* text) {
  Log l{};
  l.level = static_cast<std::uint8_t>(level);
  copy_text(l.text, Log::kMaxText, text);
  return l;
}

}  // namespace virhc::proto
