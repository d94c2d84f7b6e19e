// GENERATED FILE - DO NOT EDIT. A text form of every message, for tests.
// Written by `python -m virhc codegen` (generator version 4) from
// virhc/codegen/protocol/catalog.py; `python -m virhc codegen --check` tells if it is stale.

#include "message_text.hpp"

#include <cinttypes>
#include <cstdarg>
#include <cstdio>
#include <cstring>

namespace virhc::proto {
namespace {

struct Text {
  char* out;
  std::size_t cap;
  std::size_t len = 0;
  void add(const char* fmt, ...) {
    if (len + 1 >= cap) return;
    va_list args;
    va_start(args, fmt);
    const int n = std::vsnprintf(out + len, cap - len, fmt, args);
    va_end(args);
    if (n > 0) len = len + static_cast<std::size_t>(n) < cap ? len + static_cast<std::size_t>(n) : cap - 1;
  }
};

}  // namespace

void to_text(const Hello&, char* out, std::size_t cap) {
  out[0] = '\0';
  (void)cap;
}

void to_text(const Configure& m, char* out, std::size_t cap) {
  out[0] = '\0';
  Text t{out, cap};
  t.add("controller=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.controller));
  t.add(" flags=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.flags));
  t.add(" horizon=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.horizon));
  t.add(" max_iterations=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.max_iterations));
  t.add(" rate_hz=");
  t.add("%.17g", m.rate_hz);
  t.add(" budget_us=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.budget_us));
  t.add(" tolerance=");
  t.add("%.17g", m.tolerance);
  t.add(" duration_s=");
  t.add("%.17g", m.duration_s);
  t.add(" q_diag=");
  for (std::size_t i = 0; i < kNx; ++i) t.add(i ? ",%.17g" : "%.17g", m.q_diag[i]);
  t.add(" r_diag=");
  for (std::size_t i = 0; i < kNu; ++i) t.add(i ? ",%.17g" : "%.17g", m.r_diag[i]);
  t.add(" p_diag=");
  for (std::size_t i = 0; i < kNx; ++i) t.add(i ? ",%.17g" : "%.17g", m.p_diag[i]);
  t.add(" limits=");
  for (std::size_t i = 0; i < 3 * kNu; ++i) t.add(i ? ",%.17g" : "%.17g", m.limits[i]);
  t.add(" reference=");
  for (std::size_t i = 0; i < kNr; ++i) t.add(i ? ",%.17g" : "%.17g", m.reference[i]);
  t.add(" meas_std=");
  for (std::size_t i = 0; i < kNq; ++i) t.add(i ? ",%.17g" : "%.17g", m.meas_std[i]);
  t.add(" proc_std=");
  for (std::size_t i = 0; i < kNx; ++i) t.add(i ? ",%.17g" : "%.17g", m.proc_std[i]);
  t.add(" watchdog_s=");
  t.add("%.17g", m.watchdog_s);
  t.add(" params=");
  for (std::size_t i = 0; i < kNp; ++i) t.add(i ? ",%.17g" : "%.17g", m.params[i]);
  t.add(" servo_tau=");
  for (std::size_t i = 0; i < kNu; ++i) t.add(i ? ",%.17g" : "%.17g", m.servo_tau[i]);
  t.add(" latency_s=");
  t.add("%.17g", m.latency_s);
  t.add(" accel_max=");
  for (std::size_t i = 0; i < kNu; ++i) t.add(i ? ",%.17g" : "%.17g", m.accel_max[i]);
  t.add(" y_weight=");
  for (std::size_t i = 0; i < kNyc; ++i) t.add(i ? ",%.17g" : "%.17g", m.y_weight[i]);
  t.add(" y_weight_terminal=");
  for (std::size_t i = 0; i < kNyc; ++i) t.add(i ? ",%.17g" : "%.17g", m.y_weight_terminal[i]);
  t.add(" substeps=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.substeps));
}

void to_text(const Start&, char* out, std::size_t cap) {
  out[0] = '\0';
  (void)cap;
}

void to_text(const Stop&, char* out, std::size_t cap) {
  out[0] = '\0';
  (void)cap;
}

void to_text(const Estop&, char* out, std::size_t cap) {
  out[0] = '\0';
  (void)cap;
}

void to_text(const GetFaults&, char* out, std::size_t cap) {
  out[0] = '\0';
  (void)cap;
}

void to_text(const Reset&, char* out, std::size_t cap) {
  out[0] = '\0';
  (void)cap;
}

void to_text(const Measurement& m, char* out, std::size_t cap) {
  out[0] = '\0';
  Text t{out, cap};
  t.add("tick=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.tick));
  t.add(" time=");
  t.add("%.17g", m.time);
  t.add(" flags=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.flags));
  t.add(" q=");
  for (std::size_t i = 0; i < kNq; ++i) t.add(i ? ",%.17g" : "%.17g", m.q[i]);
}

void to_text(const ReferencePoint& m, char* out, std::size_t cap) {
  out[0] = '\0';
  Text t{out, cap};
  t.add("time=");
  t.add("%.17g", m.time);
  t.add(" y=");
  for (std::size_t i = 0; i < kNy; ++i) t.add(i ? ",%.17g" : "%.17g", m.y[i]);
}

void to_text(const Ack& m, char* out, std::size_t cap) {
  out[0] = '\0';
  Text t{out, cap};
  t.add("acked_type=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.acked_type));
  t.add(" acked_seq=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.acked_seq));
}

void to_text(const Info& m, char* out, std::size_t cap) {
  out[0] = '\0';
  Text t{out, cap};
  t.add("protocol_version=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.protocol_version));
  t.add(" generator_version=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.generator_version));
  t.add(" model_name=");
  for (std::size_t i = 0; m.model_name[i] != '\0'; ++i) t.add("%02x", static_cast<unsigned>(static_cast<unsigned char>(m.model_name[i])));
  t.add(" model_hash=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.model_hash));
  t.add(" nq=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.nq));
  t.add(" nx=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.nx));
  t.add(" nu=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.nu));
  t.add(" ny=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.ny));
  t.add(" nr=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.nr));
  t.add(" nyc=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.nyc));
  t.add(" horizon_capacity=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.horizon_capacity));
  t.add(" reference_capacity=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.reference_capacity));
  t.add(" target=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.target));
  t.add(" workspace_m=");
  t.add("%.17g", m.workspace_m);
  t.add(" plausible_margin_m=");
  t.add("%.17g", m.plausible_margin_m);
  t.add(" param_names=");
  for (std::size_t i = 0; m.param_names[i] != '\0'; ++i) t.add("%02x", static_cast<unsigned>(static_cast<unsigned char>(m.param_names[i])));
  t.add(" input_min=");
  for (std::size_t i = 0; i < kNu; ++i) t.add(i ? ",%.17g" : "%.17g", m.input_min[i]);
  t.add(" input_max=");
  for (std::size_t i = 0; i < kNu; ++i) t.add(i ? ",%.17g" : "%.17g", m.input_max[i]);
  t.add(" input_speed_max=");
  for (std::size_t i = 0; i < kNu; ++i) t.add(i ? ",%.17g" : "%.17g", m.input_speed_max[i]);
  t.add(" discretization=");
  for (std::size_t i = 0; m.discretization[i] != '\0'; ++i) t.add("%02x", static_cast<unsigned>(static_cast<unsigned char>(m.discretization[i])));
  t.add(" max_substeps=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.max_substeps));
}

void to_text(const Started& m, char* out, std::size_t cap) {
  out[0] = '\0';
  Text t{out, cap};
  t.add("controller=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.controller));
  t.add(" status=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.status));
  t.add(" iterations=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.iterations));
  t.add(" cost=");
  t.add("%.17g", m.cost);
  t.add(" dcost=");
  t.add("%.17g", m.dcost);
  t.add(" compute_us=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.compute_us));
  t.add(" substeps=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.substeps));
}

void to_text(const Command& m, char* out, std::size_t cap) {
  out[0] = '\0';
  Text t{out, cap};
  t.add("tick=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.tick));
  t.add(" mode=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.mode));
  t.add(" flags=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.flags));
  t.add(" velocity=");
  for (std::size_t i = 0; i < kNu; ++i) t.add(i ? ",%.17g" : "%.17g", m.velocity[i]);
  t.add(" target=");
  for (std::size_t i = 0; i < kNu; ++i) t.add(i ? ",%.17g" : "%.17g", m.target[i]);
}

void to_text(const Telemetry& m, char* out, std::size_t cap) {
  out[0] = '\0';
  Text t{out, cap};
  t.add("tick=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.tick));
  t.add(" estimate=");
  for (std::size_t i = 0; i < kNx; ++i) t.add(i ? ",%.17g" : "%.17g", m.estimate[i]);
  t.add(" iterations=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.iterations));
  t.add(" cost=");
  t.add("%.17g", m.cost);
  t.add(" dcost=");
  t.add("%.17g", m.dcost);
  t.add(" solver_status=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.solver_status));
  t.add(" measurement_status=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.measurement_status));
  t.add(" nis=");
  t.add("%.17g", m.nis);
  t.add(" compute_us=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.compute_us));
  t.add(" tick_us=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.tick_us));
  t.add(" budget_us=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.budget_us));
  t.add(" deadline_missed=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.deadline_missed));
}

void to_text(const Faults& m, char* out, std::size_t cap) {
  out[0] = '\0';
  Text t{out, cap};
  t.add("frames_ok=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.frames_ok));
  t.add(" cobs_errors=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.cobs_errors));
  t.add(" crc_errors=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.crc_errors));
  t.add(" short_frames=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.short_frames));
  t.add(" oversize_frames=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.oversize_frames));
  t.add(" version_errors=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.version_errors));
  t.add(" unknown_type=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.unknown_type));
  t.add(" bad_length=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.bad_length));
  t.add(" bad_value=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.bad_value));
  t.add(" bad_mode=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.bad_mode));
  t.add(" rejected_measurements=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.rejected_measurements));
  t.add(" missing_measurements=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.missing_measurements));
  t.add(" watchdog_trips=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.watchdog_trips));
  t.add(" vi_failures=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.vi_failures));
  t.add(" solver_failures=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.solver_failures));
  t.add(" deadline_misses=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.deadline_misses));
  t.add(" reference_overflow=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.reference_overflow));
  t.add(" stack_high_water_bytes=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.stack_high_water_bytes));
  t.add(" stack_size_bytes=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.stack_size_bytes));
  t.add(" estimator_resets=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.estimator_resets));
  t.add(" nonfinite_faults=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.nonfinite_faults));
  t.add(" stop_reason=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.stop_reason));
  t.add(" input_gap_max_us=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.input_gap_max_us));
  t.add(" clamped_commands=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.clamped_commands));
}

void to_text(const Log& m, char* out, std::size_t cap) {
  out[0] = '\0';
  Text t{out, cap};
  t.add("level=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.level));
  t.add(" text=");
  for (std::size_t i = 0; m.text[i] != '\0'; ++i) t.add("%02x", static_cast<unsigned>(static_cast<unsigned char>(m.text[i])));
}

void to_text(const Error& m, char* out, std::size_t cap) {
  out[0] = '\0';
  Text t{out, cap};
  t.add("request_type=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.request_type));
  t.add(" request_seq=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.request_seq));
  t.add(" code=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.code));
  t.add(" field=");
  t.add("%" PRIu64, static_cast<std::uint64_t>(m.field));
  t.add(" message=");
  for (std::size_t i = 0; m.message[i] != '\0'; ++i) t.add("%02x", static_cast<unsigned>(static_cast<unsigned char>(m.message[i])));
}

}  // namespace virhc::proto
