#include "optimizer.hpp"

#include <cmath>
#include <utility>

#include "path_barrier.hpp"
#include "riccati.hpp"

namespace virhc {

// The barriers of input_barrier.hpp (see there for the bounds and their scales).
Real stage_barrier(const InputBounds& b, const BarrierSettings& s, Real eps, Real dt, const State& x,
                     const Input& u, const BarrierDerivatives& out) {
  const Real delta = s.delta_per_eps * eps;
  Real f = 0.0;
  // One bound: slack z = (its value at (x, u)) with dz/du_i = cu, dz/dx_iq = cq, dz/dx_iv = cv.
  auto bound = [&](Real z, int i, Real cu, Real cq, Real cv) {
    const int iq = kKinematicConfigIndex + i, iv = kKinematicVelocityIndex + i;
    const BarrierTerm t = out.value ? relaxed_log(z - s.margin, delta) : relaxed_log_slope(z - s.margin, delta);
    const Real d1 = eps * t.d1, d2 = eps * t.d2;
    if (out.gu) (*out.gu)[i] += d1 * cu;
    if (out.gx) {
      (*out.gx)[iq] += d1 * cq;
      (*out.gx)[iv] += d1 * cv;
    }
    if (out.huu) (*out.huu)(i, i) += d2 * cu * cu;
    if (out.hxx) {
      (*out.hxx)(iq, iq) += d2 * cq * cq;
      (*out.hxx)(iq, iv) += d2 * cq * cv;
      (*out.hxx)(iv, iq) += d2 * cv * cq;
      (*out.hxx)(iv, iv) += d2 * cv * cv;
    }
    if (out.hxu) {
      (*out.hxu)(iq, i) += d2 * cq * cu;
      (*out.hxu)(iv, i) += d2 * cv * cu;
    }
    f += eps * t.f;
  };
  for (int i = 0; i < kNk; ++i) {
    const Real uq = u[i] - x[kKinematicConfigIndex + i];  // the step's displacement
    if (std::isfinite(b.min[i]) && std::isfinite(b.max[i]) && b.max[i] > b.min[i]) {
      const Real h = 0.5 * (b.max[i] - b.min[i]);
      bound((b.max[i] - u[i]) / h, i, -1.0 / h, 0.0, 0.0);
      bound((u[i] - b.min[i]) / h, i, 1.0 / h, 0.0, 0.0);
    }
    if (std::isfinite(b.speed[i]) && b.speed[i] > 0.0) {
      const Real c = 1.0 / (b.speed[i] * dt);  // d(velocity / speed) / du_i
      bound(1.0 - uq * c, i, -c, c, 0.0);
      bound(1.0 + uq * c, i, c, -c, 0.0);
    }
    if (std::isfinite(b.accel[i]) && b.accel[i] > 0.0) {
      const Real c = b.accel_gain[i] / (b.accel[i] * dt * dt), cv = b.accel_gain[i] / (b.accel[i] * dt);
      const Real a = uq * c - x[kKinematicVelocityIndex + i] * cv;  // acceleration / accel
      bound(1.0 - a, i, -c, c, cv);
      bound(1.0 + a, i, c, -c, -cv);
    }
  }
  // Force inputs: their range alone (input_barrier.hpp: a force's rate is not affine in (x, u)).
  for (int i = kNk; i < kNu; ++i) {
    if (!(std::isfinite(b.min[i]) && std::isfinite(b.max[i]) && b.max[i] > b.min[i])) continue;
    const Real h = 0.5 * (b.max[i] - b.min[i]);
    for (const Real sign : {-1.0, 1.0}) {  // max - u >= 0, then u - min >= 0
      const Real z = sign < 0 ? (b.max[i] - u[i]) / h : (u[i] - b.min[i]) / h;
      const Real cu = sign / h;
      const BarrierTerm t = out.value ? relaxed_log(z - s.margin, delta) : relaxed_log_slope(z - s.margin, delta);
      if (out.gu) (*out.gu)[i] += eps * t.d1 * cu;
      if (out.huu) (*out.huu)(i, i) += eps * t.d2 * cu * cu;
      f += eps * t.f;
    }
  }
  return f;
}

Status Optimizer::set_horizon(int n) {
  if (n < 1 || n > kMaxHorizon) return Status::BadArgument;
  if (n != n_) have_gains_ = false;
  n_ = n;
  feasible_ = false;
  return Status::Ok;
}

Real Optimizer::total_cost() const {
  Real j = 0.0;
  for (int k = 0; k < n_; ++k) j += stage_cost(k, x_[k], u_[k]);
  return j + terminal_total(x_[n_]);
}

Real Optimizer::bound_violation() const {
  // The barrier's slack without its margin: z < 0 is outside a bound.
  Real worst = -INFINITY;
  const Real dt = vi_->dt();
  for (int k = 0; k < n_; ++k) {
    for (int i = kNk; i < kNu; ++i) {
      const InputBounds& b = bounds_;
      if (std::isfinite(b.min[i]) && std::isfinite(b.max[i]) && b.max[i] > b.min[i]) {
        const Real out = std::fmax(u_[k][i] - b.max[i], b.min[i] - u_[k][i]);
        worst = std::fmax(worst, out / (0.5 * (b.max[i] - b.min[i])));
      }
    }
    if constexpr (kNpc > 0) {
      if (barrier_.path_constraints) worst = std::fmax(worst, path_violation(*vi_, x_[k], u_[k]));
    }
    for (int i = 0; i < kNk; ++i) {
      const Real uq = u_[k][i] - x_[k][kKinematicConfigIndex + i];
      const InputBounds& b = bounds_;
      if (std::isfinite(b.min[i]) && std::isfinite(b.max[i]) && b.max[i] > b.min[i]) {
        const Real out = std::fmax(u_[k][i] - b.max[i], b.min[i] - u_[k][i]);
        worst = std::fmax(worst, out / (0.5 * (b.max[i] - b.min[i])));
      }
      if (std::isfinite(b.speed[i]) && b.speed[i] > 0.0)
        worst = std::fmax(worst, std::fabs(uq / dt) / b.speed[i] - 1.0);
      if (std::isfinite(b.accel[i]) && b.accel[i] > 0.0) {
        const Real a = b.accel_gain[i] * (uq / dt - x_[k][kKinematicVelocityIndex + i]) / dt;
        worst = std::fmax(worst, std::fabs(a) / b.accel[i] - 1.0);
      }
    }
  }
  return worst;
}

bool Optimizer::lower_barrier() {
  if (!barrier_.enabled || !(eps_ > barrier_.eps_final)) return false;
  const Real next = eps_ * barrier_.eps_factor;
  // Within rounding of eps_final is eps_final: no extra continuation step for the last bit.
  eps_ = next < barrier_.eps_final * (1.0 + 1e-9) ? barrier_.eps_final : next;
  cost_ = total_cost();
  return true;
}

Status Optimizer::start_rollout(const State& x0, const Input* inputs) {
  feasible_ = false;
  eps_ = barrier_.eps_start;  // a new problem: the continuation starts again
  x_[0] = x0;
  for (int k = 0; k < n_; ++k) {
    if (preempted(k)) return Status::Preempted;
    u_[k] = inputs[k];
    const Status st = vi_->step(x_[k], u_[k], &x_[k + 1], &w_[k]);
    if (st != Status::Ok) return st;
  }
  feasible_ = true;
  cost_ = total_cost();
  return Status::Ok;
}

Status Optimizer::start_cold(const State& x0) { return start_rollout(x0, uref_.data()); }

Status Optimizer::start_shifted(const State& x0) {
  // A shifted solution keeps its barrier weight: the continuation goes on across windows.
  if (!feasible_ || !have_gains_ || n_ < 2) return start_cold(x0);
  // Shift into the trial buffers as the target (bX, bU) and gains, then project.
  for (int k = 0; k + 1 < n_; ++k) {
    xt_[k] = x_[k + 1];
    ut_[k] = u_[k + 1];
    kp_[k] = kp_[k + 1];
  }
  xt_[n_ - 1] = x_[n_];
  ut_[n_ - 1] = u_[n_ - 1];
  kp_[n_ - 1] = kp_[n_ - 2];
  feasible_ = false;
  x_[0] = x0;
  for (int k = 0; k < n_; ++k) {
    if (preempted(k)) return Status::Preempted;
    u_[k] = ut_[k] - kp_[k] * (x_[k] - xt_[k]);
    const Status st = vi_->step(x_[k], u_[k], &x_[k + 1], &w_[k]);
    if (st != Status::Ok) return start_cold(x0);
  }
  feasible_ = true;
  cost_ = total_cost();
  return Status::Ok;
}

// For a stage whose (A, B) are not kept this pass only checks that it has them, so that an
// iteration fails here, before any gain is overwritten, exactly as when they are kept.
Status Optimizer::linearize_all() {
  for (int k = 0; k < n_; ++k) {
    if (preempted(k)) return Status::Preempted;
    const int slot = k < kStoredLinearizations ? k : kScratchSlot;
    const Status st = vi_->linearize(x_[k], u_[k], w_[k], &a_[slot], &b_[slot]);
    if (st != Status::Ok) return st;
  }
  return Status::Ok;
}

Status Optimizer::projection_gains() {
  MatA p = MatA::Identity();
  const State q = State::Ones();
  const Input r = Input::Ones();
  have_gains_ = false;
  const bool vfree = vi_->linearization_velocity_free();
  for (int k = n_ - 1; k >= 0; --k) {
    if (preempted(k)) return Status::Preempted;
    int s;
    const Status lin = linearization(k, &s);
    if (lin != Status::Ok) return lin;
    // R = I keeps G = I + B'PB positive definite: this step cannot fail.
    lqr_step_model(a_[s], b_[s], q, r, &p, &kp_[k], vfree, k > 0);
  }
  have_gains_ = true;
  return Status::Ok;
}

void Optimizer::cost_gradients() {
  for (int k = 0; k < n_; ++k) {
    q_[k] = weights_.q.cwiseProduct(x_[k] - xref_[k]);
    r_[k] = weights_.r.cwiseProduct(u_[k] - uref_[k]);
    if (output_on()) {
      const OutputCostDerivatives gradient{&q_[k], &r_[k]};
      output_cost(*vi_, weights_.y, x_[k], u_[k], xref_[k], uref_[k], gradient);
    }
    if (barrier_.enabled) {
      const BarrierDerivatives gradient{&q_[k], &r_[k], nullptr, nullptr, nullptr, false};
      stage_barrier(bounds_, barrier_, eps_, vi_->dt(), x_[k], u_[k], gradient);
      if constexpr (kNpc > 0) {
        if (barrier_.path_constraints) stage_path_barrier(*vi_, barrier_, eps_, x_[k], u_[k], gradient);
      }
    }
  }
  q_[n_] = terminal_gradient(x_[n_] - xref_[n_]);
  add_terminal_output(&q_[n_], nullptr, false);
}

Status Optimizer::adjoint() {
  z_[n_] = q_[n_];
  const bool vfree = vi_->linearization_velocity_free();
  for (int k = n_ - 1; k >= 0; --k) {
    if (preempted(k)) return Status::Preempted;
    int s;
    const Status lin = linearization(k, &s);
    if (lin != Status::Ok) return lin;
    // (A - B Kp)' z = A'z - Kp'(B'z): no closed-loop matrix formed.
    const Input bz = model_bt_times(b_[s], z_[k + 1]);
    z_[k] = q_[k] - kp_[k].transpose() * (r_[k] + bz) + model_at_times(a_[s], z_[k + 1], vfree);
  }
  return Status::Ok;
}

Status Optimizer::descent(Method m) {
  MatA p;
  if (m == Method::Steepest) {
    p.setIdentity();
  } else {
    p = terminal_hessian();
    add_terminal_output(nullptr, &p, m == Method::Newton);
  }
  State bvec = q_[n_];
  MatA qq;
  MatB s;
  MatUU rr;
  const bool vfree = vi_->linearization_velocity_free();
  for (int k = n_ - 1; k >= 0; --k) {
    if (preempted(k)) return Status::Preempted;
    switch (m) {
      case Method::Steepest:
        qq.setIdentity();
        s.setZero();
        rr.setIdentity();
        break;
      case Method::Quasi:
        qq = weights_.q.asDiagonal();
        s.setZero();
        rr = weights_.r.asDiagonal();
        add_output_hessian(k, &qq, &s, &rr, false);  // Gauss-Newton: positive semidefinite
        // Exact, and positive semidefinite for the box bounds and affine path constraints.
        add_barrier_hessian(k, &qq, &s, &rr);
        break;
      case Method::Newton: {
        // The VI's curvature contracted with the adjoint of the projected cost.
        const Status st = vi_->hessian_z(x_[k], u_[k], w_[k], z_[k + 1], &qq, &s, &rr);
        if (st != Status::Ok) return st;
        qq.diagonal() += weights_.q;
        rr.diagonal() += weights_.r;
        add_output_hessian(k, &qq, &s, &rr, true);
        add_barrier_hessian(k, &qq, &s, &rr);
        break;
      }
    }
    int slot;
    const Status lin = linearization(k, &slot);
    if (lin != Status::Ok) return lin;
    const Status st =
        lq_step_model(a_[slot], b_[slot], q_[k], r_[k], qq, s, rr, &p, &bvec, &k_[k], &c_[k], vfree, k > 0);
    if (st != Status::Ok) return st;
  }
  return Status::Ok;
}

Status Optimizer::simulate_direction(Real* dcost_out) {
  dx_[0].setZero();
  Real dcost = 0.0;
  const bool vfree = vi_->linearization_velocity_free();
  for (int k = 0; k < n_; ++k) {
    if (preempted(k)) return Status::Preempted;
    int s;
    const Status lin = linearization(k, &s);
    if (lin != Status::Ok) return lin;
    du_[k] = -k_[k] * dx_[k] - c_[k];
    dx_[k + 1] = model_apply(a_[s], b_[s], dx_[k], du_[k], vfree);
    dcost += q_[k].dot(dx_[k]) + r_[k].dot(du_[k]);
  }
  *dcost_out = dcost + q_[n_].dot(dx_[n_]);
  return Status::Ok;
}

Status Optimizer::project_trial(Real lam, Real* cost) {
  xt_[0] = x_[0];
  Real j = 0.0;
  for (int k = 0; k < n_; ++k) {
    if (preempted(k)) return Status::Preempted;
    const State bx = x_[k] + lam * dx_[k];
    const Input bu = u_[k] + lam * du_[k];
    ut_[k] = bu - kp_[k] * (xt_[k] - bx);
    const Status st = vi_->step(xt_[k], ut_[k], &xt_[k + 1], &wt_[k]);
    if (st != Status::Ok) return st;
    j += stage_cost(k, xt_[k], ut_[k]);
  }
  *cost = j + terminal_total(xt_[n_]);
  return Status::Ok;
}

IterationReport Optimizer::iterate(Method method, ClockFn clock, std::uint64_t deadline_us) {
  IterationReport rep;
  rep.cost = cost_;
  if (!feasible_) {
    rep.status = Status::BadArgument;
    return rep;
  }
  rep.status = linearize_all();
  if (rep.status == Status::Ok) rep.status = projection_gains();
  if (rep.status != Status::Ok) return rep;
  cost_gradients();
  if (method == Method::Newton) rep.status = adjoint();
  if (rep.status != Status::Ok) return rep;

  // Newton -> quasi -> steepest while the model has no minimizer or is not a descent.
  Real dcost = 0.0;
  for (int m = static_cast<int>(method); m >= 0; --m) {
    rep.method = static_cast<Method>(m);
    Status st = descent(rep.method);
    if (st == Status::ViNonFinite || st == Status::GeneratedCallFailed || st == Status::Preempted) {
      rep.status = st;
      return rep;
    }
    if (st != Status::Ok) continue;
    st = simulate_direction(&dcost);
    if (st != Status::Ok) {
      rep.status = st;
      return rep;
    }
    if (dcost <= 0.0 || rep.method == Method::Steepest) break;
  }
  dcost_ = dcost;
  rep.dcost = dcost;
  if (std::fabs(dcost) < tolerance_) {
    // Converged for this eps: lower it and go on, or stop at eps_final.
    rep.barrier_lowered = lower_barrier();
    rep.converged = !rep.barrier_lowered;
    rep.cost = cost_;
    return rep;
  }

  Real lam = 1.0;
  for (int trial = 0; trial < armijo_.max_trials; ++trial, lam *= armijo_.beta) {
    if (clock && deadline_us && clock() > deadline_us) {
      rep.status = Status::BudgetExhausted;
      return rep;
    }
    rep.trials = trial + 1;
    Real j = 0.0;
    const Status st = project_trial(lam, &j);
    if (st == Status::Preempted) {
      rep.status = st;
      return rep;
    }
    if (st != Status::Ok) continue;  // no VI solution: a failed trial
    if (j < cost_ + armijo_.alpha * lam * dcost) {
      // Only the stages and substeps in use: swapping whole arrays would move the full capacity.
      const int substeps = vi_->substeps();
      for (int k = 0; k < n_; ++k) {
        std::swap(u_[k], ut_[k]);
        if (substeps == 1) {
          w_[k].col(0).swap(wt_[k].col(0));
        } else {
          w_[k].leftCols(substeps).swap(wt_[k].leftCols(substeps));
        }
        std::swap(x_[k + 1], xt_[k + 1]);
      }
      cost_ = j;
      rep.cost = j;
      return rep;
    }
  }
  rep.status = Status::LineSearchFailed;
  return rep;
}

Status Optimizer::tracking_gains(Gain* out) const {
  if (!feasible_) return Status::BadArgument;
  MatA p = terminal_hessian();
  add_terminal_output(nullptr, &p, false);
  const bool vfree = vi_->linearization_velocity_free();
  for (int k = n_ - 1; k >= 0; --k) {
    if (preempted(k)) return Status::Preempted;
    MatA a;
    MatB b;
    const Status lin = vi_->linearize(x_[k], u_[k], w_[k], &a, &b);
    if (lin != Status::Ok) return lin;
    Status st;
    if (output_on()) {
      // The output cost's Gauss-Newton weights beside Q and R: an LQ step without linear terms.
      MatA qq = weights_.q.asDiagonal();
      MatB s = MatB::Zero();
      MatUU rr = weights_.r.asDiagonal();
      add_output_hessian(k, &qq, &s, &rr, false);
      State bvec = State::Zero();
      Input c;
      st = lq_step_model(a, b, State::Zero(), Input::Zero(), qq, s, rr, &p, &bvec, &out[k], &c, vfree, k > 0);
    } else {
      st = lqr_step_model(a, b, weights_.q, weights_.r, &p, &out[k], vfree, k > 0);
    }
    if (st != Status::Ok) return st;
  }
  return Status::Ok;
}

}  // namespace virhc
