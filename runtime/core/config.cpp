#include "config.hpp"

#include <cmath>

#include "config_message.hpp"
#include "controller_set.hpp"
#include "model.hpp"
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

const char* reference_path_refusal(const ControllerConfig& c, PreemptFn look) {
  Params prm;
  prm[0] = 1.0 / c.rate_hz;
  prm.tail<kNprm - 1>() = c.params;
  const ModelVi vi(prm);
  // The run starts at rest where the reference starts (a streamed reference too, until its
  // first point): there the actuators must be within the configured limits.
  Output y;
  Config q;
  if (vi.builtin_reference(0.0, c.reference, &y) != Status::Ok || vi.reference_configuration(y, nullptr, &q) != Status::Ok)
    return "reference start has no configuration";
  if ((q.tail<kNk>().array() < c.limits.min.head<kNk>().array()).any() ||
      (q.tail<kNk>().array() > c.limits.max.head<kNk>().array()).any())
    return "reference start not within limits";
  // The built-in path itself, sampled over the run: each output within the workspace and
  // each configuration the reference map gives within the model's plausibility bounds (a
  // measurement outside them is rejected, so a path there could not be followed). Not the
  // configured limits: they may be narrower on purpose (the final clamp and the barriers hold
  // them).
  const Config plausible_lo = ModelFacts::plausible_min(), plausible_hi = ModelFacts::plausible_max();
  Config warm = q;
  for (int k = 0; k <= kReferencePathSamples; ++k) {
    // A long check reads the input like any long computation (an ESTOP is acted on at once);
    // it does not stop: a configuration changes nothing that moves.
    if (look && (k & (kPreemptEvery - 1)) == kPreemptEvery - 1) static_cast<void>(look());
    const Real t = c.duration_s * static_cast<Real>(k) / static_cast<Real>(kReferencePathSamples);
    if (vi.builtin_reference(t, c.reference, &y) != Status::Ok || !y.allFinite() ||
        !(y.cwiseAbs().array() <= kWorkspaceM).all())
      return "reference path leaves the workspace";
    if (vi.reference_configuration(y, &warm, &q) != Status::Ok) return "reference path has no configuration";
    warm = q;
    if (!((q.array() >= plausible_lo.array()).all() && (q.array() <= plausible_hi.array()).all()))
      return "reference path beyond plausibility bounds";
  }
  return nullptr;
}

int plan_steps(const ControllerConfig& c) { return static_cast<int>(std::lround(c.duration_s * c.rate_hz)); }

std::uint32_t effective_budget_us(const ControllerConfig& c) {
  if (c.budget_us > 0) return c.budget_us;
  return static_cast<std::uint32_t>(kDefaultBudgetFraction * 1e6 / c.rate_hz);
}

bool validate(const ControllerConfig& c, ConfigError* err, PreemptFn look) {
  // Each field's own range, by the generated check of its wire form (one source: the schema).
  proto::Refusal why;
  if (!proto::validate(to_message(c), &why)) {
    err->field = why.field;
    err->message = why.message;
    err->over_capacity = false;
    return false;
  }
  // Then the relations between fields and the capacities of this build, in wire order: the
  // first field that fails is named (protocol.md section 9 lists them from the schema).
  if (const char* why_not = controller_not_built(c.controller))
    return refuse(err, ConfigureField::Controller, why_not, true);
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
  // Each input's range within what the model allows: a kinematic configuration's plausibility
  // bounds (a measurement outside them is refused, so a limit there could never be checked),
  // a force input's own limits; its speed (rate) at most the actuator's.
  const Limits& l = c.limits;
  const Config plausible_lo = ModelFacts::plausible_min(), plausible_hi = ModelFacts::plausible_max();
  const Input model_lo = ModelFacts::input_min(), model_hi = ModelFacts::input_max();
  const Input model_speed = ModelFacts::input_speed_max();
  for (int i = 0; i < kNu; ++i) {
    const Real lo = i < kNk ? plausible_lo[kNd + i] : model_lo[i];
    const Real hi = i < kNk ? plausible_hi[kNd + i] : model_hi[i];
    if (!(l.min[i] < l.max[i]) || !(l.min[i] >= lo && l.max[i] <= hi) ||
        !(l.speed[i] > 0.0 && l.speed[i] <= model_speed[i]))
      return refuse(err, ConfigureField::Limits, "limits beyond the model's, or min >= max");
  }
  const ReferenceParams r_lo = ModelFacts::reference_min(), r_hi = ModelFacts::reference_max();
  for (int i = 0; i < kNr; ++i) {
    if (!(c.reference[i] >= r_lo[i] && c.reference[i] <= r_hi[i]))
      return refuse(err, ConfigureField::Reference, "reference parameter outside model's range");
  }
  if (const char* why_not = reference_path_refusal(c, look))
    return refuse(err, ConfigureField::Reference, why_not);
  // Shorter than a period would trip between two measurements; longer than the run is no
  // watchdog at all.
  if (!(c.watchdog_s > 1.0 / c.rate_hz) || !(c.watchdog_s <= c.duration_s))
    return refuse(err, ConfigureField::WatchdogS, "watchdog_s: not in (1/rate_hz, duration_s]");
  for (int i = 0; i < kNu; ++i) {
    if (c.servo_tau[i] == 0.0) continue;
    if (i >= kNk) return refuse(err, ConfigureField::ServoTau, "servo_tau of a force input must be 0");
    if (!kActuatorModelBuilt)
      return refuse(err, ConfigureField::ServoTau, "servo_tau: servo model not built in", true);
  }
  if (!kActuatorModelBuilt && c.latency_s != 0.0)
    return refuse(err, ConfigureField::LatencyS, "latency_s: latency model not built in", true);
  if (!kOutputCostBuilt && output_cost_on(c.weights.y))
    return refuse(err, ConfigureField::YWeight, "output cost not built in (VIRHC_OUTPUT_COST=OFF)", true);
  if (!kOutputCostBuilt && output_cost_on(c.weights.y_terminal))
    return refuse(err, ConfigureField::YWeightTerminal, "output cost not built in (VIRHC_OUTPUT_COST=OFF)", true);
  // The estimator interpolates the sample between the last two steps (ekf.hpp).
  if (!(c.latency_s <= 1.0 / c.rate_hz)) return refuse(err, ConfigureField::LatencyS, "latency_s over one period");
  if (c.substeps < 1 || c.substeps > kMaxSubsteps)
    return refuse(err, ConfigureField::Substeps, "substeps must be in 1..INFO max_substeps");
  return true;
}

}  // namespace virhc
