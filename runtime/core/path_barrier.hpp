/**
 * @file path_barrier.hpp
 * @brief The model's path constraints c(x, u) <= 0 as relaxed log barriers in the running cost.
 *
 * The same barrier as the input bounds' (input_barrier.hpp: eps * beta_delta(z - margin), the
 * same eps, continuation and margin) on each constraint's normalized slack z_i = -c_i / scale_i
 * (the model's PATH_CONSTRAINT_SCALES). Unlike a box bound, c may be nonlinear in (x, u), so its
 * exact Hessian has two parts: eps beta''(z) g g' with g = dz/d(x, u) = -[Cx Cu]_i / scale_i, and
 * the constraints' own curvature contracted with eps beta'(z) dz/dc, which the generated
 * path_hessian_w evaluates in one call. The first part is positive semidefinite; the second
 * need not be (it is zero for an affine c such as the cart-pole's rail).
 *
 * Only a model with path constraints compiles any of this (kNpc > 0; VIRHC_NPC from the dims
 * header): the optimizer's calls sit behind `if constexpr (kNpc > 0)`.
 */
#pragma once

#include "input_barrier.hpp"
#include "model.hpp"

namespace virhc {

/**
 * @brief eps * sum over the path constraints of beta_delta(z_i - margin) at (x, u); adds its
 * exact gradient and Hessian into @p out. Not finite when a generated call fails (a trial
 * with such a cost is rejected by the line search).
 */
Real stage_path_barrier(const ModelVi& vi, const BarrierSettings& s, Real eps, const State& x, const Input& u,
                        const BarrierDerivatives& out = {});

/** @brief The largest c_i / scale_i at (x, u) (<= 0: every path constraint holds). */
Real path_violation(const ModelVi& vi, const State& x, const Input& u);

}  // namespace virhc
