#include "ekf.hpp"

#include <Eigen/Cholesky>
#include <cmath>

namespace virhc {

using MatQQ = Eigen::Matrix<Real, kNq, kNq>;
using MatAQ = Eigen::Matrix<Real, Ekf::kNa, kNq>;

void Ekf::reset(const State& x0) {
  nis_ = NAN;
  xa_.head<kNx>() = x0;
  far_in_a_row_ = 0;
  State var = noise_.proc_std.cwiseAbs2();
  var.head<kNq>() = noise_.meas_std.cwiseAbs2();
  p_.setZero();
  p_.topLeftCorner<kNx, kNx>().diagonal() = var;
  if constexpr (kNlag > 0) {
    xa_.tail<kNlag>() = x0.head<kNq>();
    const Config q_var = var.head<kNq>();
    p_.bottomRightCorner<kNlag, kNlag>().diagonal() = q_var;
    p_.block<kNlag, kNq>(kNx, 0).diagonal() = q_var;
    p_.block<kNq, kNlag>(0, kNx).diagonal() = q_var;
  }
}

void Ekf::predict(const State& x_pred, const MatA& a) {
  const Config q_now = xa_.head<kNq>();
  const MatA p_xx = p_.topLeftCorner<kNx, kNx>();
  const MatA ap = a * p_xx;
  const MatA next = ap * a.transpose();
  // q_prev becomes the configuration predicted from: Cov(x', q_prev') = A P_xx H'.
  p_.topLeftCorner<kNx, kNx>() = 0.5 * (next + next.transpose());
  p_.topLeftCorner<kNx, kNx>().diagonal() += noise_.proc_std.cwiseAbs2();
  xa_.head<kNx>() = x_pred;
  if constexpr (kNlag > 0) {
    p_.bottomRightCorner<kNlag, kNlag>() = p_xx.topLeftCorner<kNq, kNq>();
    p_.topRightCorner<kNx, kNlag>() = ap.leftCols<kNq>();
    p_.bottomLeftCorner<kNlag, kNx>() = ap.leftCols<kNq>().transpose();
    xa_.tail<kNlag>() = q_now;
  }
}

Config Ekf::expected_measurement() const {
  if constexpr (kNlag > 0) return (1.0 - s_) * xa_.head<kNq>() + s_ * xa_.tail<kNlag>();
  return xa_.head<kNq>();
}

bool Ekf::in_workspace(const Config& z) const {
  for (int i = 0; i < kNq; ++i) {
    if (!std::isfinite(z[i]) || !(z[i] >= gates_.lo[i] && z[i] <= gates_.hi[i])) return false;
  }
  return true;
}

bool Ekf::near_prediction(const Config& z) const {
  const Config innovation = z - expected_measurement();
  return innovation.cwiseAbs().maxCoeff() <= gates_.innovation;
}

MeasurementResult Ekf::update(const Config& z, bool valid) {
  nis_ = NAN;
  if (!valid) return MeasurementResult::Missing;
  if (!in_workspace(z)) return MeasurementResult::Rejected;
  if (!near_prediction(z)) {
    if (++far_in_a_row_ < gates_.resync_after) return MeasurementResult::Rejected;
    // The sensor has disagreed consistently: believe it (momenta kept, covariance reset).
    far_in_a_row_ = 0;
    State resynced = x();
    resynced.head<kNq>() = z;
    reset(resynced);
    return MeasurementResult::Resynced;
  }
  far_in_a_row_ = 0;
  // H = [(1 - s) I, 0, s I]: S = H P H' + R, K = P H' S^-1, solved column by column
  // (no heap on the board). With s = 0 the products are those of H = [I 0] exactly.
  MatAQ pht;
  MatQQ s;
  if constexpr (kNlag > 0) {
    pht = (1.0 - s_) * p_.leftCols<kNq>() + s_ * p_.rightCols<kNlag>();
    s = (1.0 - s_) * pht.topRows<kNq>() + s_ * pht.bottomRows<kNlag>();
  } else {
    pht = p_.leftCols<kNq>();
    s = pht.topRows<kNq>();
  }
  s.diagonal() += noise_.meas_std.cwiseAbs2();
  const Eigen::LLT<MatQQ> llt(s);
  if (llt.info() != Eigen::Success) return MeasurementResult::Rejected;
  MatAQ gain;
  for (int i = 0; i < kNa; ++i) {
    const Config row = pht.row(i).transpose();
    gain.row(i) = llt.solve(row).transpose();
  }
  const Config innovation = z - expected_measurement();
  Config whitened = innovation;  // L^-1 e, so that e'S^-1 e = |L^-1 e|^2
  llt.matrixL().solveInPlace(whitened);
  nis_ = whitened.squaredNorm();
  xa_ += gain * innovation;
  const MatAug next = p_ - gain * pht.transpose();
  p_ = 0.5 * (next + next.transpose());
  return MeasurementResult::Fused;
}

}  // namespace virhc
