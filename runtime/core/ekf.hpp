/**
 * @file ekf.hpp
 * @brief Extended Kalman filter with the VI as process model and its A as Jacobian.
 *
 * Measurement z = q (every configuration, camera-tracked), taken a known latency L
 * (at most one period) before the tick it arrives at. The sample is the configuration
 * at t_k - L, which lies between the last two steps: the filter carries the previous
 * step's configuration q_prev next to the state (an augmented state [x, q_prev]) and
 * fuses z as the linear interpolation
 *
 *     z = (1 - s) q_k + s q_{k-1},   s = L / dt,
 *
 * so the estimate stays that of the tick itself, the time the command acts from (the
 * alternative, filtering at t_k - L and predicting forward, needs a VI step of a
 * fraction of dt: another step size than the model's). s = 0 is the plain filter
 * H = [I 0], bit for bit.
 * The predict step is the same VI step the controller uses to look one tick
 * ahead, so the caller passes its result in instead of solving it twice.
 * Measurements that are not finite, outside the plausible workspace or too far
 * from the prediction are rejected (and counted by the caller), never fused.
 */
#pragma once

#include <cmath>

#include "model.hpp"
#include "protocol_enums.hpp"

namespace virhc {

/** @brief Noise standard deviations (default: the model's tuning, as CONFIGURE's defaults). */
struct EkfNoise {
  Config meas_std = ModelFacts::filter_meas_std();
  State proc_std = ModelFacts::filter_proc_std();
};

/** @brief Plausibility gates for measurements. */
struct EkfGates {
  Config lo = ModelFacts::plausible_min();  ///< the model's plausibility bounds per configuration
  Config hi = ModelFacts::plausible_max();
  Real innovation = proto::kInnovationGate;  ///< largest accepted |z - H x_pred| component [configuration units]
  /// The resync_after-th consecutive measurement too far from the prediction (those before it
  /// are rejected) makes the filter trust the sensor again and restart around it: otherwise a
  /// prediction that drifted away would lock out every measurement that could correct it.
  int resync_after = static_cast<int>(proto::kResyncAfter);
};

/** @brief What the filter did with a measurement: TELEMETRY measurement_status. */
using MeasurementResult = proto::MeasurementStatus;

class Ekf {
 public:
  /** The augmented state [x, q_prev] and its covariance (no q_prev in a build without it). */
  static constexpr int kNlag = kActuatorModelBuilt ? kNq : 0;
  static constexpr int kNa = kNx + kNlag;
  using Augmented = Eigen::Matrix<Real, kNa, 1>;
  using MatAug = Eigen::Matrix<Real, kNa, kNa>;

  void set_noise(const EkfNoise& n) { noise_ = n; }
  void set_gates(const EkfGates& g) { gates_ = g; }
  /** @brief The measurement's age as a fraction of the period, in [0, 1] (clamped). */
  void set_latency_fraction(Real s) { s_ = s > 1.0 ? 1.0 : (s > 0.0 ? s : 0.0); }

  /**
   * @brief Start at @p x0, at rest there (q_prev = q), with covariance diag(meas_std^2) on
   * q (and on q_prev, fully correlated with q) and proc_std^2 on the rest.
   */
  void reset(const State& x0);

  /**
   * @brief Predict with a VI step already solved: x = f(x, u), q_prev = q,
   * P = F P F' + diag(Qproc, 0) with F = [[A, 0], [H, 0]].
   */
  void predict(const State& x_pred, const MatA& a);

  /**
   * @brief Fuse a measurement of q if valid and plausible; else keep the prediction.
   * Resynced: the measurement replaced the configurations and the covariance restarted.
   */
  MeasurementResult update(const Config& z, bool valid);

  State x() const { return xa_.head<kNx>(); }
  /**
   * @brief e'S^-1 e of the last update() that fused (e = z - expected, S = H P H' + R), NaN
   * after any other outcome: chi-square with nq degrees of freedom for a consistent filter.
   */
  Real last_nis() const { return nis_; }
  /** @brief The state's covariance (the top-left block of the augmented one). */
  MatA covariance() const { return p_.topLeftCorner<kNx, kNx>(); }

 private:
  /** @brief What the state predicts the sensor sees: (1 - s) q + s q_prev. */
  Config expected_measurement() const;
  bool in_workspace(const Config& z) const;
  bool near_prediction(const Config& z) const;
  int far_in_a_row_ = 0;

  EkfNoise noise_;
  EkfGates gates_;
  Real s_ = 0.0;
  Real nis_ = NAN;
  Augmented xa_ = Augmented::Zero();
  MatAug p_ = MatAug::Identity();
};

}  // namespace virhc
