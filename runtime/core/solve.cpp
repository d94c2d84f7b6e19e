#include "solve.hpp"

namespace virhc {

SolveLoopReport run_solve_loop(Optimizer& opt, const SolveSchedule& schedule, const SolveBudget* budget,
                               IterationObserver observe, void* observe_ctx) {
  SolveLoopReport rep;
  const ClockFn clock = budget ? budget->clock : nullptr;
  const std::uint64_t deadline = budget ? budget->start_us + budget->budget_us : 0;
  for (;;) {
    if (schedule.max_iterations > 0 && rep.iterations >= schedule.max_iterations) break;
    std::uint64_t t0 = 0;
    if (budget) {
      // Elapsed time plus the predicted iteration must fit: starting one that cannot finish
      // would only be cut short by the line search's own deadline check.
      t0 = clock();
      if (static_cast<Real>(t0 - budget->start_us) + budget->predictor->predict() > budget->budget_us) break;
    }
    const IterationReport it = opt.iterate(schedule.at(rep.iterations), clock, deadline);
    if (budget) budget->predictor->push(static_cast<Real>(clock() - t0));
    if (observe) observe(observe_ctx, rep.iterations, it, opt);
    ++rep.iterations;
    rep.dcost = it.dcost;
    rep.last = it.status;
    if (it.converged) {
      rep.status = SolveStatus::Converged;
      break;
    }
    // Out of time, or an ESTOP: the iterate in place is still a valid rollout.
    rep.preempted = it.status == Status::Preempted;
    if (it.status == Status::BudgetExhausted || rep.preempted) break;
    if (it.status != Status::Ok) {  // no progress possible: keep the feasible iterate
      rep.status = SolveStatus::Fallback;
      break;
    }
  }
  return rep;
}

}  // namespace virhc
