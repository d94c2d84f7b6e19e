#include "ekf.hpp"

#include <Eigen/Cholesky>
#include <cmath>

namespace virhc {

using MatQQ = Eigen::Matrix<double, kNq, kNq>;
using MatXQ = Eigen::Matrix<double, kNx, kNq>;

void Ekf::reset(const State& x0) {
  x_ = x0;
  far_in_a_row_ = 0;
  State var = noise_.proc_std.cwiseAbs2();
  var.head<kNq>() = noise_.meas_std.cwiseAbs2();
  p_ = var.asDiagonal();
}

void Ekf::predict(const State& x_pred, const MatA& a) {
  x_ = x_pred;
  const MatA next = a * p_ * a.transpose();
  p_ = 0.5 * (next + next.transpose());
  p_.diagonal() += noise_.proc_std.cwiseAbs2();
}

bool Ekf::in_workspace(const Config& z) const {
  for (int i = 0; i < kNq; ++i) {
    if (!std::isfinite(z[i]) || !(z[i] >= gates_.lo[i] && z[i] <= gates_.hi[i])) return false;
  }
  return true;
}

bool Ekf::near_prediction(const Config& z) const {
  const Config innovation = z - x_.head<kNq>();
  return innovation.cwiseAbs().maxCoeff() <= gates_.innovation;
}

MeasurementResult Ekf::update(const Config& z, bool valid) {
  if (!valid) return MeasurementResult::Missing;
  if (!in_workspace(z)) return MeasurementResult::Rejected;
  if (!near_prediction(z)) {
    if (++far_in_a_row_ < gates_.resync_after) return MeasurementResult::Rejected;
    // The sensor has disagreed consistently: believe it (momenta kept, covariance reset).
    far_in_a_row_ = 0;
    x_.head<kNq>() = z;
    reset(x_);
    return MeasurementResult::Resynced;
  }
  far_in_a_row_ = 0;
  // H = [I 0]: S = P_qq + R, K = P_{:,q} S^-1, solved column by column (no heap on the board).
  MatQQ s = p_.topLeftCorner<kNq, kNq>();
  s.diagonal() += noise_.meas_std.cwiseAbs2();
  const Eigen::LLT<MatQQ> llt(s);
  if (llt.info() != Eigen::Success) return MeasurementResult::Rejected;
  const MatXQ pht = p_.leftCols<kNq>();
  MatXQ gain;
  for (int i = 0; i < kNx; ++i) {
    const Config row = pht.row(i).transpose();
    gain.row(i) = llt.solve(row).transpose();
  }
  x_ += gain * (z - x_.head<kNq>());
  const MatA next = p_ - gain * pht.transpose();
  p_ = 0.5 * (next + next.transpose());
  return MeasurementResult::Fused;
}

}  // namespace virhc
