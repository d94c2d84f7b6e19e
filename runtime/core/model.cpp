#include "model.hpp"

#include <cmath>
#include <limits>

namespace virhc {

namespace {
// The generated tolerances are for double; a float build stops at 100 ulp instead (a
// residual below that is rounding, which Newton's method cannot lower).
constexpr Real at_least_rounding(double tol) {
  const double floor = 100.0 * std::numeric_limits<Real>::epsilon();
  return static_cast<Real>(tol > floor ? tol : floor);
}
constexpr Real kNewtonTol = at_least_rounding(VIRHC_FACT(NEWTON_TOL));
constexpr Real kReferenceTol = at_least_rounding(VIRHC_FACT(REFERENCE_TOL));

// CasADi's calling convention: arrays of input and output pointers; the SX code
// needs no integer or real work arrays (checked by the *_SZ_W macros below).
static_assert(VIRHC_FN(newton_SZ_W) == 0 && VIRHC_FN(linearize_SZ_W) == 0 && VIRHC_FN(hessian_z_SZ_W) == 0 &&
                  VIRHC_FN(reference_newton_SZ_W) == 0 && VIRHC_FN(builtin_reference_SZ_W) == 0,
              "generated code unexpectedly needs a work array");
static_assert(VIRHC_FN(cost_output_SZ_W) == 0 && VIRHC_FN(cost_jacobian_SZ_W) == 0 &&
                  VIRHC_FN(cost_hessian_w_SZ_W) == 0,
              "generated cost-output code unexpectedly needs a work array");
#if VIRHC_NPC > 0
static_assert(VIRHC_FN(path_constraint_SZ_W) == 0 && VIRHC_FN(path_jacobian_SZ_W) == 0 &&
                  VIRHC_FN(path_hessian_w_SZ_W) == 0,
              "generated path-constraint code unexpectedly needs a work array");
#endif


// One sum instead of a test per entry: NaN and inf propagate through it (a finite sum
// of finite entries can only overflow for values near 1e308, which are no solution either).
// Unrolled (the same sum, in the same order): one multiple load per eight entries instead of
// a load, a compare and a branch per entry (the linearization's 80 entries cost more than
// the generated linearize itself on the board otherwise).
bool all_finite(const Real* v, int n) {
  Real sum = 0.0;
#pragma GCC unroll 8
  for (int i = 0; i < n; ++i) sum += v[i];
  return std::isfinite(sum);
}
}  // namespace

Status ModelVi::step(const State& x, const Input& u_cmd, State* x_next, StepSolution* w, int* iterations) const {
  const Input u = vi_input(x, u_cmd);
  const Real* arg[4] = {x.data(), u.data(), prm_.data(), nullptr};
  Real* res[2] = {w->data(), nullptr};
  if (VIRHC_FN(guess)(arg, res, nullptr, nullptr, 0) != 0) return Status::GeneratedCallFailed;
  StepSolution w_next;
  Real residual = 0.0;
  arg[2] = w->data();
  arg[3] = prm_.data();
  res[0] = w_next.data();
  res[1] = &residual;
  for (int it = 1; it <= VIRHC_FACT(NEWTON_MAX_ITER); ++it) {
    if (iterations) *iterations = it;
    if (VIRHC_FN(newton)(arg, res, nullptr, nullptr, 0) != 0) return Status::GeneratedCallFailed;
    // The 2-norm residual propagates NaN, so a NaN can never pass the tolerance test.
    if (!std::isfinite(residual) || !all_finite(w_next.data(), kNw)) return Status::ViNonFinite;
    if (residual <= kNewtonTol) {
      const Real* sarg[4] = {x.data(), u.data(), w->data(), prm_.data()};
      Real* sres[1] = {x_next->data()};
      if (VIRHC_FN(state)(sarg, sres, nullptr, nullptr, 0) != 0) return Status::GeneratedCallFailed;
      if (servo_active()) servo_.set_velocities(x, u_cmd, x_next);
      return all_finite(x_next->data(), kNx) ? Status::Ok : Status::ViNonFinite;
    }
    *w = w_next;
  }
  return Status::ViNotConverged;
}

Status ModelVi::linearize(const State& x, const Input& u_cmd, const StepSolution& w, MatA* a, MatB* b) const {
  const Input u = vi_input(x, u_cmd);
  const Real* arg[4] = {x.data(), u.data(), w.data(), prm_.data()};
  Real* res[2] = {a->data(), b->data()};  // Eigen and CasADi dense outputs are both column-major
  if (VIRHC_FN(linearize)(arg, res, nullptr, nullptr, 0) != 0) return Status::GeneratedCallFailed;
  if (servo_active()) servo_.chain_jacobians(a, b);
  return all_finite(a->data(), kNx * kNx) && all_finite(b->data(), kNx * kNu) ? Status::Ok : Status::ViNonFinite;
}

Status ModelVi::hessian_z(const State& x, const Input& u_cmd, const StepSolution& w, const State& z_next,
                          MatA* hxx, MatB* hxu, MatUU* huu) const {
  const Input u = vi_input(x, u_cmd);
  const State z = servo_active() ? servo_.vi_adjoint(z_next) : z_next;
  const Real* arg[5] = {x.data(), u.data(), w.data(), z.data(), prm_.data()};
  Real* res[3] = {hxx->data(), hxu->data(), huu->data()};
  if (VIRHC_FN(hessian_z)(arg, res, nullptr, nullptr, 0) != 0) return Status::GeneratedCallFailed;
  if (servo_active()) servo_.chain_hessians(hxx, hxu, huu);
  return all_finite(hxx->data(), kNx * kNx) ? Status::Ok : Status::ViNonFinite;
}

#if VIRHC_NPC > 0
Status ModelVi::path_constraint(const State& x, const Input& u, PathValues* c) const {
  const Real* arg[3] = {x.data(), u.data(), prm_.data()};
  Real* res[1] = {c->data()};
  if (VIRHC_FN(path_constraint)(arg, res, nullptr, nullptr, 0) != 0) return Status::GeneratedCallFailed;
  return all_finite(c->data(), kNpc) ? Status::Ok : Status::ViNonFinite;
}

Status ModelVi::path_jacobian(const State& x, const Input& u, PathJx* cx, PathJu* cu) const {
  const Real* arg[3] = {x.data(), u.data(), prm_.data()};
  Real* res[2] = {cx->data(), cu->data()};  // column-major both (kNpcStorage == kNpc rows)
  if (VIRHC_FN(path_jacobian)(arg, res, nullptr, nullptr, 0) != 0) return Status::GeneratedCallFailed;
  return all_finite(cx->data(), kNpc * kNx) && all_finite(cu->data(), kNpc * kNu) ? Status::Ok
                                                                                  : Status::ViNonFinite;
}

Status ModelVi::path_hessian_w(const State& x, const Input& u, const PathValues& wc, MatA* hxx, MatB* hxu,
                               MatUU* huu) const {
  const Real* arg[4] = {x.data(), u.data(), wc.data(), prm_.data()};
  Real* res[3] = {hxx->data(), hxu->data(), huu->data()};
  if (VIRHC_FN(path_hessian_w)(arg, res, nullptr, nullptr, 0) != 0) return Status::GeneratedCallFailed;
  const bool finite = all_finite(hxx->data(), kNx * kNx) && all_finite(hxu->data(), kNx * kNu) &&
                      all_finite(huu->data(), kNu * kNu);
  return finite ? Status::Ok : Status::ViNonFinite;
}
#else
// No path constraints: no generated functions to call (and none linked in).
Status ModelVi::path_constraint(const State&, const Input&, PathValues*) const { return Status::BadArgument; }
Status ModelVi::path_jacobian(const State&, const Input&, PathJx*, PathJu*) const { return Status::BadArgument; }
Status ModelVi::path_hessian_w(const State&, const Input&, const PathValues&, MatA*, MatB*, MatUU*) const {
  return Status::BadArgument;
}
#endif

Status ModelVi::cost_output(const State& x, const Input& u, CostOutput* y) const {
  const Real* arg[3] = {x.data(), u.data(), prm_.data()};
  Real* res[1] = {y->data()};
  if (VIRHC_FN(cost_output)(arg, res, nullptr, nullptr, 0) != 0) return Status::GeneratedCallFailed;
  return all_finite(y->data(), kNyc) ? Status::Ok : Status::ViNonFinite;
}

Status ModelVi::cost_jacobian(const State& x, const Input& u, CostJx* yx, CostJu* yu) const {
  const Real* arg[3] = {x.data(), u.data(), prm_.data()};
  Real* res[2] = {yx->data(), yu->data()};  // column-major both
  if (VIRHC_FN(cost_jacobian)(arg, res, nullptr, nullptr, 0) != 0) return Status::GeneratedCallFailed;
  return all_finite(yx->data(), kNyc * kNx) && all_finite(yu->data(), kNyc * kNu) ? Status::Ok
                                                                                 : Status::ViNonFinite;
}

Status ModelVi::cost_hessian_w(const State& x, const Input& u, const CostOutput& wy, MatA* hxx, MatB* hxu,
                               MatUU* huu) const {
  const Real* arg[4] = {x.data(), u.data(), wy.data(), prm_.data()};
  Real* res[3] = {hxx->data(), hxu->data(), huu->data()};
  if (VIRHC_FN(cost_hessian_w)(arg, res, nullptr, nullptr, 0) != 0) return Status::GeneratedCallFailed;
  const bool finite = all_finite(hxx->data(), kNx * kNx) && all_finite(hxu->data(), kNx * kNu) &&
                      all_finite(huu->data(), kNu * kNu);
  return finite ? Status::Ok : Status::ViNonFinite;
}

Status ModelVi::state_through(const Config& q_prev, const Config& q, State* x) const {
  // The state function's outputs p2 = D2 Ld(q1, q2), v2 = (u - rho1)/dt depend only on
  // q1 = q_prev and q2 = (w_dyn, u) = q: momenta and multipliers of the inputs do not enter.
  State x1 = State::Zero();
  x1.head<kNq>() = q_prev;
  StepSolution w = StepSolution::Zero();
  w.head<kNd>() = q.head<kNd>();
  const Input u = rest_input(q);  // force inputs do not enter the state function
  const Real* arg[4] = {x1.data(), u.data(), w.data(), prm_.data()};
  Real* res[1] = {x->data()};
  if (VIRHC_FN(state)(arg, res, nullptr, nullptr, 0) != 0) return Status::GeneratedCallFailed;
  return all_finite(x->data(), kNx) ? Status::Ok : Status::ViNonFinite;
}

Status ModelVi::rest_state(const Config& q, State* x) const {
  const Real* arg[2] = {q.data(), prm_.data()};
  Real* res[1] = {x->data()};
  if (VIRHC_FN(rest_state)(arg, res, nullptr, nullptr, 0) != 0) return Status::GeneratedCallFailed;
  return all_finite(x->data(), kNx) ? Status::Ok : Status::ViNonFinite;
}

Status ModelVi::builtin_reference(Real t, const ReferenceParams& r, Output* y) const {
  const Real* arg[3] = {&t, r.data(), prm_.data()};
  Real* res[1] = {y->data()};
  if (VIRHC_FN(builtin_reference)(arg, res, nullptr, nullptr, 0) != 0) return Status::GeneratedCallFailed;
  return all_finite(y->data(), kNy) ? Status::Ok : Status::ViNonFinite;
}

Status ModelVi::reference_newton(const Output& y, ReferenceSolution* z, int* iterations) const {
  ReferenceSolution z_next;
  Real residual = 0.0;
  const Real* arg[3] = {y.data(), z->data(), prm_.data()};
  Real* res[2] = {z_next.data(), &residual};
  for (int it = 1; it <= VIRHC_FACT(REFERENCE_MAX_ITER); ++it) {
    if (iterations) *iterations += 1;
    if (VIRHC_FN(reference_newton)(arg, res, nullptr, nullptr, 0) != 0) return Status::GeneratedCallFailed;
    if (!std::isfinite(residual) || !all_finite(z_next.data(), kNref)) return Status::ViNonFinite;
    if (residual <= kReferenceTol) return Status::Ok;  // the residual is that of *z
    *z = z_next;
  }
  return Status::ViNotConverged;
}

Status ModelVi::reference_configuration(const Output& y, const Config* warm, Config* q, int* iterations) const {
  if (iterations) *iterations = 0;
  ReferenceSolution z;
  const Real* arg[2] = {y.data(), prm_.data()};
  Real* res[1] = {z.data()};
  if (VIRHC_FN(reference_guess)(arg, res, nullptr, nullptr, 0) != 0) return Status::GeneratedCallFailed;
  Status st = reference_newton(y, &z, iterations);
  if (st != Status::Ok && warm) {
    // The model's guess is far from this output: start from the nearby solution instead.
    z.setZero();
    z.head<kNq>() = *warm;
    st = reference_newton(y, &z, iterations);
  }
  if (st == Status::Ok) *q = z.head<kNq>();
  return st;
}


}  // namespace virhc
