/**
 * @file output_cost.hpp
 * @brief The output cost 1/2 |y(x, u) - y_ref|_W^2 of one stage, with its gradient and Hessian.
 *
 * y is the model's cost output (virhc/codegen/cost_output.py; default the tracked output) and
 * W diagonal (CONFIGURE y_weight, y_weight_terminal). The reference y_ref is the cost output
 * along the reference trajectory, y(x_ref, u_ref): for the tracked output that is the output
 * reference the reference map reached, for any other entry what the reference implies. With
 * e = y - y_ref the gradient is [Yx Yu]' W e; the Hessian is the Gauss-Newton part
 * [Yx Yu]' W [Yx Yu] (positive semidefinite) and, with @c exact, the output's own curvature
 * contracted with the weighted residual, sum_i (W e)_i Hess y_i, which the generated
 * cost_hessian_w evaluates in one call (as hessian_z contracts the step's with the adjoint).
 */
#pragma once

#include "model.hpp"

namespace virhc {

/** @brief Where the output cost adds its derivatives (null: not wanted). */
struct OutputCostDerivatives {
  State* gx = nullptr;
  Input* gu = nullptr;
  MatA* hxx = nullptr;
  MatB* hxu = nullptr;
  MatUU* huu = nullptr;
  bool exact = false;  ///< the Hessian with the output's curvature, not Gauss-Newton alone
};

/** @brief Whether any weight is nonzero: with none, the cost has no output term at all. */
inline bool output_cost_on(const CostOutput& w) { return (w.array() != Real(0)).any(); }

/**
 * @brief 1/2 |y(x, u) - y(xref, uref)|_W^2 with W = diag(@p w); adds its gradient and Hessian
 * into @p out. Not finite when a generated call fails (a trial with such a cost is rejected).
 */
Real output_cost(const ModelVi& vi, const CostOutput& w, const State& x, const Input& u, const State& xref,
                 const Input& uref, const OutputCostDerivatives& out = {});

}  // namespace virhc
