#include "configure_message.hpp"

namespace virhc::firmware {

ControllerConfig from_message(const proto::Configure& m) {
  ControllerConfig c;
  // An out-of-range controller byte is kept out of range so validate() names it.
  c.controller = static_cast<ControllerKind>(m.controller);
  c.cold_start = (m.flags & proto::kCfgColdStart) != 0;
  c.streamed_reference = (m.flags & proto::kCfgStreamedReference) != 0;
  c.horizon = m.horizon;
  c.max_iterations = m.max_iterations;
  c.rate_hz = m.rate_hz;
  c.budget_us = m.budget_us;
  c.tolerance = m.tolerance;
  c.duration_s = m.duration_s;
  c.weights.q = State(m.q_diag);
  c.weights.r = Input(m.r_diag);
  c.weights.p = State(m.p_diag);
  c.limits = Limits{m.limits[0], m.limits[1], m.limits[2], m.limits[3], m.limits[4], m.limits[5]};
  c.ellipse = SuperellipseParams{m.reference[0], m.reference[1], m.reference[2], m.reference[3], m.reference[4]};
  c.noise.meas_std = Config(m.meas_std);
  c.noise.proc_std = State(m.proc_std);
  c.watchdog_s = m.watchdog_s;
  return c;
}

}  // namespace virhc::firmware
