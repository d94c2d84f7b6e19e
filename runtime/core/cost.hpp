/**
 * @file cost.hpp
 * @brief The tracking cost with diagonal weights (what CONFIGURE carries).
 *
 * Stage: 1/2 |x - x_ref|_Q^2 + 1/2 |u - u_ref|_R^2 + 1/2 |y(x, u) - y_ref|_W^2; terminal:
 * 1/2 |x_N - x_ref,N|_P^2 (or the LQR's cost-to-go) + 1/2 |y_N - y_ref,N|_{W_N}^2. The output
 * terms (output_cost.hpp) are on only when a weight of theirs is nonzero.
 */
#pragma once

#include "model.hpp"

namespace virhc {

/** @brief Diagonals of Q (running state), R (input), P (terminal state), W and W_N (cost output). */
struct CostWeights {
  State q = State::Ones();
  Input r = Input::Ones();
  State p = State::Ones();
  CostOutput y = CostOutput::Zero();           ///< W: the running output cost's (0: none)
  CostOutput y_terminal = CostOutput::Zero();  ///< W_N: the terminal output cost's (0: none)
};

/** @brief 1/2 |x - xref|_Q^2 + 1/2 |u - uref|_R^2. */
inline Real running_cost(const CostWeights& w, const State& dx, const Input& du) {
  return 0.5 * (dx.cwiseProduct(w.q).dot(dx) + du.cwiseProduct(w.r).dot(du));
}

/** @brief 1/2 |x_N - xref_N|_P^2. */
inline Real terminal_cost(const CostWeights& w, const State& dx) { return 0.5 * dx.cwiseProduct(w.p).dot(dx); }

}  // namespace virhc
