#include "model.hpp"

#include <cmath>
#include <limits>

#include "input_barrier.hpp"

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

// The single step's functions are inlined into the one-substep paths, which call them once per
// step, optimizer pass and stage: the chained paths' calls must not make them real calls there.
__attribute__((always_inline)) inline Status ModelVi::step_once(const Params& prm, const ServoLag& servo, const State& x, const Input& u_cmd,
                          State* x_next, Real* w, int* iterations) const {
  const Input u = servo_on(servo) ? servo.reached(x, u_cmd) : u_cmd;
  const Real* arg[4] = {x.data(), u.data(), prm.data(), nullptr};
  Real* res[2] = {w, nullptr};
  if (VIRHC_FN(guess)(arg, res, nullptr, nullptr, 0) != 0) return Status::GeneratedCallFailed;
  SubstepSolution w_next;
  Real residual = 0.0;
  arg[2] = w;
  arg[3] = prm.data();
  res[0] = w_next.data();
  res[1] = &residual;
  for (int it = 1; it <= VIRHC_FACT(NEWTON_MAX_ITER); ++it) {
    if (iterations) *iterations += 1;
    if (VIRHC_FN(newton)(arg, res, nullptr, nullptr, 0) != 0) return Status::GeneratedCallFailed;
    // The 2-norm residual propagates NaN, so a NaN can never pass the tolerance test.
    if (!std::isfinite(residual) || !all_finite(w_next.data(), kNw)) return Status::ViNonFinite;
    if (residual <= kNewtonTol) return state_once(prm, servo, x, u_cmd, w, x_next);
    Eigen::Map<SubstepSolution> current(w);
    current = w_next;
  }
  return Status::ViNotConverged;
}

__attribute__((always_inline)) inline Status ModelVi::state_once(const Params& prm, const ServoLag& servo, const State& x, const Input& u_cmd,
                           const Real* w, State* x_next) const {
  const Input u = servo_on(servo) ? servo.reached(x, u_cmd) : u_cmd;
  const Real* sarg[4] = {x.data(), u.data(), w, prm.data()};
  Real* sres[1] = {x_next->data()};
  if (VIRHC_FN(state)(sarg, sres, nullptr, nullptr, 0) != 0) return Status::GeneratedCallFailed;
  if (servo_on(servo)) servo.set_velocities(x, u_cmd, x_next);
  return all_finite(x_next->data(), kNx) ? Status::Ok : Status::ViNonFinite;
}

__attribute__((always_inline)) inline Status ModelVi::linearize_once(const Params& prm, const ServoLag& servo, const State& x, const Input& u_cmd,
                               const Real* w, MatA* a, MatB* b) const {
  const Input u = servo_on(servo) ? servo.reached(x, u_cmd) : u_cmd;
  const Real* arg[4] = {x.data(), u.data(), w, prm.data()};
  Real* res[2] = {a->data(), b->data()};  // Eigen and CasADi dense outputs are both column-major
  if (VIRHC_FN(linearize)(arg, res, nullptr, nullptr, 0) != 0) return Status::GeneratedCallFailed;
  if (servo_on(servo)) servo.chain_jacobians(a, b);
  return all_finite(a->data(), kNx * kNx) && all_finite(b->data(), kNx * kNu) ? Status::Ok : Status::ViNonFinite;
}

__attribute__((always_inline)) inline Status ModelVi::hessian_once(const Params& prm, const ServoLag& servo, const State& x, const Input& u_cmd,
                             const Real* w, const State& z_next, MatA* hxx, MatB* hxu, MatUU* huu) const {
  const Input u = servo_on(servo) ? servo.reached(x, u_cmd) : u_cmd;
  const State z = servo_on(servo) ? servo.vi_adjoint(z_next) : z_next;
  const Real* arg[5] = {x.data(), u.data(), w, z.data(), prm.data()};
  Real* res[3] = {hxx->data(), hxu->data(), huu->data()};
  if (VIRHC_FN(hessian_z)(arg, res, nullptr, nullptr, 0) != 0) return Status::GeneratedCallFailed;
  if (servo_on(servo)) servo.chain_hessians(hxx, hxu, huu);
  return all_finite(hxx->data(), kNx * kNx) ? Status::Ok : Status::ViNonFinite;
}

Input ModelVi::substep_input(const State& x, const Input& u, int j) const {
  if (j == substeps_) return u;  // the last substep reaches the command exactly
  Input uj = u;
  const Real c = substep_fraction(j);
  for (int i = 0; i < kNk; ++i) {
    const Real q = x[kKinematicConfigIndex + i];
    uj[i] = q + c * (u[i] - q);
  }
  return uj;
}

Status ModelVi::step(const State& x, const Input& u, State* x_next, StepSolution* w, int* iterations) const {
  if (iterations) *iterations = 0;
  if (kMaxSubsteps == 1 || substeps_ == 1) return step_once(prm_, servo_, x, u, x_next, w->data(), iterations);
  const State x0 = x;  // the substeps' inputs come from it, and x may be *x_next
  State xj = x;
  for (int j = 1; j <= substeps_; ++j) {
    const Status st = step_once(sub_prm_, sub_servo_, xj, substep_input(x0, u, j), x_next, w->col(j - 1).data(),
                                iterations);
    if (st != Status::Ok) return st;
    xj = *x_next;
  }
  return Status::Ok;
}

namespace {
/** @brief d u_j / d(x, u) of substep input j, whose kinematic entries are (1 - c) q + c u. */
struct SubstepInputJacobian {
  Real c;
  /** @brief out += M E_x, E_x = d u_j / dx (nonzero in the kinematic configurations' columns only). */
  template <int Rows>
  void add_x(const Eigen::Matrix<Real, Rows, kNu>& m, Eigen::Matrix<Real, Rows, kNx>* out) const {
    for (int i = 0; i < kNk; ++i) out->col(kKinematicConfigIndex + i) += (1.0 - c) * m.col(i);
  }
  /** @brief out += M E_u, E_u = d u_j / du (diagonal). */
  template <int Rows>
  void add_u(const Eigen::Matrix<Real, Rows, kNu>& m, Eigen::Matrix<Real, Rows, kNu>* out) const {
    for (int i = 0; i < kNu; ++i) out->col(i) += (i < kNk ? c : 1.0) * m.col(i);
  }
};
}  // namespace

Status ModelVi::linearize(const State& x, const Input& u, const StepSolution& w, MatA* a, MatB* b) const {
  if (kMaxSubsteps == 1 || substeps_ == 1) return linearize_once(prm_, servo_, x, u, w.data(), a, b);
  return linearize_chained(x, u, w, a, b);
}

Status ModelVi::hessian_z(const State& x, const Input& u, const StepSolution& w, const State& z, MatA* hxx,
                          MatB* hxu, MatUU* huu) const {
  if (kMaxSubsteps == 1 || substeps_ == 1) return hessian_once(prm_, servo_, x, u, w.data(), z, hxx, hxu, huu);
  return hessian_chained(x, u, w, z, hxx, hxu, huu);
}

// The chained derivatives are out of line so that a single step does not pay their stack frame.
__attribute__((noinline)) Status ModelVi::linearize_chained(const State& x, const Input& u, const StepSolution& w,
                                                            MatA* a, MatB* b) const {
  if constexpr (kMaxSubsteps == 1) return Status::BadArgument;  // a single step never chains
  // Phi = dx_j/dx, Gamma = dx_j/du: Phi_j = A_j Phi_{j-1} + B_j E_x, Gamma_j = A_j Gamma_{j-1} + B_j E_u.
  MatA& phi = *a;
  MatB& gamma = *b;
  phi.setIdentity();
  gamma.setZero();
  State xj = x;
  MatA aj, product;
  MatB bj, product_u;
  for (int j = 1; j <= substeps_; ++j) {
    const Input uj = substep_input(x, u, j);
    Status st = linearize_once(sub_prm_, sub_servo_, xj, uj, w.col(j - 1).data(), &aj, &bj);
    if (st != Status::Ok) return st;
    product.noalias() = aj * phi;
    product_u.noalias() = aj * gamma;
    phi = product;
    gamma = product_u;
    const SubstepInputJacobian e{substep_fraction(j)};
    e.add_x<kNx>(bj, &phi);
    e.add_u<kNx>(bj, &gamma);
    if (j < substeps_) {
      State next;
      st = state_once(sub_prm_, sub_servo_, xj, uj, w.col(j - 1).data(), &next);
      if (st != Status::Ok) return st;
      xj = next;
    }
  }
  return Status::Ok;
}

__attribute__((noinline)) Status ModelVi::hessian_chained(const State& x, const Input& u, const StepSolution& w,
                                                          const State& z, MatA* hxx, MatB* hxu, MatUU* huu) const {
  if constexpr (kMaxSubsteps == 1) return Status::BadArgument;  // a single step never chains
  // The substeps' states, then their adjoints backwards, then the sum forwards. At least two
  // slots: a build of one substep compiles this without calling it, and GCC's bounds check
  // would see the loops index past a single one.
  constexpr int kSlots = kMaxSubsteps > 1 ? kMaxSubsteps : 2;
  State xs[kSlots];
  State lam[kSlots];
  xs[0] = x;
  for (int j = 1; j < substeps_; ++j) {
    const Status st =
        state_once(sub_prm_, sub_servo_, xs[j - 1], substep_input(x, u, j), w.col(j - 1).data(), &xs[j]);
    if (st != Status::Ok) return st;
  }
  lam[substeps_ - 1] = z;
  MatA aj;
  MatB bj;
  for (int j = substeps_; j > 1; --j) {
    const Status st =
        linearize_once(sub_prm_, sub_servo_, xs[j - 1], substep_input(x, u, j), w.col(j - 1).data(), &aj, &bj);
    if (st != Status::Ok) return st;
    lam[j - 2].noalias() = aj.transpose() * lam[j - 1];
  }
  hxx->setZero();
  hxu->setZero();
  huu->setZero();
  MatA phi = MatA::Identity();
  MatB gamma = MatB::Zero();
  using MatUX = Eigen::Matrix<Real, kNu, kNx>;
  MatA hx, top_x;
  MatB hxu_j, top_u;
  MatUU hu, bot_u;
  MatUX bot_x;
  for (int j = 1; j <= substeps_; ++j) {
    const Input uj = substep_input(x, u, j);
    const Real* wj = w.col(j - 1).data();
    Status st = hessian_once(sub_prm_, sub_servo_, xs[j - 1], uj, wj, lam[j - 1], &hx, &hxu_j, &hu);
    if (st == Status::Ok) st = linearize_once(sub_prm_, sub_servo_, xs[j - 1], uj, wj, &aj, &bj);
    if (st != Status::Ok) return st;
    // J_j = [[Phi, Gamma], [E_x, E_u]]; H_j = [[hx, hxu], [hxu', hu]]; add J_j' H_j J_j.
    const SubstepInputJacobian e{substep_fraction(j)};
    top_x.noalias() = hx * phi;  // (H J) top rows, x columns: hx Phi + hxu E_x
    top_u.noalias() = hx * gamma;  //               u columns: hx Gamma + hxu E_u
    e.add_x<kNx>(hxu_j, &top_x);
    e.add_u<kNx>(hxu_j, &top_u);
    bot_x.noalias() = hxu_j.transpose() * phi;  // bottom rows: hxu' Phi + hu E_x
    bot_u.noalias() = hxu_j.transpose() * gamma;  //            hxu' Gamma + hu E_u
    e.add_x<kNu>(hu, &bot_x);
    e.add_u<kNu>(hu, &bot_u);
    // J' (H J): [Phi' top_x + E_x' bot_x, Phi' top_u + E_x' bot_u; Gamma' top_u + E_u' bot_u].
    hxx->noalias() += phi.transpose() * top_x;
    hxu->noalias() += phi.transpose() * top_u;
    huu->noalias() += gamma.transpose() * top_u;
    for (int i = 0; i < kNk; ++i) {
      const int r = kKinematicConfigIndex + i;
      hxx->row(r) += (1.0 - e.c) * bot_x.row(i);
      hxu->row(r) += (1.0 - e.c) * bot_u.row(i);
    }
    for (int i = 0; i < kNu; ++i) huu->row(i) += (i < kNk ? e.c : 1.0) * bot_u.row(i);
    top_x.noalias() = aj * phi;  // Phi, Gamma on to the next substep
    top_u.noalias() = aj * gamma;
    phi = top_x;
    gamma = top_u;
    e.add_x<kNx>(bj, &phi);
    e.add_u<kNx>(bj, &gamma);
  }
  return all_finite(hxx->data(), kNx * kNx) && all_finite(hxu->data(), kNx * kNu) &&
                 all_finite(huu->data(), kNu * kNu)
             ? Status::Ok
             : Status::ViNonFinite;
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
  SubstepSolution w = SubstepSolution::Zero();
  w.head<kNd>() = q.head<kNd>();
  const Input u = rest_input(q);  // force inputs do not enter the state function
  const Real* arg[4] = {x1.data(), u.data(), w.data(), sub_prm_.data()};
  Real* res[1] = {x->data()};
  if (VIRHC_FN(state)(arg, res, nullptr, nullptr, 0) != 0) return Status::GeneratedCallFailed;
  return all_finite(x->data(), kNx) ? Status::Ok : Status::ViNonFinite;
}

Status ModelVi::rest_state(const Config& q, State* x) const {
  const Real* arg[2] = {q.data(), sub_prm_.data()};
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
