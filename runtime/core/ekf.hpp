/**
 * @file ekf.hpp
 * @brief Extended Kalman filter with the VI as process model and its A as Jacobian.
 *
 * Measurement z = q (all four configurations, camera-tracked): H = [I 0].
 * The predict step is the same VI step the controller uses to look one tick
 * ahead, so the caller passes its result in instead of solving it twice.
 * Measurements that are not finite, outside the plausible workspace or too far
 * from the prediction are rejected (and counted by the caller), never fused.
 */
#pragma once

#include "model.hpp"
#include "protocol_enums.hpp"

namespace virhc {

/** @brief Noise standard deviations. */
struct EkfNoise {
  Config meas_std = Config::Constant(2e-3);
  State proc_std = State::Constant(1e-3);
};

/** @brief Plausibility gates for measurements. */
struct EkfGates {
  Config lo = ModelFacts::plausible_min();  ///< the model's plausibility bounds per configuration
  Config hi = ModelFacts::plausible_max();
  double innovation = 0.25; ///< largest accepted |z - H x_pred| component [configuration units]
  /// After this many consecutive measurements rejected only for their distance from the
  /// prediction, the filter trusts the sensor again and restarts around it: otherwise a
  /// prediction that drifted away would lock out every measurement that could correct it.
  int resync_after = 3;
};

/** @brief What the filter did with a measurement: TELEMETRY measurement_status. */
using MeasurementResult = proto::MeasurementStatus;

class Ekf {
 public:
  void set_noise(const EkfNoise& n) { noise_ = n; }
  void set_gates(const EkfGates& g) { gates_ = g; }

  /** @brief Start at @p x0 with covariance diag(meas_std^2) on q and proc_std^2 on the rest. */
  void reset(const State& x0);

  /** @brief Predict with a VI step already solved: x = f(x, u), P = A P A' + Qproc. */
  void predict(const State& x_pred, const MatA& a);

  /**
   * @brief Fuse a measurement of q if valid and plausible; else keep the prediction.
   * Resynced: the measurement replaced the configurations and the covariance restarted.
   */
  MeasurementResult update(const Config& z, bool valid);

  const State& x() const { return x_; }
  const MatA& covariance() const { return p_; }

 private:
  bool in_workspace(const Config& z) const;
  bool near_prediction(const Config& z) const;
  int far_in_a_row_ = 0;

  EkfNoise noise_;
  EkfGates gates_;
  State x_ = State::Zero();
  MatA p_ = MatA::Identity();
};

}  // namespace virhc
