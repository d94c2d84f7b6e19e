/**
 * @file rhc.hpp
 * @brief Receding horizon control with a hard time budget.
 *
 * Each tick optimizes the window starting one step ahead of real time (the
 * caller passes the predicted state), warm started by shifting the previous
 * solution (or cold, from a rollout of the reference inputs as in the paper).
 * Before every iteration a predictor of its duration (weighted average of the
 * last three, weights 2, 4, 10 as in the paper's code) decides whether it
 * still fits; the deadline is also checked between line-search trials. Any
 * iterate is a feasible rollout, so whatever is there at the deadline is valid.
 */
#pragma once

#include <cstdint>

#include "optimizer.hpp"
#include "reference.hpp"
#include "solve.hpp"

namespace virhc {

struct RhcSettings {
  int horizon = 15;
  Real tolerance = 1e-6;       ///< converged when |dcost| < tolerance
  int max_iterations = 0;      ///< 0 = no cap
  std::uint32_t budget_us = 0; ///< time allowed for one solve
  bool cold_start = false;
  Method first_method = Method::Steepest;  ///< the paper: one steepest iteration,
  Method method = Method::Newton;          ///< then Newton
};

struct SolveReport {
  SolveStatus status = SolveStatus::None;
  int iterations = 0;
  Real cost = 0.0;
  Real dcost = 0.0;
  std::uint32_t compute_us = 0;
  bool preempted = false;  ///< an ESTOP cut the solve short
};

class RecedingHorizon {
 public:
  RecedingHorizon(Optimizer* opt, Reference* ref) : opt_(opt), ref_(ref) {}

  /** @brief Apply settings; forgets the previous solution. */
  Status configure(const RhcSettings& s, const CostWeights& w, Real dt);

  /** @brief Forget the previous solution (next solve starts cold). */
  void reset() {
    have_solution_ = false;
    have_window_ = false;
  }

  /**
   * @brief Optimize the window that starts at time @p t_start from @p x_start.
   * @param start_us the HAL time the budget is counted from.
   */
  SolveReport solve(const State& x_start, Real t_start, ClockFn clock, std::uint64_t start_us);

  /** @brief First input of the last solution (valid unless the last status was Failed). */
  const Input& first_input() const { return opt_->u(0); }

  /** @brief Input @p i steps into the last solution (the window's horizon bounds @p i). */
  const Input& input_at(int i) const { return opt_->u(i); }
  int horizon() const { return settings_.horizon; }

 private:
  /**
   * @brief The reference of the window from @p t_start; false if preempted. Stages the
   * previous window already solved (it started whole steps earlier and the reference did
   * not change there) are shifted instead of solving the reference map again.
   */
  bool fill_reference(Real t_start);

  Optimizer* opt_;
  Reference* ref_;
  bool have_window_ = false;  ///< the optimizer's xref holds the window from window_start_
  Real window_start_ = 0.0;
  RhcSettings settings_;
  Real dt_ = 0.1;
  bool have_solution_ = false;
  IterationTimePredictor predictor_;
};

}  // namespace virhc
