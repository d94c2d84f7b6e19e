#include "config.hpp"

#include <cmath>

#include "optimizer.hpp"

namespace virhc {

namespace {
/** @brief Every entry finite and in [lo, hi] (NaN fails every comparison). */
bool in_range(const double* v, int n, double lo, double hi) {
  for (int i = 0; i < n; ++i) {
    if (!(v[i] >= lo && v[i] <= hi)) return false;
  }
  return true;
}

bool in_range(double v, double lo, double hi) { return in_range(&v, 1, lo, hi); }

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
  if (!in_range(c.rate_hz, kMinRateHz, kMaxRateHz)) return refuse(err, kFieldRate, "rate_hz must be in [1, 200]");
  if (c.controller == ControllerKind::Rhc) {
    if (c.horizon < 1) return refuse(err, kFieldHorizon, "horizon must be >= 1");
    if (c.horizon > kMaxHorizon) return refuse(err, kFieldHorizon, "horizon over capacity", true);
  }
  if (c.max_iterations < 0) return refuse(err, kFieldMaxIterations, "max_iterations must be >= 0");
  if (c.budget_us > static_cast<std::uint32_t>(1e6 / c.rate_hz))
    return refuse(err, kFieldBudget, "budget_us exceeds the period");
  if (!in_range(c.tolerance, kMinTolerance, kMaxTolerance))
    return refuse(err, kFieldTolerance, "tolerance must be in [1e-12, 1e3]");
  if (!in_range(c.duration_s, 0.0, kMaxDurationS) || !(c.duration_s > 0.0))
    return refuse(err, kFieldDuration, "duration_s must be in (0, 3600]");
  if ((c.controller == ControllerKind::FullFf || c.controller == ControllerKind::FullFb) &&
      (plan_steps(c) < 1 || plan_steps(c) > kMaxHorizon))
    return refuse(err, kFieldDuration, "duration*rate over capacity", true);
  if (!in_range(c.weights.q.data(), kNx, 0.0, kMaxWeight)) return refuse(err, kFieldQ, "q_diag must be in [0, 1e6]");
  if (!in_range(c.weights.r.data(), kNu, kMinRWeight, kMaxWeight))
    return refuse(err, kFieldR, "r_diag must be in [1e-9, 1e6]");
  if (!in_range(c.weights.p.data(), kNx, 0.0, kMaxWeight)) return refuse(err, kFieldP, "p_diag must be in [0, 1e6]");
  const Limits& l = c.limits;
  const double pos[4] = {l.xr_min, l.xr_max, l.r_min, l.r_max};
  const double speed[2] = {l.v_xr_max, l.v_r_max};
  if (!in_range(pos, 4, -kWorkspaceM, kWorkspaceM) || !in_range(speed, 2, 0.0, kMaxSpeed))
    return refuse(err, kFieldLimits, "limits: positions in [-5, 5] m, speeds in (0, 10]");
  if (!(l.xr_min < l.xr_max) || !(0.0 < l.r_min && l.r_min < l.r_max) || !(l.v_xr_max > 0.0) || !(l.v_r_max > 0.0))
    return refuse(err, kFieldLimits, "limits need min < max, r_min > 0, v > 0");
  const SuperellipseParams& e = c.ellipse;
  const double half_axes[2] = {e.rx, e.ry};
  if (!in_range(half_axes, 2, 0.0, kWorkspaceM) || !in_range(e.n, kMinEllipsePower, kMaxEllipsePower) ||
      !in_range(e.tper, kMinPeriodS, kMaxDurationS) || !in_range(e.r0, l.r_min, l.r_max))
    return refuse(err, kFieldReference, "reference: rx, ry in [0, 5], n in [0.1, 100], tper >= 0.1, r0 in limits");
  if (!in_range(c.noise.meas_std.data(), kNq, kMinMeasStd, kMaxMeasStd))
    return refuse(err, kFieldMeasStd, "meas_std must be in [1e-9, 1] m");
  if (!in_range(c.noise.proc_std.data(), kNx, 0.0, kMaxProcStd))
    return refuse(err, kFieldProcStd, "proc_std must be in [0, 10]");
  // Shorter than a period would trip between two measurements; longer than the run
  // (or a minute) is no watchdog at all.
  if (!in_range(c.watchdog_s, 0.0, kMaxWatchdogS) || !(c.watchdog_s > 1.0 / c.rate_hz) || c.watchdog_s > c.duration_s)
    return refuse(err, kFieldWatchdog, "watchdog_s must be in (1/rate, min(duration, 60)]");
  return true;
}

}  // namespace virhc
