/**
 * @file solve.hpp
 * @brief The one loop that drives Optimizer::iterate: a method schedule, an iteration cap,
 * and optionally a time budget, until convergence or no further progress.
 *
 * The receding-horizon controller, the full-horizon plan and the Python binding's optimizer
 * and solver timing all run this loop, so what "converged", "out of budget" and "fallback"
 * mean is decided in one place. Barrier continuation happens inside iterate(): an iteration
 * that lowers eps is not converged, so the loop simply goes on.
 */
#pragma once

#include <cstdint>

#include "optimizer.hpp"
#include "protocol_enums.hpp"

namespace virhc {

/** @brief How an optimization ended: TELEMETRY solver_status (generated from the protocol schema). */
using SolveStatus = proto::SolverStatus;

/** @brief Weighted average of the last three iteration times (newest weighs most). */
class IterationTimePredictor {
 public:
  void reset(Real initial_us) {
    for (Real& s : samples_) s = initial_us;
  }
  void push(Real us) {
    samples_[0] = samples_[1];
    samples_[1] = samples_[2];
    samples_[2] = us;
  }
  Real predict() const { return (2.0 * samples_[0] + 4.0 * samples_[1] + 10.0 * samples_[2]) / 16.0; }

 private:
  Real samples_[3] = {0.0, 0.0, 0.0};
};

/** @brief Which model each iteration uses, and how many iterations at most. */
struct SolveSchedule {
  Method first_method = Method::Steepest;  ///< for the first @ref first_iterations iterations
  int first_iterations = 0;
  Method method = Method::Newton;  ///< for every later iteration
  int max_iterations = 0;          ///< 0 = no cap (then a budget or convergence must end the loop)

  Method at(int i) const { return i < first_iterations ? first_method : method; }
};

/**
 * @brief A time budget: no iteration starts unless its predicted duration still fits
 * before start_us + budget_us, and the line search stops at that deadline.
 */
struct SolveBudget {
  ClockFn clock = nullptr;
  std::uint64_t start_us = 0;
  std::uint32_t budget_us = 0;
  IterationTimePredictor* predictor = nullptr;  ///< updated with every iteration's duration
};

/** @brief Called after every iteration (the binding's per-iteration report); no heap, so a plain pointer. */
using IterationObserver = void (*)(void* ctx, int index, const IterationReport& rep, const Optimizer& opt);

struct SolveLoopReport {
  /** Converged; Fallback (no progress possible, the feasible iterate kept); Budget otherwise
   *  (the cap, the budget, or a preemption). */
  SolveStatus status = SolveStatus::Budget;
  int iterations = 0;
  Real dcost = 0.0;        ///< of the last iteration
  bool preempted = false;  ///< the last iteration was cut short by an ESTOP
  Status last = Status::Ok;  ///< the last iteration's status
};

/**
 * @brief Iterate @p opt (already started: feasible) by @p schedule, within @p budget if given.
 * Any iterate it stops at is a rollout of the VI, so the controls in place stay valid.
 */
SolveLoopReport run_solve_loop(Optimizer& opt, const SolveSchedule& schedule, const SolveBudget* budget = nullptr,
                               IterationObserver observe = nullptr, void* observe_ctx = nullptr);

}  // namespace virhc
