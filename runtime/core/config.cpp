#include "config.hpp"

#include <cmath>

#include "config_message.hpp"
#include "optimizer.hpp"

namespace virhc {

namespace {
bool refuse(ConfigError* err, ConfigureField field, const char* message, bool over_capacity = false) {
  err->field = field_id(field);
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
  // Each field's own range, by the generated check of its wire form (one source: the schema).
  proto::Refusal why;
  if (!proto::validate(to_message(c), &why)) {
    err->field = why.field;
    err->message = why.message;
    err->over_capacity = false;
    return false;
  }
  // Then the relations between fields and the capacities of this build.
  if (c.controller == ControllerKind::Rhc) {
    if (c.horizon < 1) return refuse(err, ConfigureField::Horizon, "horizon must be >= 1");
    if (c.horizon > kMaxHorizon) return refuse(err, ConfigureField::Horizon, "horizon over capacity", true);
  }
  if (c.max_iterations < 0) return refuse(err, ConfigureField::MaxIterations, "max_iterations must be >= 0");
  if (c.budget_us > static_cast<std::uint32_t>(1e6 / c.rate_hz))
    return refuse(err, ConfigureField::BudgetUs, "budget_us exceeds the period");
  if ((c.controller == ControllerKind::FullFf || c.controller == ControllerKind::FullFb) &&
      (plan_steps(c) < 1 || plan_steps(c) > kMaxHorizon))
    return refuse(err, ConfigureField::DurationS, "duration*rate over capacity", true);
  const Limits& l = c.limits;
  if (!(l.xr_min < l.xr_max) || !(0.0 < l.r_min && l.r_min < l.r_max) || !(l.v_xr_max > 0.0) || !(l.v_r_max > 0.0))
    return refuse(err, ConfigureField::Limits, "limits need min < max, r_min > 0, v > 0");
  if (!(c.ellipse.r0 >= l.r_min && c.ellipse.r0 <= l.r_max))
    return refuse(err, ConfigureField::Reference, "reference: r0 must be within r_min, r_max");
  // Shorter than a period would trip between two measurements; longer than the run is no
  // watchdog at all.
  if (!(c.watchdog_s > 1.0 / c.rate_hz) || !(c.watchdog_s <= c.duration_s))
    return refuse(err, ConfigureField::WatchdogS, "watchdog_s must be in (1/rate, min(duration, 60)]");
  return true;
}

}  // namespace virhc
