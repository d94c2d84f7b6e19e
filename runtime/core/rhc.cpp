#include "rhc.hpp"

#include <cmath>

namespace virhc {

Status RecedingHorizon::configure(const RhcSettings& s, const CostWeights& w, Real dt) {
  const Status st = opt_->set_horizon(s.horizon);
  if (st != Status::Ok) return st;
  settings_ = s;
  dt_ = dt;
  opt_->set_weights(w);
  opt_->set_tolerance(s.tolerance);
  have_solution_ = false;
  have_window_ = false;
  predictor_.reset(s.budget_us / 3.0);  // the paper's start: a third of the period
  return Status::Ok;
}

bool RecedingHorizon::fill_reference(Real t_start) {
  const int n = settings_.horizon;
  Real changed_from, changed_below;
  ref_->take_changes(&changed_from, &changed_below);
  // Reuse stage i + shift of the previous window as stage i when the window moved on by
  // whole steps (to within 1 ns: times are sums of dt) and the reference there is unchanged.
  int shift = 0;
  if (have_window_) {
    const Real steps = (t_start - window_start_) / dt_;
    const Real rounded = std::nearbyint(steps);
    if (rounded >= 1.0 && rounded <= n && std::fabs(t_start - (window_start_ + rounded * dt_)) < 1e-9)
      shift = static_cast<int>(rounded);
  }
  have_window_ = false;
  int first_new = 0;
  if (shift > 0) {
    first_new = n + 1 - shift;
    for (int i = 0; i < first_new; ++i) {
      const Real t = t_start + i * dt_;
      if (t >= changed_from || t < changed_below) {
        first_new = i;
        break;
      }
      opt_->xref(i) = opt_->xref(i + shift);
    }
  }
  for (int i = first_new; i <= n; ++i) {
    if (preempt_due(opt_->preempt(), i)) return false;
    opt_->xref(i) = ref_->state(t_start + i * dt_);
  }
  // Stage i's reference input is the kinematic part of stage i + 1's reference configuration.
  for (int i = 0; i < n; ++i) opt_->uref(i) = rest_input(opt_->xref(i + 1).head<kNq>());
  have_window_ = true;
  window_start_ = t_start;
  return true;
}

SolveReport RecedingHorizon::solve(const State& x_start, Real t_start, ClockFn clock, std::uint64_t start_us) {
  SolveReport rep;
  // compute_us counts the optimizer alone; the budget counts from start_us (the
  // measurement's arrival), which includes sending this tick's command.
  const std::uint64_t solve_start = clock();
  const bool warm = have_solution_ && !settings_.cold_start;
  Status started = fill_reference(t_start) ? Status::Ok : Status::Preempted;
  if (started == Status::Ok) started = warm ? opt_->start_shifted(x_start) : opt_->start_cold(x_start);
  if (started != Status::Ok) {
    rep.preempted = started == Status::Preempted;
    have_solution_ = false;
    rep.status = SolveStatus::Failed;
    rep.compute_us = static_cast<std::uint32_t>(clock() - solve_start);
    return rep;
  }
  have_solution_ = true;
  rep.cost = opt_->cost();
  // The paper's first steepest step tames a cold rollout; a shifted solution is already
  // close, so Newton from the start saves an iteration there.
  const SolveSchedule schedule{settings_.first_method, warm ? 0 : 1, settings_.method, settings_.max_iterations};
  SolveBudget budget{clock, start_us, settings_.budget_us, &predictor_};
  const SolveLoopReport loop = run_solve_loop(*opt_, schedule, &budget);
  rep.status = loop.status;
  rep.iterations = loop.iterations;
  if (loop.iterations > 0) {
    rep.cost = opt_->cost();
    rep.dcost = loop.dcost;
  }
  rep.preempted = loop.preempted;
  rep.compute_us = static_cast<std::uint32_t>(clock() - solve_start);
  return rep;
}

}  // namespace virhc
