/**
 * @file full_horizon.cpp
 * @brief The full-horizon controllers of the control core: full-ff plays back one plan
 * optimized over the whole run at START, full-fb adds TV-LQR feedback about it.
 *
 * Built only with VIRHC_CONTROLLERS=all (controller_set.hpp): the plan needs
 * duration * rate stages of RAM, and the optimizer as many.
 */
#include "control_core.hpp"

static_assert(virhc::kFullHorizonBuilt, "full_horizon.cpp is built only with the full-horizon controllers");

namespace virhc {

namespace {
constexpr int kFullMaxIterations = 100;
constexpr Real kFullTolerance = 1e-6;
constexpr int kFullFirstIterations = 2;  // trep's schedule: quasi-Newton first, then Newton
}  // namespace

StartReport ControlCore::plan_full_horizon() {
  StartReport rep;
  const int n = plan_steps(cfg_);
  if (opt_.set_horizon(n) != Status::Ok) return rep;
  opt_.set_weights(cfg_.weights);
  opt_.set_tolerance(kFullTolerance);
  for (int k = 0; k <= n; ++k) {
    if (preempt_due(opt_.preempt(), k)) {
      rep.preempted = true;
      return rep;
    }
    opt_.xref(k) = ref_.state(k * dt_);
    if (k < n) opt_.uref(k) = ref_.input(k * dt_, dt_);
  }
  State x0;
  const Status st = vi_.rest_state(ref_.configs(0.0), &x0);
  const Status rolled = st == Status::Ok ? opt_.start_cold(x0) : st;
  if (rolled != Status::Ok) {
    rep.preempted = rolled == Status::Preempted;
    rep.field = rep.preempted ? kFieldNone : field_id(ConfigureField::DurationS);
    rep.message = rep.preempted ? "START preempted by ESTOP" : "duration_s: plan's rollout has no VI solution";
    return rep;
  }
  const SolveSchedule schedule{Method::Quasi, kFullFirstIterations, Method::Newton, kFullMaxIterations};
  const SolveLoopReport loop = run_solve_loop(opt_, schedule);
  rep.status = loop.status;
  rep.iterations = loop.iterations;
  rep.dcost = loop.dcost;
  if (loop.preempted) {
    rep.preempted = true;
    rep.message = "START preempted by ESTOP";
    return rep;
  }
  rep.cost = opt_.cost();
  plan_n_ = n;
  for (int k = 0; k <= n; ++k) plan_x_[k] = opt_.x(k);
  for (int k = 0; k < n; ++k) plan_u_[k] = opt_.u(k);
  if (cfg_.controller == ControllerKind::FullFb) {
    const Status gains = opt_.tracking_gains(plan_k_.data());
    if (gains != Status::Ok) {
      rep.preempted = gains == Status::Preempted;
      rep.message = rep.preempted ? "START preempted by ESTOP" : "full horizon: no feedback gains";
      return rep;
    }
  }
  rep.ok = true;
  return rep;
}

Input ControlCore::plan_input(std::uint32_t tick, const State& xhat) const {
  // Compared unsigned: any tick past the plan holds its last stage.
  const int i = tick < static_cast<std::uint32_t>(plan_n_) ? static_cast<int>(tick) : plan_n_ - 1;
  if (cfg_.controller == ControllerKind::FullFf) return plan_u_[i];
  return plan_u_[i] - plan_k_[i] * (xhat - plan_x_[i]);
}

}  // namespace virhc
