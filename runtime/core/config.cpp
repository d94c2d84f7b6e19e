#include "config.hpp"

#include <cmath>

#include "optimizer.hpp"

namespace virhc {

namespace {
bool finite_nonneg(const double* v, int n) {
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(v[i]) || v[i] < 0.0) return false;
  }
  return true;
}

bool positive(const double* v, int n) {
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(v[i]) || !(v[i] > 0.0)) return false;
  }
  return true;
}

bool refuse(ConfigError* err, std::uint8_t field, const char* message, bool over_capacity = false) {
  err->field = field;
  err->message = message;
  err->over_capacity = over_capacity;
  return false;
}
}  // namespace

int plan_steps(const ControllerConfig& c) { return static_cast<int>(std::lround(c.duration_s * c.rate_hz)); }

std::uint32_t effective_budget_us(const ControllerConfig& c) {
  if (c.budget_us > 0) return c.budget_us;
  return static_cast<std::uint32_t>(kDefaultBudgetFraction * 1e6 / c.rate_hz);
}

bool validate(const ControllerConfig& c, ConfigError* err) {
  if (static_cast<int>(c.controller) > static_cast<int>(ControllerKind::FullFb))
    return refuse(err, kFieldController, "controller must be 0..4");
  if (!std::isfinite(c.rate_hz) || c.rate_hz < kMinRateHz || c.rate_hz > kMaxRateHz)
    return refuse(err, kFieldRate, "rate_hz must be in [1, 200]");
  if (c.controller == ControllerKind::Rhc) {
    if (c.horizon < 1) return refuse(err, kFieldHorizon, "horizon must be >= 1");
    if (c.horizon > kMaxHorizon) return refuse(err, kFieldHorizon, "horizon over capacity", true);
  }
  if (c.max_iterations < 0) return refuse(err, kFieldMaxIterations, "max_iterations must be >= 0");
  if (c.budget_us > static_cast<std::uint32_t>(1e6 / c.rate_hz))
    return refuse(err, kFieldBudget, "budget_us exceeds the period");
  if (!std::isfinite(c.tolerance) || !(c.tolerance > 0.0)) return refuse(err, kFieldTolerance, "tolerance must be > 0");
  if (!std::isfinite(c.duration_s) || !(c.duration_s > 0.0) || c.duration_s > 3600.0)
    return refuse(err, kFieldDuration, "duration_s must be in (0, 3600]");
  if ((c.controller == ControllerKind::FullFf || c.controller == ControllerKind::FullFb) &&
      (plan_steps(c) < 1 || plan_steps(c) > kMaxHorizon))
    return refuse(err, kFieldDuration, "duration*rate over capacity", true);
  if (!finite_nonneg(c.weights.q.data(), kNx)) return refuse(err, kFieldQ, "q_diag must be finite, >= 0");
  if (!positive(c.weights.r.data(), kNu)) return refuse(err, kFieldR, "r_diag must be finite, > 0");
  if (!finite_nonneg(c.weights.p.data(), kNx)) return refuse(err, kFieldP, "p_diag must be finite, >= 0");
  const Limits& l = c.limits;
  const double lim[6] = {l.xr_min, l.xr_max, l.r_min, l.r_max, l.v_xr_max, l.v_r_max};
  for (double v : lim) {
    if (!std::isfinite(v)) return refuse(err, kFieldLimits, "limits must be finite");
  }
  if (!(l.xr_min < l.xr_max) || !(0.0 < l.r_min && l.r_min < l.r_max) || !(l.v_xr_max > 0.0) || !(l.v_r_max > 0.0))
    return refuse(err, kFieldLimits, "limits need min < max, r_min > 0, v > 0");
  const SuperellipseParams& e = c.ellipse;
  const double ep[5] = {e.rx, e.ry, e.n, e.tper, e.r0};
  if (!finite_nonneg(ep, 5) || !(e.n > 0.0) || !(e.tper > 0.0) || !(e.r0 > 0.0))
    return refuse(err, kFieldReference, "reference needs rx, ry >= 0 and n, tper, r0 > 0");
  if (!positive(c.noise.meas_std.data(), kNq)) return refuse(err, kFieldMeasStd, "meas_std must be > 0");
  if (!finite_nonneg(c.noise.proc_std.data(), kNx)) return refuse(err, kFieldProcStd, "proc_std must be >= 0");
  if (!std::isfinite(c.watchdog_s) || !(c.watchdog_s > 0.0)) return refuse(err, kFieldWatchdog, "watchdog_s must be > 0");
  return true;
}

}  // namespace virhc
