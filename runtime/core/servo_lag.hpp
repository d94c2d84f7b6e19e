/**
 * @file servo_lag.hpp
 * @brief First-order velocity servos on the kinematic inputs, folded into the VI step.
 *
 * A kinematic input u_i is the configuration commanded for the next tick: the actuator is
 * told the velocity vc = (u_i - q_i) / dt. A velocity servo with time constant tau does not
 * take it at once: v' = (vc - v) / tau, so over one step (a = exp(-dt / tau))
 *
 *     v_next = vc + (v - vc) a                         (the servo's velocity at the tick)
 *     q_next = q + vc dt + (v - vc) tau (1 - a)        (where the actuator really arrives)
 *            = (1 - c) u + c q + c dt v,   c = tau (1 - a) / dt.
 *
 * Both are affine in (x, u): the VI steps with the reached configuration q_next as its
 * kinematic input (u_eff), and the state's kinematic velocity becomes the servo's v_next
 * instead of the VI's mean velocity (u_eff - q) / dt. Nothing in the VI's dynamics reads
 * v (it is carried for the cost and the rate bounds), so the wrapped map is again a state
 * map f(x, u), with exact derivatives by the chain rule through the affine maps: the VI's
 * second derivatives are contracted with the adjoint restricted to the rows it still
 * produces (the velocity rows are affine: no curvature). tau = 0 is the ideal actuator
 * (a = c = 0: u_eff = u, v_next = (u - q) / dt, the VI unchanged).
 */
#pragma once

#include "model_types.hpp"

namespace virhc {

class ServoLag {
 public:
  using KinVec = Eigen::Matrix<Real, kNk, 1>;

  /** @brief Time constants per input (force inputs' entries ignored) at step @p dt. */
  void set(const Input& tau, Real dt);
  /** @brief The time constants last set (zeros: ideal actuators). */
  const Input& tau() const { return tau_; }
  /** @brief Any servo not ideal: the step must be wrapped. */
  bool active() const { return active_; }
  /**
   * @brief Per input g such that g |vc - v| / dt is the acceleration a bound on it limits:
   * dt / tau for a servo, whose acceleration starts at (vc - v) / tau (bounding it keeps the
   * servo in the range where the first-order model is exact, short of its own acceleration
   * limit); 1 for an ideal actuator (the second difference).
   */
  Input accel_gain() const {
    Input g = Input::Ones();
    for (int i = 0; i < kNk; ++i) {
      if (lag_[i] > 0.0) g[i] = dt_ / tau_[i];
    }
    return g;
  }

  /** @brief The kinematic inputs the actuators reach: the VI's input for (x, u). */
  Input reached(const State& x, const Input& u) const;
  /** @brief Replace the VI's kinematic velocities in @p x_next by the servos'. */
  void set_velocities(const State& x, const Input& u, State* x_next) const;
  /** @brief A, B of the wrapped map from the VI's at (x, reached(x, u)). */
  void chain_jacobians(MatA* a, MatB* b) const;
  /** @brief The adjoint the VI's curvature is contracted with: z without its velocity rows. */
  State vi_adjoint(const State& z) const;
  /** @brief Second derivatives of the wrapped map from the VI's (contracted with vi_adjoint). */
  void chain_hessians(MatA* hxx, MatB* hxu, MatUU* huu) const;

 private:
  // Indices in x of kinematic input i's configuration and velocity.
  static constexpr int q_row(int i) { return kNd + i; }
  static constexpr int v_row(int i) { return kNq + kNd + i; }

  bool active_ = false;
  Real dt_ = 1.0;
  KinVec decay_ = KinVec::Zero();  ///< a = exp(-dt / tau)
  KinVec lag_ = KinVec::Zero();    ///< c = tau (1 - a) / dt
  Input tau_ = Input::Zero();
};

}  // namespace virhc
