#include "control_core.hpp"

#include <cmath>

#include "riccati.hpp"

namespace virhc {

namespace {
constexpr int kFullMaxIterations = 100;
constexpr double kFullTolerance = 1e-6;
constexpr int kFullFirstIterations = 2;  // trep's schedule: quasi-Newton first, then Newton

double clamp(double v, double lo, double hi) { return v < lo ? lo : (v > hi ? hi : v); }
}  // namespace

bool ControlCore::configure(const ControllerConfig& c, ConfigError* err) {
  if (!validate(c, err)) return false;
  cfg_ = c;
  dt_ = 1.0 / c.rate_hz;
  budget_us_ = effective_budget_us(c);
  Params prm = default_params();
  prm[CRANE_PRM_DT] = dt_;
  vi_.set_params(prm);
  ref_.set_superellipse(c.ellipse, prm[CRANE_PRM_H0]);
  ref_.set_streamed(c.streamed_reference);
  ekf_.set_noise(c.noise);
  configured_ = true;
  return true;
}

Status ControlCore::compute_lqr_gain() {
  // About the hanging equilibrium where the reference starts (string length r0).
  const double h0 = vi_.params()[CRANE_PRM_H0];
  Config q_eq;
  q_eq << 0.0, h0 - cfg_.ellipse.r0, 0.0, cfg_.ellipse.r0;
  State x_eq, x_next;
  StepSolution w;
  MatA a, p;
  MatB b;
  const Input u_eq = q_eq.tail<kNu>();
  Status st = vi_.rest_state(q_eq, &x_eq);
  if (st == Status::Ok) st = vi_.step(x_eq, u_eq, &x_next, &w);
  if (st == Status::Ok) st = vi_.linearize(x_eq, u_eq, w, &a, &b);
  if (st == Status::Ok) {
    st = dare_gain(a, b, MatA(cfg_.weights.q.asDiagonal()), MatUU(cfg_.weights.r.asDiagonal()), &lqr_gain_, &p);
  }
  return st;
}

StartReport ControlCore::plan_full_horizon() {
  StartReport rep;
  const int n = plan_steps(cfg_);
  if (opt_.set_horizon(n) != Status::Ok) return rep;
  opt_.set_weights(cfg_.weights);
  opt_.set_tolerance(kFullTolerance);
  for (int k = 0; k <= n; ++k) {
    opt_.xref(k) = ref_.state(k * dt_);
    if (k < n) opt_.uref(k) = ref_.input(k * dt_, dt_);
  }
  State x0;
  if (vi_.rest_state(ref_.configs(0.0), &x0) != Status::Ok || opt_.start_cold(x0) != Status::Ok) return rep;
  rep.status = SolveStatus::Budget;
  for (int i = 0; i < kFullMaxIterations; ++i) {
    const IterationReport it = opt_.iterate(i < kFullFirstIterations ? Method::Quasi : Method::Newton);
    rep.iterations = i + 1;
    rep.dcost = it.dcost;
    if (it.converged) {
      rep.status = SolveStatus::Converged;
      break;
    }
    if (it.status != Status::Ok) {
      rep.status = SolveStatus::Fallback;
      break;
    }
  }
  rep.cost = opt_.cost();
  plan_n_ = n;
  for (int k = 0; k <= n; ++k) plan_x_[k] = opt_.x(k);
  for (int k = 0; k < n; ++k) plan_u_[k] = opt_.u(k);
  if (cfg_.controller == ControllerKind::FullFb && opt_.tracking_gains(plan_k_.data()) != Status::Ok) return rep;
  rep.ok = true;
  return rep;
}

StartReport ControlCore::start() {
  StartReport rep;
  if (!configured_) return rep;
  const std::uint64_t t0 = clock_();
  first_tick_ = true;
  rhc_next_valid_ = false;
  prediction_ok_ = false;
  switch (cfg_.controller) {
    case ControllerKind::Ik:
      rep.ok = true;
      break;
    case ControllerKind::Lqr:
      rep.ok = compute_lqr_gain() == Status::Ok;
      break;
    case ControllerKind::Rhc: {
      RhcSettings s;
      s.horizon = cfg_.horizon;
      s.tolerance = cfg_.tolerance;
      s.max_iterations = cfg_.max_iterations;
      s.budget_us = budget_us_;
      s.cold_start = cfg_.cold_start;
      rep.ok = rhc_.configure(s, cfg_.weights, dt_) == Status::Ok;
      if (rep.ok) {
        // Solve the first window now, from rest where the reference starts, so that the
        // first command is optimized too (the paper sent the reference input instead).
        State x0;
        if (vi_.rest_state(ref_.configs(0.0), &x0) == Status::Ok) {
          const SolveReport first = rhc_.solve(x0, 0.0, clock_, clock_());
          rhc_next_valid_ = first.status != SolveStatus::Failed;
          rhc_next_ = rhc_.first_input();
          rep.status = first.status;
          rep.iterations = first.iterations;
          rep.cost = first.cost;
          rep.dcost = first.dcost;
        }
      }
      break;
    }
    case ControllerKind::FullFf:
    case ControllerKind::FullFb:
      rep = plan_full_horizon();
      break;
  }
  rep.compute_us = static_cast<std::uint32_t>(clock_() - t0);
  if (rep.ok) {
    mode_ = Mode::Run;
    last_measurement_us_ = clock_();
  } else {
    ++counters_.solver_failures;
  }
  return rep;
}

Input ControlCore::controller_input(std::uint32_t tick, double time, const State& xhat) {
  switch (cfg_.controller) {
    case ControllerKind::Ik:
      return ref_.input(time, dt_);
    case ControllerKind::Lqr: {
      // Feedback on the deviation from the state the reference path itself has (its
      // momentum and velocity from the last step of the path): regulating towards the
      // zero-momentum reference would brake every motion the path asks for.
      State x_ref;
      const double before = time - dt_ > 0.0 ? time - dt_ : 0.0;  // the path starts at rest
      if (vi_.state_through(ref_.configs(before), ref_.configs(time), &x_ref) != Status::Ok)
        return Input::Constant(NAN);
      return ref_.input(time, dt_) - lqr_gain_ * (xhat - x_ref);
    }
    case ControllerKind::FullFf:
    case ControllerKind::FullFb: {
      const int i = static_cast<int>(tick) < plan_n_ ? static_cast<int>(tick) : plan_n_ - 1;
      if (cfg_.controller == ControllerKind::FullFf) return plan_u_[i];
      return plan_u_[i] - plan_k_[i] * (xhat - plan_x_[i]);
    }
    case ControllerKind::Rhc:
      if (rhc_next_valid_) return rhc_next_;
      return first_tick_ ? ref_.input(time, dt_) : Input::Constant(NAN);
  }
  return Input::Constant(NAN);
}

CommandOut ControlCore::make_command(std::uint32_t tick, const Input& wanted, const State& xhat, std::uint8_t flags) {
  CommandOut cmd;
  cmd.tick = tick;
  cmd.mode = mode_;
  const Input here = xhat.segment<kNu>(kNd);
  if (!wanted.allFinite()) {
    cmd.flags = static_cast<std::uint8_t>(flags | kCmdSafe);
    cmd.target = here;
    return cmd;
  }
  const Limits& l = cfg_.limits;
  Input target;
  target << clamp(wanted[CRANE_IU_XR], l.xr_min, l.xr_max), clamp(wanted[CRANE_IU_R], l.r_min, l.r_max);
  Input v = (target - here) / dt_;
  v << clamp(v[0], -l.v_xr_max, l.v_xr_max), clamp(v[1], -l.v_r_max, l.v_r_max);
  cmd.velocity = v;
  cmd.target = here + v * dt_;
  if ((cmd.target - wanted).cwiseAbs().maxCoeff() > 1e-12) flags |= kCmdClamped;
  cmd.flags = flags;
  return cmd;
}

CommandOut ControlCore::on_measurement(std::uint32_t tick, double time, bool valid, const Config& q,
                                       std::uint64_t received_us) {
  last_measurement_us_ = received_us;
  tick_ = tick;
  time_ = time;
  received_us_ = received_us;
  if (mode_ != Mode::Run) {
    State held = State::Zero();
    if (valid && q.allFinite()) held.head<kNq>() = q;
    CommandOut cmd = make_command(tick, held.segment<kNu>(kNd), held, 0);
    cmd.velocity.setZero();
    return cmd;
  }
  if (first_tick_) {
    // Start at rest where we are (or where the reference starts if the measurement is unusable).
    const bool usable = valid && q.allFinite() && q[CRANE_IX_R] > 0.0;
    meas_result_ = usable ? MeasurementResult::Fused : (valid ? MeasurementResult::Rejected : MeasurementResult::Missing);
    State x0;
    if (vi_.rest_state(usable ? q : ref_.configs(time), &x0) != Status::Ok) x0 = ref_.state(time);
    ekf_.reset(x0);
  } else if (!prediction_ok_) {
    meas_result_ = valid ? MeasurementResult::Rejected : MeasurementResult::Missing;
  } else {
    meas_result_ = ekf_.update(q, valid);
  }
  if (meas_result_ == MeasurementResult::Missing) ++counters_.missing_measurements;
  if (meas_result_ == MeasurementResult::Rejected) ++counters_.rejected_measurements;
  xhat_ = ekf_.x();

  const CommandOut cmd = make_command(tick, controller_input(tick, time, xhat_), xhat_, 0);
  if (cmd.flags & kCmdSafe) ++counters_.solver_failures;
  first_tick_ = false;

  // Look one tick ahead with the input actually sent: the EKF's next prediction and
  // the start of the next RHC window are the same VI step.
  StepSolution w;
  MatA a;
  MatB b;
  prediction_ok_ = vi_.step(xhat_, cmd.target, &x_pred_, &w) == Status::Ok &&
                   vi_.linearize(xhat_, cmd.target, w, &a, &b) == Status::Ok;
  if (prediction_ok_) {
    ekf_.predict(x_pred_, a);
  } else {
    ++counters_.vi_failures;
  }
  return cmd;
}

TelemetryOut ControlCore::finish_tick() {
  TelemetryOut tel;
  tel.tick = tick_;
  tel.estimate = xhat_;
  tel.measurement = meas_result_;
  tel.budget_us = budget_us_;
  if (mode_ != Mode::Run || cfg_.controller != ControllerKind::Rhc) return tel;
  if (!prediction_ok_) {
    tel.solve.status = SolveStatus::Failed;
    rhc_next_valid_ = false;
    rhc_.reset();
    return tel;
  }
  tel.solve = rhc_.solve(x_pred_, time_ + dt_, clock_, received_us_);
  rhc_next_valid_ = tel.solve.status != SolveStatus::Failed;
  if (rhc_next_valid_) {
    rhc_next_ = rhc_.first_input();
  } else {
    ++counters_.vi_failures;
  }
  return tel;
}

bool ControlCore::check_watchdog(std::uint64_t now_us, CommandOut* cmd) {
  if (mode_ != Mode::Run) return false;
  if (static_cast<double>(now_us - last_measurement_us_) <= cfg_.watchdog_s * 1e6) return false;
  mode_ = Mode::Stop;
  ++counters_.watchdog_trips;
  *cmd = CommandOut{};
  cmd->tick = tick_;
  cmd->mode = mode_;
  cmd->flags = kCmdWatchdog;
  cmd->target = xhat_.segment<kNu>(kNd);
  return true;
}

bool ControlCore::push_reference(double t, double xm, double ym) {
  bool dropped = false;
  const bool ok = ref_.push(t, xm, ym, &dropped);
  if (dropped) ++counters_.reference_overflow;
  return ok;
}

}  // namespace virhc
