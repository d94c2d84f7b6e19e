/**
 * @file riccati.hpp
 * @brief Backward Riccati steps shared by the projection, the descent direction and the LQR.
 *
 * Solves with the 2x2 stage Hessian go column by column: a matrix right-hand side
 * makes Eigen link a (dead) heap fallback on the board (docs/board.md).
 */
#pragma once

#include <limits>

#include <Eigen/Cholesky>

#include "model.hpp"
#include "preempt.hpp"

namespace virhc {

/**
 * @brief One step of the LQR recursion: K = (R + B'PB)^-1 B'PA, P <- Q + A'P(A - BK).
 * @param[in,out] p the cost-to-go matrix, from stage k+1 to stage k.
 */
Status lqr_step(const MatA& a, const MatB& b, const MatA& q, const MatUU& r, MatA* p, Gain* k);

/**
 * @brief One step of the LQ recursion with linear terms; du = -K dx - C.
 *
 * Stage cost q.dx + r.du + 1/2 dx'Q dx + dx'S du + 1/2 du'R du. Fails with
 * NotPositiveDefinite when G = R + B'PB is not positive definite (no minimizer).
 * @param[in,out] p, bvec the quadratic and linear cost-to-go, stage k+1 to k.
 */
Status lq_step(const MatA& a, const MatB& b, const State& qlin, const Input& rlin, const MatA& qq, const MatB& s,
               const MatUU& rr, MatA* p, State* bvec, Gain* k, Input* c);

/**
 * @brief lqr_step and lq_step for A, B from ModelVi::linearize, using the structure the model
 * declares: the same results up to the order of the sums.
 *
 * KINEMATIC_ROWS_SEPARATE (VIRHC_FACT, codegen/emit.py): rows q_kin,i and v_i of A and B are
 * nonzero only in A's columns q_kin,i, v_i and B's column i. With @p vfree as well (A's
 * velocity columns zero: VELOCITY_COLUMNS_ZERO and no servo, ModelVi::linearization_velocity_free)
 * the step is reduced: x_{k+1} = T xi with xi = (x without its kinematic velocities v, u), so the
 * cost-to-go enters only through the stage's Hessian in xi, M = T'PT, formed once over T's
 * structural nonzeros; then G = R + M_uu, H = S' + M_ua, K = G^{-1} H and P <- Q + M_xx - H'K
 * on the reduced state, while P's v rows come from the stage terms alone (Q_v - S_v K, K's v
 * columns G^{-1} S_v'; the weights in the LQR). With A's v columns filled (a servo) the step forms
 * PB, PA, B'PB, B'PA and A'PA skipping the kinematic rows' zeros. Either way the symmetric
 * cost-to-go comes from its lower triangle and G is factored by a fixed-size Cholesky. Without
 * the declared structure they are lqr_step and lq_step. lqr_step_model takes diagonal weights.
 * @p need_p false (the recursion's last stage, whose cost-to-go nobody reads): only the gain
 * (and c) is formed, P and b may be left as they were.
 *
 * The reduced step's loops have compile-time trip counts: CMake VIRHC_RICCATI_UNROLL (ON by
 * default) makes them straight-line code, OFF (the small boards' builds) keeps the loops around
 * the inner products, with the same arithmetic in the same order (the same bits).
 */
Status lqr_step_model(const MatA& a, const MatB& b, const State& q_diag, const Input& r_diag, MatA* p, Gain* k,
                      bool vfree, bool need_p = true);
Status lq_step_model(const MatA& a, const MatB& b, const State& qlin, const Input& rlin, const MatA& qq,
                     const MatB& s, const MatUU& rr, MatA* p, State* bvec, Gain* k, Input* c, bool vfree,
                     bool need_p = true);

/**
 * @brief A' y, B' y and A dx + B du for A, B from ModelVi::linearize (the same structure;
 * @p vfree as for lqr_step_model: A's v columns skipped when zero).
 */
State model_at_times(const MatA& a, const State& y, bool vfree);
Input model_bt_times(const MatB& b, const State& y);
State model_apply(const MatA& a, const MatB& b, const State& dx, const Input& du, bool vfree);

/** @brief dare_gain's default tolerance: 1e-12 in double, 100 ulp in float (rounding stops P there). */
constexpr Real kDareTolerance = 100 * std::numeric_limits<Real>::epsilon() > 1e-12
                                    ? static_cast<Real>(100 * std::numeric_limits<Real>::epsilon())
                                    : static_cast<Real>(1e-12);

/**
 * @brief Infinite-horizon discrete LQR gain by iterating lqr_step to a fixed point.
 * @param max_iterations cap; NotConverged if the relative change of P stays above @p tol.
 */
Status dare_gain(const MatA& a, const MatB& b, const MatA& q, const MatUU& r, Gain* k, MatA* p,
                 int max_iterations = 20000, Real tol = kDareTolerance, PreemptFn preempt = nullptr);

}  // namespace virhc
