#include "crane_model.hpp"

#include <cmath>

namespace virhc {

namespace {
// CasADi's calling convention: arrays of input and output pointers; the SX code
// needs no integer or real work arrays (checked by the *_SZ_W macros below).
static_assert(crane_vi_newton_SZ_W == 0 && crane_vi_linearize_SZ_W == 0 && crane_vi_hessian_z_SZ_W == 0,
              "generated code unexpectedly needs a work array");

// One sum instead of a test per entry: NaN and inf propagate through it (a finite sum
// of finite entries can only overflow for values near 1e308, which are no solution either).
bool all_finite(const double* v, int n) {
  double sum = 0.0;
  for (int i = 0; i < n; ++i) sum += v[i];
  return std::isfinite(sum);
}
}  // namespace

Status CraneVi::step(const State& x, const Input& u, State* x_next, StepSolution* w, int* iterations) const {
  const double* arg[4] = {x.data(), u.data(), prm_.data(), nullptr};
  double* res[2] = {w->data(), nullptr};
  if (crane_vi_guess(arg, res, nullptr, nullptr, 0) != 0) return Status::GeneratedCallFailed;
  StepSolution w_next;
  double residual = 0.0;
  arg[2] = w->data();
  arg[3] = prm_.data();
  res[0] = w_next.data();
  res[1] = &residual;
  for (int it = 1; it <= CRANE_NEWTON_MAX_ITER; ++it) {
    if (iterations) *iterations = it;
    if (crane_vi_newton(arg, res, nullptr, nullptr, 0) != 0) return Status::GeneratedCallFailed;
    // The 2-norm residual propagates NaN, so a NaN can never pass the tolerance test.
    if (!std::isfinite(residual) || !all_finite(w_next.data(), kNw)) return Status::ViNonFinite;
    if (residual <= CRANE_NEWTON_TOL) {
      const double* sarg[4] = {x.data(), u.data(), w->data(), prm_.data()};
      double* sres[1] = {x_next->data()};
      if (crane_vi_state(sarg, sres, nullptr, nullptr, 0) != 0) return Status::GeneratedCallFailed;
      return all_finite(x_next->data(), kNx) ? Status::Ok : Status::ViNonFinite;
    }
    *w = w_next;
  }
  return Status::ViNotConverged;
}

Status CraneVi::linearize(const State& x, const Input& u, const StepSolution& w, MatA* a, MatB* b) const {
  const double* arg[4] = {x.data(), u.data(), w.data(), prm_.data()};
  double* res[2] = {a->data(), b->data()};  // Eigen and CasADi dense outputs are both column-major
  if (crane_vi_linearize(arg, res, nullptr, nullptr, 0) != 0) return Status::GeneratedCallFailed;
  return all_finite(a->data(), kNx * kNx) && all_finite(b->data(), kNx * kNu) ? Status::Ok : Status::ViNonFinite;
}

Status CraneVi::hessian_z(const State& x, const Input& u, const StepSolution& w, const State& z, MatA* hxx,
                          MatB* hxu, MatUU* huu) const {
  const double* arg[5] = {x.data(), u.data(), w.data(), z.data(), prm_.data()};
  double* res[3] = {hxx->data(), hxu->data(), huu->data()};
  if (crane_vi_hessian_z(arg, res, nullptr, nullptr, 0) != 0) return Status::GeneratedCallFailed;
  return all_finite(hxx->data(), kNx * kNx) ? Status::Ok : Status::ViNonFinite;
}

Status CraneVi::state_through(const Config& q_prev, const Config& q, State* x) const {
  // The state function's outputs p2 = D2 Ld(q1, q2), v2 = (u - rho1)/dt depend only on
  // q1 = q_prev and q2 = (w_dyn, u) = q: momenta and multipliers of the inputs do not enter.
  State x1 = State::Zero();
  x1.head<kNq>() = q_prev;
  StepSolution w = StepSolution::Zero();
  w.head<kNd>() = q.head<kNd>();
  const Input u = q.tail<kNu>();
  const double* arg[4] = {x1.data(), u.data(), w.data(), prm_.data()};
  double* res[1] = {x->data()};
  if (crane_vi_state(arg, res, nullptr, nullptr, 0) != 0) return Status::GeneratedCallFailed;
  return all_finite(x->data(), kNx) ? Status::Ok : Status::ViNonFinite;
}

Status CraneVi::rest_state(const Config& q, State* x) const {
  const double* arg[2] = {q.data(), prm_.data()};
  double* res[1] = {x->data()};
  if (crane_vi_rest_state(arg, res, nullptr, nullptr, 0) != 0) return Status::GeneratedCallFailed;
  return all_finite(x->data(), kNx) ? Status::Ok : Status::ViNonFinite;
}

}  // namespace virhc
