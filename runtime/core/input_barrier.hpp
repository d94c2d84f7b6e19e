/**
 * @file input_barrier.hpp
 * @brief Box bounds on the inputs as relaxed log barriers in the running cost.
 *
 * Hauser and Saccon's barrier method for the projection operator Newton method: each
 * bound c(x, u) <= 0 adds eps * beta_delta(z) to the running cost, with z >= 0 the bound's
 * normalized slack. beta_delta is -log z above delta and the quadratic that continues it
 * with the same value, slope and curvature below, so the cost is C2 and finite for any
 * trajectory: an infeasible warm start is penalized, not an error.
 *
 * Every bound is affine in (x_k, u_k), because the VI's state already carries what the
 * rates need: the kinematic configuration q_k (the previous input) and its velocity v_k =
 * (q_k - q_{k-1}) / dt. Per kinematic input i, with the slack normalized by the bound's scale:
 *   position      min_i <= u_i <= max_i                 scale (max_i - min_i) / 2
 *   speed         |(u_i - q_i) / dt| <= speed_i          scale speed_i
 *   acceleration  g_i |(u_i - q_i) / dt - v_i| / dt <= accel_i   scale accel_i (optional)
 * and per force input j (a force or torque held over the step) its range alone:
 *   position      min_j <= u_j <= max_j                 scale (max_j - min_j) / 2
 * A force's rate bound |u_j,k - u_j,k-1| / dt <= speed_j is not affine in (x_k, u_k): the
 * previous force is not in the state (the VI's state has configurations, momenta and kinematic
 * velocities only), so it is not a barrier; the firmware's clamp is the only rate limit there.
 * In the kinematic inputs' acceleration bound, g_i is 1 for an ideal actuator (the second
 * difference) and dt / tau for a velocity servo (servo_lag.hpp, v_i then the servo's
 * velocity): the servo's acceleration starts at (vc - v) / tau, so the bound keeps it in the
 * range where the first-order model is exact.
 * So a barrier's Hessian eps beta'' g g' has a u_i/u_i entry (R), q_i and v_i entries
 * (Q) and q_i/u_i, v_i/u_i couplings (the LQ's S): the Riccati recursion carries all of
 * them as it is; no augmented state is needed.
 *
 * Compile-time defaults (no CONFIGURE field): VIRHC_INPUT_BARRIERS (0: off) and
 * VIRHC_BARRIER_ACCEL_MAX (0: no acceleration bound; else the same for every kinematic input).
 */
#pragma once

#include <cmath>

#include "model.hpp"

#ifndef VIRHC_INPUT_BARRIERS
#define VIRHC_INPUT_BARRIERS 0
#endif
#ifndef VIRHC_BARRIER_ACCEL_MAX
#define VIRHC_BARRIER_ACCEL_MAX 0.0
#endif

namespace virhc {

/**
 * @brief Bounds of the inputs; a bound <= 0 or not finite is absent. A force input has only
 * min and max (its speed, accel entries are not used: see the file comment).
 */
struct InputBounds {
  Input min = Input::Constant(-INFINITY);  ///< position (a force input: force) [input units]
  Input max = Input::Constant(INFINITY);
  Input speed = Input::Zero();  ///< |(u_k - q_k) / dt| of a kinematic input [input units/s]
  Input accel = Input::Constant(VIRHC_BARRIER_ACCEL_MAX);  ///< |second difference| / dt^2 [input units/s^2]
  Input accel_gain = Input::Ones();  ///< g of the acceleration bound (1, or dt / tau for a servo)
};

/**
 * @brief The barrier's weight and its continuation.
 *
 * A solve starts at eps_start (a cold start or a new rollout; a shifted warm start keeps the
 * previous window's eps), and each time |dcost| < tolerance with eps above eps_final, eps is
 * multiplied by eps_factor (not below eps_final) instead of stopping. delta = delta_per_eps * eps:
 * the barrier's slope at delta is then 1 / delta_per_eps whatever eps, and the quadratic
 * extension's curvature eps / delta^2 grows as eps falls, towards an exact penalty.
 * margin tightens every bound by that share of its scale, so that the small violation the
 * relaxed barrier allows under a strong pull stays inside the firmware's clamp.
 */
struct BarrierSettings {
  bool enabled = VIRHC_INPUT_BARRIERS != 0;
  Real eps_start = 1e-2;
  Real eps_final = 1e-4;
  Real eps_factor = 0.1;
  Real delta_per_eps = 1.0;
  Real margin = 0.02;
  /** The model's path constraints (path_barrier.hpp) too, when enabled (none: no effect). */
  bool path_constraints = true;
};

/** @brief beta_delta(z) and its first two derivatives. */
struct BarrierTerm {
  Real f, d1, d2;
};

/**
 * @brief Natural logarithm of a finite z > 0 to about 1 ulp: z = m 2^e with m in
 * [sqrt(1/2), sqrt(2)), log m = 2 atanh(s), s = (m - 1) / (m + 1), |s| <= 0.172, by its series
 * to s^23 (s^24 < 1e-18). The C library's log brings 2.7 KB of tables to the board, which the
 * small build's 64 KiB of code does not have room for.
 */
inline Real barrier_log(Real z) {
  int e = 0;
  Real m = std::frexp(z, &e);  // m in [1/2, 1)
  if (m < 0.70710678118654752) {
    m *= 2.0;
    --e;
  }
  const Real s = (m - 1.0) / (m + 1.0), s2 = s * s;
  Real series = 1.0 / 23.0;
  for (int k = 21; k >= 1; k -= 2) series = 1.0 / k + s2 * series;
  return e * 0.69314718055994530942 + 2.0 * s * series;
}

/** @brief The derivatives alone (f = 0): no logarithm, the dearest part on a board. */
inline BarrierTerm relaxed_log_slope(Real z, Real delta) {
  if (z > delta) return {0.0, -1.0 / z, 1.0 / (z * z)};
  return {0.0, ((z - 2.0 * delta) / delta) / delta, 1.0 / (delta * delta)};
}

inline BarrierTerm relaxed_log(Real z, Real delta) {
  BarrierTerm t = relaxed_log_slope(z, delta);
  // Below delta: 1/2 (((z - 2 delta) / delta)^2 - 1) - log delta, equal to -log z in value,
  // slope and curvature at z = delta.
  const Real u = (z - 2.0 * delta) / delta;
  t.f = z > delta ? -barrier_log(z) : 0.5 * (u * u - 1.0) - barrier_log(delta);
  return t;
}

/** @brief Where the pieces of the bounds sit in the state. */
constexpr int kKinematicConfigIndex = kNd;   // q_k of kinematic input 0
constexpr int kKinematicVelocityIndex = kNq + kNd;  // v_k of kinematic input 0
static_assert(kKinematicVelocityIndex + kNk == kNx, "state = [q, dynamic momenta, kinematic velocities]");

/** @brief Where a stage's barrier derivatives go (each null pointer: not wanted); they are added in. */
struct BarrierDerivatives {
  State* gx = nullptr;
  Input* gu = nullptr;
  MatA* hxx = nullptr;
  MatB* hxu = nullptr;
  MatUU* huu = nullptr;
  bool value = true;  ///< false: the returned value is 0 (derivatives only, no logarithms)
};

/**
 * @brief eps * sum of beta_delta over one stage's bounds at (x, u); adds its exact gradient
 * and Hessian (every bound is affine, so the Hessian is eps beta'' g g') into @p out.
 *
 * Defined once in optimizer.cpp (its only user in the core): inlined at each call it cost
 * about 4 KB of board code, too much for the small build's 64 KiB.
 */
Real stage_barrier(const InputBounds& b, const BarrierSettings& s, Real eps, Real dt, const State& x,
                     const Input& u, const BarrierDerivatives& out = {});

}  // namespace virhc
