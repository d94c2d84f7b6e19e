/**
 * @file cost.hpp
 * @brief The tracking cost with diagonal weights (what CONFIGURE carries).
 */
#pragma once

#include "model.hpp"

namespace virhc {

/** @brief Diagonals of Q (running state), R (input) and P (terminal state). */
struct CostWeights {
  State q = State::Ones();
  Input r = Input::Ones();
  State p = State::Ones();
};

/** @brief 1/2 |x - xref|_Q^2 + 1/2 |u - uref|_R^2. */
inline Real running_cost(const CostWeights& w, const State& dx, const Input& du) {
  return 0.5 * (dx.cwiseProduct(w.q).dot(dx) + du.cwiseProduct(w.r).dot(du));
}

/** @brief 1/2 |x_N - xref_N|_P^2. */
inline Real terminal_cost(const CostWeights& w, const State& dx) { return 0.5 * dx.cwiseProduct(w.p).dot(dx); }

}  // namespace virhc
