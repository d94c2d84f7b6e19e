#include "config_message.hpp"

namespace virhc {

// The wire layout of the arrays below is the schema's (virhc/codegen/protocol/catalog.py).
static_assert(proto::Configure::kFieldCount == 23, "a CONFIGURE field was added: map it here");
static_assert(proto::kNx == static_cast<std::size_t>(kNx) && proto::kNu == static_cast<std::size_t>(kNu) &&
                  proto::kNq == static_cast<std::size_t>(kNq) && proto::kNp == static_cast<std::size_t>(kNprm - 1) &&
                  proto::kNy == static_cast<std::size_t>(kNy) && proto::kNr == static_cast<std::size_t>(kNr) &&
                  proto::kNyc == static_cast<std::size_t>(kNyc),
              "the protocol and the core are built for different models");

namespace {
// The wire carries doubles whatever the core computes in (Real).
template <class Vec, std::size_t N>
void put(double (&dst)[N], const Vec& v) {
  static_assert(N == Vec::RowsAtCompileTime, "array size differs from the core's vector");
  for (std::size_t i = 0; i < N; ++i) dst[i] = static_cast<double>(v[static_cast<Eigen::Index>(i)]);
}
}  // namespace

ControllerConfig from_message(const proto::Configure& m) {
  ControllerConfig c;
  // An out-of-range controller byte is kept out of range so validation names it.
  c.controller = static_cast<ControllerKind>(m.controller);
  c.cold_start = (m.flags & proto::kCfgColdStart) != 0;
  c.streamed_reference = (m.flags & proto::kCfgStreamedReference) != 0;
  c.input_bounds = (m.flags & proto::kCfgInputBounds) != 0;
  c.terminal_lqr = (m.flags & proto::kCfgTerminalLqr) != 0;
  c.horizon = m.horizon;
  c.max_iterations = m.max_iterations;
  c.rate_hz = m.rate_hz;
  c.budget_us = m.budget_us;
  c.tolerance = m.tolerance;
  c.duration_s = m.duration_s;
  c.weights.q = from_wire<State>(m.q_diag);
  c.weights.r = from_wire<Input>(m.r_diag);
  c.weights.p = from_wire<State>(m.p_diag);
  // limits: per input (min, max), then per input the speed.
  for (int i = 0; i < kNu; ++i) {
    c.limits.min[i] = static_cast<Real>(m.limits[2 * i]);
    c.limits.max[i] = static_cast<Real>(m.limits[2 * i + 1]);
    c.limits.speed[i] = static_cast<Real>(m.limits[2 * kNu + i]);
  }
  c.reference = from_wire<ReferenceParams>(m.reference);
  c.noise.meas_std = from_wire<Config>(m.meas_std);
  c.noise.proc_std = from_wire<State>(m.proc_std);
  c.watchdog_s = m.watchdog_s;
  c.params = from_wire<ModelParams>(m.params);
  c.servo_tau = from_wire<Input>(m.servo_tau);
  c.latency_s = m.latency_s;
  c.accel_max = from_wire<Input>(m.accel_max);
  c.weights.y = from_wire<CostOutput>(m.y_weight);
  c.weights.y_terminal = from_wire<CostOutput>(m.y_weight_terminal);
  c.substeps = m.substeps;
  return c;
}

proto::Configure to_message(const ControllerConfig& c) {
  proto::Configure m{};
  m.controller = static_cast<std::uint8_t>(c.controller);
  m.flags = static_cast<std::uint8_t>((c.cold_start ? proto::kCfgColdStart : 0) |
                                      (c.streamed_reference ? proto::kCfgStreamedReference : 0) |
                                      (c.input_bounds ? proto::kCfgInputBounds : 0) |
                                      (c.terminal_lqr ? proto::kCfgTerminalLqr : 0));
  // Integers the wire cannot carry saturate to a value validation refuses.
  m.horizon = static_cast<std::uint16_t>(c.horizon < 0 ? 0 : (c.horizon > 0xffff ? 0xffff : c.horizon));
  m.max_iterations = static_cast<std::uint16_t>(c.max_iterations < 0 ? 0 : (c.max_iterations > 0xffff ? 0xffff : c.max_iterations));
  m.rate_hz = c.rate_hz;
  m.budget_us = c.budget_us;
  m.tolerance = c.tolerance;
  m.duration_s = c.duration_s;
  put(m.q_diag, c.weights.q);
  put(m.r_diag, c.weights.r);
  put(m.p_diag, c.weights.p);
  static_assert(sizeof m.limits == 3 * kNu * sizeof(double), "CONFIGURE limits and Limits differ");
  for (int i = 0; i < kNu; ++i) {
    m.limits[2 * i] = c.limits.min[i];
    m.limits[2 * i + 1] = c.limits.max[i];
    m.limits[2 * kNu + i] = c.limits.speed[i];
  }
  put(m.reference, c.reference);
  put(m.meas_std, c.noise.meas_std);
  put(m.proc_std, c.noise.proc_std);
  m.watchdog_s = c.watchdog_s;
  put(m.params, c.params);
  put(m.servo_tau, c.servo_tau);
  m.latency_s = c.latency_s;
  put(m.accel_max, c.accel_max);
  put(m.y_weight, c.weights.y);
  put(m.y_weight_terminal, c.weights.y_terminal);
  // Like horizon: saturated, so that validation refuses what the wire cannot carry.
  m.substeps = static_cast<std::uint8_t>(c.substeps < 0 ? 0 : (c.substeps > 0xff ? 0xff : c.substeps));
  return m;
}

}  // namespace virhc
