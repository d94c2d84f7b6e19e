/**
 * @file optimizer.hpp
 * @brief trep's discrete projection-based trajectory optimizer on fixed-size storage.
 *
 * One iteration from a feasible (X, U): linearize along it (reusing the step
 * solutions W that produced it), projection gains by time-varying LQR
 * (Qproj = I, Rproj = I), a descent direction from a time-varying LQ with the
 * steepest / quasi-Newton / Newton model (falling back Newton -> quasi ->
 * steepest while dcost > 0 or the LQ is not strictly convex), then an Armijo
 * search over projected trials. Every accepted iterate is a rollout of the VI,
 * so stopping after any iteration leaves valid controls. The Python twin is
 * virhc/host/reference_optimizer.py; tests hold the two to 1e-8.
 *
 * Optional box bounds on the inputs (input_barrier.hpp, off by default) and the model's path
 * constraints c(x, u) <= 0 (path_barrier.hpp, with them): relaxed log barriers in the running
 * cost with exact gradient and Hessian, eps lowered each time the iteration converges until
 * eps_final (docs/constraints.md).
 *
 * Optional output costs (output_cost.hpp, on when a weight of CostWeights::y or y_terminal is
 * nonzero): their gradient in every direction, their Gauss-Newton Hessian in the quasi-Newton
 * and Newton models, and the Newton model adds the output's own curvature, as it adds the VI's.
 */
#pragma once

#include <array>
#include <cstdint>

#include "capacity.hpp"
#include "cost.hpp"
#include "input_barrier.hpp"
#include "model.hpp"
#include "output_cost.hpp"
#include "path_barrier.hpp"
#include "preempt.hpp"

namespace virhc {

/** @brief The quadratic model of a descent direction. */
enum class Method : std::uint8_t { Steepest = 0, Quasi = 1, Newton = 2 };

/** @brief Armijo settings (trep's defaults). */
struct ArmijoSettings {
  Real beta = 0.7;
  Real alpha = 1e-5;
  int max_trials = 30;
};

/** @brief What one iteration did. */
struct IterationReport {
  Status status = Status::Ok;  ///< Ok, LineSearchFailed, BudgetExhausted, or a VI failure while linearizing
  Method method = Method::Steepest;  ///< the model finally used
  bool converged = false;            ///< |dcost| < tolerance (at the final barrier weight): no step taken
  bool barrier_lowered = false;      ///< |dcost| < tolerance above the final barrier weight: eps lowered instead
  int trials = 0;                    ///< Armijo trials evaluated
  Real cost = 0.0;                   ///< cost after the iteration
  Real dcost = 0.0;                  ///< directional derivative of the direction found
};

/** @brief A clock for deadlines inside an iteration: microseconds, monotonic. */
using ClockFn = std::uint64_t (*)();

class Optimizer {
 public:
  explicit Optimizer(const ModelVi* vi) : vi_(vi) {}

  /** @brief Horizon N <= kMaxHorizon; resets the iterate. */
  Status set_horizon(int n);
  int horizon() const { return n_; }

  void set_weights(const CostWeights& w) {
    weights_ = w;
    output_on_ = kOutputCostBuilt && output_cost_on(w.y);
    terminal_output_on_ = kOutputCostBuilt && output_cost_on(w.y_terminal);
  }
  const CostWeights& weights() const { return weights_; }
  void set_tolerance(Real tol) { tolerance_ = tol; }
  void set_armijo(const ArmijoSettings& a) { armijo_ = a; }
  void set_preempt(PreemptFn f) { preempt_ = f; }
  /** @brief Input bounds as barriers (used when @p s.enabled); the next start begins at eps_start. */
  void set_barrier(const InputBounds& b, const BarrierSettings& s) {
    bounds_ = b;
    barrier_ = s;
    eps_ = s.eps_start;
  }
  const BarrierSettings& barrier() const { return barrier_; }
  /**
   * @brief Terminal cost 1/2 e'Pe with a full, symmetric P (the LQR's cost-to-go at the
   * reference: a short horizon then sees what its final state will still cost) instead of
   * diag(weights.p); clear_terminal_matrix() goes back to the diagonal.
   */
  void set_terminal_matrix(const MatA& p) {
    terminal_ = p;
    full_terminal_ = true;
  }
  void clear_terminal_matrix() { full_terminal_ = false; }
  bool full_terminal() const { return full_terminal_; }
  const InputBounds& bounds() const { return bounds_; }
  /** @brief The barrier weight the current cost is computed with (0 when the barriers are off). */
  Real barrier_eps() const { return barrier_.enabled ? eps_ : 0.0; }
  PreemptFn preempt() const { return preempt_; }

  /** @brief Reference states x_ref(0..N) and inputs u_ref(0..N-1), written in place by the caller. */
  State& xref(int k) { return xref_[k]; }
  Input& uref(int k) { return uref_[k]; }

  /** @brief Start from a rollout of the given inputs (one per stage) from @p x0. */
  Status start_rollout(const State& x0, const Input* inputs);

  /** @brief Start from a rollout of the reference inputs (the paper's cold start). */
  Status start_cold(const State& x0);

  /**
   * @brief Warm start: shift the current solution one step and project it from @p x0.
   *
   * The last stage repeats the final input and gain; needs a previous solution of the
   * same horizon (else falls back to start_cold).
   */
  Status start_shifted(const State& x0);

  /** @brief One iteration with model @p method; @p deadline_us (0 = none) bounds the line search. */
  IterationReport iterate(Method method, ClockFn clock = nullptr, std::uint64_t deadline_us = 0);

  bool feasible() const { return feasible_; }
  Real cost() const { return cost_; }
  Real last_dcost() const { return dcost_; }
  const State& x(int k) const { return x_[k]; }
  const Input& u(int k) const { return u_[k]; }
  /** @brief Projection gain of the last linearization (TV-LQR with identity weights). */
  const Gain& projection_gain(int k) const { return kp_[k]; }

  /** @brief TV-LQR gains along the current iterate with the cost weights (full-horizon feedback). */
  Status tracking_gains(Gain* out) const;

  /** @brief Total cost of the current trajectory (recomputed; barriers included when on). */
  Real total_cost() const;

  /** @brief The largest bound violation of the current iterate, in each bound's normalized slack (<= 0: none). */
  Real bound_violation() const;

 private:
  Status linearize_all();
  Status projection_gains();
  void cost_gradients();
  Status descent(Method m);
  Status simulate_direction(Real* dcost);
  Status adjoint();
  Status project_trial(Real lam, Real* cost);
  /** @brief Stage cost: tracking plus, when on, the barriers at the current eps. */
  Real stage_cost(int k, const State& x, const Input& u) const {
    Real j = running_cost(weights_, x - xref_[k], u - uref_[k]);
    if (output_on()) j += output_cost(*vi_, weights_.y, x, u, xref_[k], uref_[k]);
    if (!barrier_.enabled) return j;
    const Real jb = j + stage_barrier(bounds_, barrier_, eps_, vi_->dt(), x, u);
    if constexpr (kNpc > 0) {
      if (barrier_.path_constraints) return jb + stage_path_barrier(*vi_, barrier_, eps_, x, u);
    }
    return jb;
  }
  /** @brief Adds the barriers' Hessian at stage @p k into the LQ's model terms (when on). */
  void add_barrier_hessian(int k, MatA* qq, MatB* s, MatUU* rr) const {
    if (!barrier_.enabled) return;
    const BarrierDerivatives hessian{nullptr, nullptr, qq, s, rr, false};
    stage_barrier(bounds_, barrier_, eps_, vi_->dt(), x_[k], u_[k], hessian);
    if constexpr (kNpc > 0) {
      if (barrier_.path_constraints) stage_path_barrier(*vi_, barrier_, eps_, x_[k], u_[k], hessian);
    }
  }
  /** @brief Whether the running / terminal output cost is on (never in a build without it). */
  bool output_on() const { return kOutputCostBuilt && output_on_; }
  bool terminal_output_on() const { return kOutputCostBuilt && terminal_output_on_; }
  /** @brief Adds the output cost's Hessian at stage @p k (Gauss-Newton; @p exact: with its curvature). */
  void add_output_hessian(int k, MatA* qq, MatB* s, MatUU* rr, bool exact) const {
    if (!output_on()) return;
    const OutputCostDerivatives hessian{nullptr, nullptr, qq, s, rr, exact};
    output_cost(*vi_, weights_.y, x_[k], u_[k], xref_[k], uref_[k], hessian);
  }
  /**
   * @brief The whole terminal cost at @p xn: the state's and, when on, the output's. The
   * terminal cost output takes the last reference input (x_N has no input of its own).
   */
  Real terminal_total(const State& xn) const {
    const Real j = terminal(xn - xref_[n_]);
    if (!terminal_output_on()) return j;
    return j + output_cost(*vi_, weights_.y_terminal, xn, uref_[n_ - 1], xref_[n_], uref_[n_ - 1]);
  }
  /** @brief Adds the terminal output cost's gradient and Hessian at x_N (when on). */
  void add_terminal_output(State* g, MatA* h, bool exact) const {
    if (!terminal_output_on()) return;
    const OutputCostDerivatives d{g, nullptr, h, nullptr, nullptr, exact};
    output_cost(*vi_, weights_.y_terminal, x_[n_], uref_[n_ - 1], xref_[n_], uref_[n_ - 1], d);
  }
  /** @brief The terminal cost, its gradient and its Hessian at x_N - xref_N = @p e. */
  Real terminal(const State& e) const {
    return full_terminal_ ? 0.5 * e.dot(terminal_ * e) : terminal_cost(weights_, e);
  }
  State terminal_gradient(const State& e) const {
    return full_terminal_ ? State(terminal_ * e) : State(weights_.p.cwiseProduct(e));
  }
  MatA terminal_hessian() const { return full_terminal_ ? terminal_ : MatA(weights_.p.asDiagonal()); }
  /** @brief Continuation: eps times eps_factor, not below eps_final; false if already there. */
  bool lower_barrier();
  bool preempted(int k) const { return preempt_due(preempt_, k); }
  /** @brief Where stage @p k's A, B are (a_[*slot], b_[*slot]); see kStoredLinearizations. */
  Status linearization(int k, int* slot) {
    if (k < kStoredLinearizations) {
      *slot = k;
      return Status::Ok;
    }
    *slot = kScratchSlot;
    return vi_->linearize(x_[k], u_[k], w_[k], &a_[kScratchSlot], &b_[kScratchSlot]);
  }

  const ModelVi* vi_;
  PreemptFn preempt_ = nullptr;
  int n_ = 0;
  CostWeights weights_;
  bool output_on_ = false;           ///< a nonzero weight in weights_.y
  bool terminal_output_on_ = false;  ///< a nonzero weight in weights_.y_terminal
  Real tolerance_ = 1e-6;
  ArmijoSettings armijo_;
  InputBounds bounds_;
  BarrierSettings barrier_;
  Real eps_ = 0.0;
  MatA terminal_ = MatA::Zero();
  bool full_terminal_ = false;
  bool feasible_ = false;
  bool have_gains_ = false;
  Real cost_ = 0.0;
  Real dcost_ = 0.0;

  // Current iterate and the step solutions that produced it.
  std::array<State, kMaxHorizon + 1> x_{};
  std::array<Input, kMaxHorizon> u_{};
  std::array<StepSolution, kMaxHorizon> w_{};
  // Line-search trial (swapped in when accepted).
  std::array<State, kMaxHorizon + 1> xt_{};
  std::array<Input, kMaxHorizon> ut_{};
  std::array<StepSolution, kMaxHorizon> wt_{};
  // Reference.
  std::array<State, kMaxHorizon + 1> xref_{};
  std::array<Input, kMaxHorizon> uref_{};
  // Linearization (a slot per stored stage, and the one the others are recomputed into), projection
  // and direction.
  static constexpr int kScratchSlot = kStoredLinearizations < kMaxHorizon ? kStoredLinearizations : 0;
  static constexpr int kLinearizationSlots = kStoredLinearizations < kMaxHorizon ? kStoredLinearizations + 1
                                                                                 : kMaxHorizon;
  std::array<MatA, kLinearizationSlots> a_{};
  std::array<MatB, kLinearizationSlots> b_{};
  std::array<Gain, kMaxHorizon> kp_{};
  std::array<Gain, kMaxHorizon> k_{};
  std::array<Input, kMaxHorizon> c_{};
  std::array<State, kMaxHorizon + 1> q_{};  // l_x, and m_x at N
  std::array<Input, kMaxHorizon> r_{};      // l_u
  std::array<State, kMaxHorizon + 1> z_{};  // adjoint (Newton)
  std::array<State, kMaxHorizon + 1> dx_{};
  std::array<Input, kMaxHorizon> du_{};
};

// The RAM sizing (capacity.hpp) counts this class's arrays per step: they must be what it counts,
// give or take the fixed members (the "+ 1" entries, the scratch slot, the terminal weight,
// settings).
static_assert(sizeof(Optimizer) >= kMaxHorizon * optimizer_stage_bytes() + kStoredLinearizations * kLinearizationBytes &&
                  sizeof(Optimizer) <= kMaxHorizon * optimizer_stage_bytes() +
                                           kStoredLinearizations * kLinearizationBytes + 2 * kLinearizationBytes +
                                           8 * sizeof(State) + 1024,
              "capacity.hpp's bytes per step no longer match the optimizer's arrays");

}  // namespace virhc
