#include "servo_lag.hpp"

#include <cmath>

namespace virhc {

namespace {
// exp(-x) for x >= 0 to about 1e-13 relative: halve x below 1/16, sum its Taylor series,
// square back. The C library's exp would add 2.6 KB of tables to the board, more than the
// small build has left (the same reason as barrier_log in input_barrier.hpp).
Real exp_minus(Real x) {
  if (!(x < 40.0)) return 0.0;  // e^-40 = 4e-18: no servo lag a float or double could tell from none
  int halvings = 0;
  while (x > 0.0625) {
    x *= 0.5;
    ++halvings;
  }
  Real term = 1.0, sum = 1.0;
  for (int n = 1; n <= 10; ++n) {
    term *= -x / n;
    sum += term;
  }
  while (halvings-- > 0) sum *= sum;
  return sum;
}
}  // namespace

void ServoLag::set(const Input& tau, Real dt) {
  tau_ = tau;
  dt_ = dt;
  active_ = false;
  for (int i = 0; i < kNk; ++i) {
    const Real t = tau[i];
    if (t > 0.0 && std::isfinite(t) && dt > 0.0) {
      decay_[i] = exp_minus(dt / t);
      // 1 - a loses digits for dt << tau; tau is at most 1 s and dt at least 5 ms here,
      // so it keeps 13.
      lag_[i] = t * (1.0 - decay_[i]) / dt;
      active_ = true;
    } else {
      decay_[i] = 0.0;
      lag_[i] = 0.0;
    }
  }
}

Input ServoLag::reached(const State& x, const Input& u) const {
  Input ue = u;
  for (int i = 0; i < kNk; ++i) {
    const Real c = lag_[i];
    ue[i] = (1.0 - c) * u[i] + c * (x[q_row(i)] + dt_ * x[v_row(i)]);
  }
  return ue;
}

void ServoLag::set_velocities(const State& x, const Input& u, State* x_next) const {
  for (int i = 0; i < kNk; ++i) {
    const Real a = decay_[i];
    const Real commanded = (u[i] - x[q_row(i)]) / dt_;
    (*x_next)[v_row(i)] = (1.0 - a) * commanded + a * x[v_row(i)];
  }
}

void ServoLag::chain_jacobians(MatA* a, MatB* b) const {
  for (int i = 0; i < kNk; ++i) {
    // d u_eff_i = (1 - c) du_i + c dq_i + c dt dv_i
    const Real c = lag_[i];
    a->col(q_row(i)) += c * b->col(i);
    a->col(v_row(i)) += c * dt_ * b->col(i);
    b->col(i) *= 1.0 - c;
  }
  for (int i = 0; i < kNk; ++i) {
    // The velocity rows are the servo's, not the VI's.
    const Real d = decay_[i];
    a->row(v_row(i)).setZero();
    b->row(v_row(i)).setZero();
    (*a)(v_row(i), q_row(i)) = -(1.0 - d) / dt_;
    (*a)(v_row(i), v_row(i)) = d;
    (*b)(v_row(i), i) = (1.0 - d) / dt_;
  }
}

State ServoLag::vi_adjoint(const State& z) const {
  State zv = z;
  for (int i = 0; i < kNk; ++i) zv[v_row(i)] = 0.0;
  return zv;
}

void ServoLag::chain_hessians(MatA* hxx, MatB* hxu, MatUU* huu) const {
  // H = M' H_vi M with M the affine map (x, u) -> (x, u_eff), on the joint (x, u) Hessian:
  // the Jacobians' column operations give H_vi M; on its transpose (M' H_vi, H_vi being
  // symmetric) they give (M' H_vi M)', the same symmetric matrix.
  constexpr int n = kNx + kNu;
  Eigen::Matrix<Real, n, n> h;
  h.topLeftCorner<kNx, kNx>() = *hxx;
  h.topRightCorner<kNx, kNu>() = *hxu;
  h.bottomLeftCorner<kNu, kNx>() = hxu->transpose();
  h.bottomRightCorner<kNu, kNu>() = *huu;
  for (int pass = 0; pass < 2; ++pass) {
    for (int i = 0; i < kNk; ++i) {
      const Real c = lag_[i];
      const int e = kNx + i;
      h.col(q_row(i)) += c * h.col(e);
      h.col(v_row(i)) += c * dt_ * h.col(e);
      h.col(e) *= 1.0 - c;
    }
    h.transposeInPlace();
  }
  *hxx = h.topLeftCorner<kNx, kNx>();
  *hxu = h.topRightCorner<kNx, kNu>();
  *huu = h.bottomRightCorner<kNu, kNu>();
}

}  // namespace virhc
