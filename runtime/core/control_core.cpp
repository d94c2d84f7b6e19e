#include "control_core.hpp"

#include <cmath>

#include "riccati.hpp"

namespace virhc {

namespace {
// Lost ticks the estimate is predicted over; a longer gap starts it again from the sample.
constexpr int kMaxCatchUpTicks = static_cast<int>(proto::kMaxCatchUpTicks);

// Counters saturate: a count that wrapped would read as few faults.
void add_saturating(std::uint32_t* counter, std::uint32_t n) {
  *counter = n > 0xffffffffu - *counter ? 0xffffffffu : *counter + n;
}

Real clamp(Real v, Real lo, Real hi) { return v < lo ? lo : (v > hi ? hi : v); }

// RHC plans within this share of accel_max; the final clamp holds all of it. A window is
// solved one tick ahead, from the prediction, and its first command leaves after the
// measurement's update, which moves the servos' estimated velocity by up to a third of
// what accel_max allows in a step (measured on limited): planned at the full bound, that
// first command would meet the clamp in a third of the ticks.
#ifndef VIRHC_ACCEL_PLAN_SHARE
#define VIRHC_ACCEL_PLAN_SHARE 0.77
#endif
constexpr Real kAccelPlanShare = VIRHC_ACCEL_PLAN_SHARE;
}  // namespace

bool ControlCore::configure(const ControllerConfig& c, ConfigError* err) {
  if (!validate(c, err, opt_.preempt())) return false;
  Params prm;
  prm[0] = 1.0 / c.rate_hz;
  prm.tail<kNprm - 1>() = c.params;  // dt first, then the model's parameters
  static_assert(VIRHC_FACT(PRM_DT) == 0, "the runtime assumes dt is the first run-time parameter");
  // validate() checked that the reference starts where the actuators can go.
  const ModelVi vi(prm);
  Output y0;
  Config q0;
  if (vi.builtin_reference(0.0, c.reference, &y0) != Status::Ok || vi.reference_configuration(y0, nullptr, &q0) != Status::Ok) {
    err->field = field_id(ConfigureField::Reference);
    err->message = "reference start has no configuration";
    err->over_capacity = false;
    return false;
  }
  cfg_ = c;
  dt_ = prm[0];
  budget_us_ = effective_budget_us(c);
  vi_.set_params(prm);
  vi_.set_substeps(c.substeps);  // validated: 1..kMaxSubsteps
  vi_.set_servo_tau(c.servo_tau);
  ref_.set_builtin(c.reference);
  ref_.set_streamed(c.streamed_reference);
  ref_.clear_stream();  // a new configuration is a new run: its points start afresh
  time_ = 0.0;
  ekf_.set_noise(c.noise);
  ekf_.set_latency_fraction(c.latency_s * c.rate_hz);
  // Without a usable measurement for as long as the watchdog allows silence, stop.
  unobserved_limit_ = static_cast<int>(std::ceil(c.watchdog_s * c.rate_hz));
  hold_ = rest_input(q0);
  configured_ = true;
  return true;
}

Status ControlCore::compute_lqr_gain(MatA* cost_to_go) {
  // About rest where the reference starts.
  const Config q_eq = ref_.configs(0.0);
  State x_eq, x_next;
  StepSolution w;
  MatA a, p;
  MatB b;
  if (cost_to_go == nullptr) cost_to_go = &p;
  const Input u_eq = rest_input(q_eq);
  Status st = vi_.rest_state(q_eq, &x_eq);
  if (st == Status::Ok) st = vi_.step(x_eq, u_eq, &x_next, &w);
  if (st == Status::Ok) st = vi_.linearize(x_eq, u_eq, w, &a, &b);
  if (st == Status::Ok) {
    MatA q = cfg_.weights.q.asDiagonal();
    MatUU r = cfg_.weights.r.asDiagonal();
    if (kOutputCostBuilt && output_cost_on(cfg_.weights.y)) {
      // The output cost's Gauss-Newton weights at rest (docs/models.md, "The cost"); the DARE has
      // no cross term, so an input-dependent output's Yx' W Yu is left out.
      const OutputCostDerivatives at_rest{nullptr, nullptr, &q, nullptr, &r, false};
      if (!std::isfinite(output_cost(vi_, cfg_.weights.y, x_eq, u_eq, x_eq, u_eq, at_rest))) {
        st = Status::GeneratedCallFailed;
      }
    }
    if (st == Status::Ok) st = dare_gain(a, b, q, r, &lqr_gain_, cost_to_go, 20000, kDareTolerance, opt_.preempt());
  }
  return st;
}

StartReport ControlCore::start() {
  StartReport rep;
  if (!configured_) return rep;
  const std::uint64_t t0 = clock_();
  have_estimate_ = false;
  initialized_once_ = false;
  ticks_unobserved_ = 0;
  have_tick_ = false;
  skipped_ = 0;
  last_velocity_.setZero();
  rhc_next_valid_ = false;
  time_ = 0.0;
  stop_reason_ = StopReason::None;
  // RHC optimizes within the configured limits (a force input: its range) and the model's path
  // constraints when CONFIGURE asks (flags input_bounds) or the build turns the barriers on by
  // default (input_barrier.hpp, path_barrier.hpp);
  // the other controllers, the full-horizon plan included, stay unconstrained.
  InputBounds bounds;
  bounds.min = cfg_.limits.min;
  bounds.max = cfg_.limits.max;
  bounds.speed = cfg_.limits.speed;
  for (int i = 0; i < kNu; ++i) {
    if (cfg_.accel_max[i] > 0.0) bounds.accel[i] = kAccelPlanShare * cfg_.accel_max[i];
  }
  bounds.accel_gain = vi_.accel_gain();
  BarrierSettings barrier = barrier_;
  barrier.enabled = (barrier.enabled || cfg_.input_bounds) && cfg_.controller == ControllerKind::Rhc;
  opt_.set_barrier(bounds, barrier);
  // Every controller predicts with the VI at this rate: refuse a rate at which even
  // standing still where the reference starts has no step solution.
  State x0, x1;
  StepSolution w;
  if (vi_.rest_state(ref_.configs(0.0), &x0) != Status::Ok || vi_.step(x0, rest_input(x0.head<kNq>()), &x1, &w) != Status::Ok) {
    // Blame the rate only when the model's own parameters cannot step at it either.
    Params nominal = default_params();
    nominal[0] = dt_;
    const ModelVi at_nominal(nominal);
    const bool rate_ok = at_nominal.rest_state(ref_.configs(0.0), &x0) == Status::Ok &&
                         at_nominal.step(x0, rest_input(x0.head<kNq>()), &x1, &w) == Status::Ok;
    rep.field = field_id(rate_ok ? ConfigureField::Params : ConfigureField::RateHz);
    rep.message = rate_ok ? "params: no VI step from the reference start" : "rate_hz: no VI step from the reference start";
  } else {
    switch (cfg_.controller) {
      case ControllerKind::Ik:
        rep.ok = true;
        break;
      case ControllerKind::Lqr: {
        const Status st = compute_lqr_gain();
        rep.ok = st == Status::Ok;
        rep.preempted = st == Status::Preempted;
        if (!rep.ok && !rep.preempted) {
          rep.field = field_id(ConfigureField::QDiag);
          rep.message = "LQR: no DARE solution for these weights";
        }
        break;
      }
      case ControllerKind::Rhc:
        rep = start_rhc(x0);
        break;
      case ControllerKind::FullFf:
      case ControllerKind::FullFb:
        if constexpr (kFullHorizonBuilt) rep = plan_full_horizon();  // else configure() refused them
        break;
    }
  }
  rep.compute_us = static_cast<std::uint32_t>(clock_() - t0);
  if (mode_ == Mode::Estop) {  // an ESTOP arrived while preparing: it stands
    rep.ok = false;
    rep.preempted = true;
  }
  // A refused START is answered by its ERROR; solver_failures counts only runs' ticks.
  if (rep.ok) {
    mode_ = Mode::Run;
    last_measurement_us_ = clock_();
  }
  return rep;
}

StartReport ControlCore::start_rhc(const State& x0) {
  StartReport rep;
  RhcSettings s;
  s.horizon = cfg_.horizon;
  s.tolerance = cfg_.tolerance;
  s.max_iterations = cfg_.max_iterations;
  s.budget_us = budget_us_;
  s.cold_start = cfg_.cold_start;
  if (rhc_.configure(s, cfg_.weights, dt_) != Status::Ok) {
    rep.field = field_id(ConfigureField::Horizon);
    return rep;
  }
  opt_.clear_terminal_matrix();
  if (cfg_.terminal_lqr) {
    // The LQR's cost-to-go: what the final state of the window still costs under the
    // controller that would take over from there (unbounded, about the reference's start).
    MatA p;
    const Status st = compute_lqr_gain(&p);
    if (st != Status::Ok) {
      rep.preempted = st == Status::Preempted;
      rep.field = field_id(ConfigureField::Flags);
      rep.message = "terminal_lqr: no DARE solution for these weights";
      return rep;
    }
    opt_.set_terminal_matrix(p);
  }
  // Solve the first window now, from rest where the reference starts, so that the
  // first command is optimized too (the paper sent the reference input instead).
  const SolveReport first = rhc_.solve(x0, 0.0, clock_, clock_());
  rep.status = first.status;
  rep.iterations = first.iterations;
  rep.cost = first.cost;
  rep.dcost = first.dcost;
  rhc_next_ = rhc_.first_input();
  rhc_next_valid_ = first.status != SolveStatus::Failed && rhc_next_.allFinite();
  rep.preempted = first.preempted;
  rep.ok = rhc_next_valid_ && !rep.preempted;
  if (!rep.ok && !rep.preempted) {
    rep.field = field_id(ConfigureField::RateHz);
    rep.message = "rate_hz: first RHC window has no VI solution";
  }
  return rep;
}

Input ControlCore::controller_input(std::uint32_t tick, Real time, const State& xhat) {
  switch (cfg_.controller) {
    case ControllerKind::Ik:
      return ref_.input(time, dt_);
    case ControllerKind::Lqr: {
      // Feedback on the deviation from the state the reference path itself has (its
      // momentum and velocity from the last step of the path): regulating towards the
      // zero-momentum reference would brake every motion the path asks for.
      State x_ref;
      const Real h = vi_.substep_dt();
      const Real before = time - h > 0.0 ? time - h : 0.0;  // the path starts at rest
      if (vi_.state_through(ref_.configs(before), ref_.configs(time), &x_ref) != Status::Ok)
        return Input::Constant(NAN);
      return ref_.input(time, dt_) - lqr_gain_ * (xhat - x_ref);
    }
    case ControllerKind::FullFf:
    case ControllerKind::FullFb:
      if constexpr (kFullHorizonBuilt) return plan_input(tick, xhat);
      break;
    case ControllerKind::Rhc:
      // After lost ticks the last plan is further along: its input for this tick.
      if (!rhc_next_valid_) return Input::Constant(NAN);
      if (skipped_ == 0) return rhc_next_;
      return skipped_ < static_cast<std::uint32_t>(rhc_.horizon()) ? rhc_.input_at(static_cast<int>(skipped_))
                                                                  : Input::Constant(NAN);
  }
  return Input::Constant(NAN);
}

CommandOut ControlCore::hold_command(std::uint32_t tick, const Input& at, std::uint8_t flags) {
  const Limits& l = cfg_.limits;
  CommandOut cmd;
  cmd.tick = tick;
  cmd.mode = mode_;
  cmd.flags = flags;
  cmd.target = at.allFinite() ? at : hold_;
  cmd.target.tail<kNf>().setZero();  // holding still: no force (as near to none as the limits allow)
  cmd.target = cmd.target.cwiseMax(l.min).cwiseMin(l.max);
  hold_ = cmd.target;
  return cmd;
}

CommandOut ControlCore::make_command(std::uint32_t tick, const Input& wanted, const Input& here, const Input* measured,
                                     std::uint8_t flags, const Input* moving) {
  if (!wanted.allFinite()) return hold_command(tick, here, static_cast<std::uint8_t>(flags | kCmdSafe));
  const Limits& l = cfg_.limits;
  const Input& lo = l.min;
  const Input& hi = l.max;
  const Input& vmax = l.speed;
  CommandOut cmd;
  cmd.tick = tick;
  cmd.mode = mode_;
  bool clamped = false;
  for (int i = 0; i < kNu; ++i) {
    // The speed limit, narrowed so that neither where we think we are nor where the
    // sensor says we are is driven further beyond a position limit (moving back in is
    // always allowed, so zero is always in the interval).
    Real v_lo = -vmax[i], v_hi = vmax[i];
    const Real at[2] = {here[i], measured ? (*measured)[i] : here[i]};
    for (Real p : at) {
      v_hi = std::fmin(v_hi, std::fmax(0.0, (hi[i] - p) / dt_));
      v_lo = std::fmax(v_lo, std::fmin(0.0, (lo[i] - p) / dt_));
    }
    // accel_max: the velocity may change by accel_max tau from the servo's (estimated) one,
    // or accel_max dt from the last step's for an ideal actuator (input_barrier.hpp's bound).
    // The position limits come first: the window is moved into [v_lo, v_hi], not emptied.
    if (moving != nullptr && i < kNk && cfg_.input_bounds && cfg_.accel_max[i] > 0.0) {
      const Real tau = cfg_.servo_tau[i];
      const Real jump = cfg_.accel_max[i] * (tau > 0.0 ? tau : dt_);
      const Real from = (*moving)[i];
      const Real jump_lo = clamp(from - jump, v_lo, v_hi), jump_hi = clamp(from + jump, v_lo, v_hi);
      v_lo = jump_lo;
      v_hi = jump_hi;
    }
    const Real goal = clamp(wanted[i], lo[i], hi[i]);
    const Real velocity = (goal - here[i]) / dt_;
    cmd.velocity[i] = clamp(velocity, v_lo, v_hi);
    cmd.target[i] = clamp(here[i] + cmd.velocity[i] * dt_, lo[i], hi[i]);
    // A limit acted when the position or the speed clamp changed its value. Not the target
    // against the wanted one: here + ((goal - here) / dt) dt is goal only up to rounding,
    // which in float is far above any fixed tolerance (and the last clamp only mends that).
    clamped = clamped || goal != wanted[i] || cmd.velocity[i] != velocity;
  }
  // The last line behind the optimizer's own bounds: count every time it acts.
  if (clamped) {
    flags |= kCmdClamped;
    ++counters_.clamped_commands;
  }
  cmd.flags = flags;
  hold_ = cmd.target;
  return cmd;
}

bool ControlCore::plausible(const Config& q) const {
  // Finite, within the model's plausibility bounds, and the input configurations near
  // their limits: a sample the actuators cannot have produced must never become the estimate.
  const Config lo = ModelFacts::plausible_min(), hi = ModelFacts::plausible_max();
  for (int i = 0; i < kNq; ++i) {
    if (!std::isfinite(q[i]) || !(q[i] >= lo[i] && q[i] <= hi[i])) return false;
  }
  const Limits& l = cfg_.limits;
  const auto u = q.tail<kNk>();
  return ((u - l.min.head<kNk>()).array() >= -kPlausibleMarginM).all() &&
         ((l.max.head<kNk>() - u).array() >= -kPlausibleMarginM).all();
}

void ControlCore::catch_up(std::uint32_t skipped) {
  // A gap past the catch-up limit drops the estimate whatever its size: it counts as the
  // most that are predicted over plus one, so that one wild tick adds a bounded count.
  const std::uint32_t counted_max = static_cast<std::uint32_t>(kMaxCatchUpTicks) + 1u;
  add_saturating(&counters_.missing_measurements, skipped < counted_max ? skipped : counted_max);
  // Saturated just past the limit: a tick jump of 2^31 must not wrap the count.
  const int left = unobserved_limit_ + 1 - ticks_unobserved_;
  const std::uint32_t room = left > 0 ? static_cast<std::uint32_t>(left) : 0u;
  ticks_unobserved_ += static_cast<int>(skipped < room ? skipped : room);
  if (!have_estimate_) return;
  if (skipped > static_cast<std::uint32_t>(kMaxCatchUpTicks)) {
    have_estimate_ = false;  // too stale to carry: start again from this measurement
    return;
  }
  // Without a new command the actuators kept the last velocity.
  for (std::uint32_t i = 0; i < skipped; ++i) {
    if (preempt_due(opt_.preempt(), static_cast<int>(i))) return;  // ESTOP: the estimate no longer matters
    Input u = actuators(ekf_.x().head<kNq>());
    u.head<kNk>() += last_velocity_.head<kNk>() * dt_;
    State next;
    StepSolution w;
    MatA a;
    MatB b;
    if (vi_.step(ekf_.x(), u, &next, &w) != Status::Ok || vi_.linearize(ekf_.x(), u, w, &a, &b) != Status::Ok ||
        !next.allFinite()) {
      have_estimate_ = false;
      ++counters_.vi_failures;
      return;
    }
    ekf_.predict(next, a);
  }
}

bool ControlCore::estimate(bool valid, const Config& q, bool time_ok) {
  const bool usable = valid && time_ok && plausible(q);
  if (!have_estimate_) {
    // Start (again) at rest where the sensor says we are.
    State x0;
    if (usable && vi_.rest_state(q, &x0) == Status::Ok && x0.allFinite()) {
      ekf_.reset(x0);
      have_estimate_ = true;
      // The first estimate of a run is set to its first plausible sample (fused, with no
      // innovation to judge: nis NaN); every later start is a resync.
      meas_result_ = initialized_once_ ? MeasurementResult::Resynced : MeasurementResult::Fused;
      initialized_once_ = true;
    } else {
      meas_result_ = valid ? MeasurementResult::Rejected : MeasurementResult::Missing;
    }
  } else {
    meas_result_ = valid && !usable ? MeasurementResult::Rejected : ekf_.update(q, valid);
  }
  // Every resync counts, whether the estimate had been lost or the EKF gave up on its own.
  if (meas_result_ == MeasurementResult::Resynced) add_saturating(&counters_.estimator_resets, 1);
  if (meas_result_ == MeasurementResult::Missing) add_saturating(&counters_.missing_measurements, 1);
  if (meas_result_ == MeasurementResult::Rejected) add_saturating(&counters_.rejected_measurements, 1);
  if (have_estimate_ && !ekf_.x().allFinite()) {
    have_estimate_ = false;
    ++counters_.nonfinite_faults;
    return false;
  }
  return meas_result_ == MeasurementResult::Fused || meas_result_ == MeasurementResult::Resynced;
}

void ControlCore::leave_run(Mode mode, StopReason why) {
  if (mode_ == Mode::Run || mode == Mode::Estop) stop_reason_ = why;
  if (mode_ != Mode::Estop) mode_ = mode;
}

void ControlCore::reset() {
  mode_ = Mode::Idle;
  ref_.clear_stream();
}

CommandOut ControlCore::on_measurement(std::uint32_t tick, Real time, bool valid, const Config& q,
                                       std::uint64_t received_us) {
  last_measurement_us_ = received_us;
  // Ticks between the last measurement and this one never arrived (lost on the line).
  skipped_ = mode_ == Mode::Run && have_tick_ && tick > tick_ ? tick - tick_ - 1 : 0;
  have_tick_ = have_tick_ || mode_ == Mode::Run;
  tick_ = tick;
  // The reference runs on this clock: a time it cannot use keeps the expected one.
  const bool time_ok = std::isfinite(time) && time >= 0.0 && time <= kMaxTimeS;
  time_ = time_ok ? time : time_ + dt_;
  received_us_ = received_us;
  const bool measured_ok = valid && q.allFinite();
  const Input measured = actuators(q);
  if (mode_ != Mode::Run) return hold_command(tick, measured_ok ? measured : hold_, 0);

  if (skipped_ > 0) catch_up(skipped_);
  const bool observed = estimate(valid, q, time_ok);
  ticks_unobserved_ = observed ? 0 : ticks_unobserved_ + 1;  // at most unobserved_limit_ + 2
  if (ticks_unobserved_ > unobserved_limit_) {
    leave_run(Mode::Stop, StopReason::NoMeasurement);
    return hold_command(tick, hold_, kCmdSafe | kCmdFault);
  }
  if (!have_estimate_) return hold_command(tick, hold_, kCmdSafe);
  xhat_ = ekf_.x();

  const Input here = actuators(xhat_.head<kNq>());
  Input moving = Input::Zero();
  moving.head<kNk>() = xhat_.segment<kNk>(kKinematicVelocityIndex);
  const CommandOut cmd = make_command(tick, controller_input(tick, time_, xhat_), here,
                                      measured_ok ? &measured : nullptr, 0, &moving);
  if (cmd.flags & kCmdSafe) ++counters_.solver_failures;
  last_velocity_ = cmd.velocity;

  // Look one tick ahead with the input actually sent: the EKF's next prediction and
  // the start of the next RHC window are the same VI step.
  StepSolution w;
  MatA a;
  MatB b;
  const bool predicted = vi_.step(xhat_, cmd.target, &x_pred_, &w) == Status::Ok &&
                         vi_.linearize(xhat_, cmd.target, w, &a, &b) == Status::Ok;
  if (predicted && x_pred_.allFinite()) {
    ekf_.predict(x_pred_, a);
  } else {
    have_estimate_ = false;  // re-initialize from the next plausible measurement
    ++(predicted ? counters_.nonfinite_faults : counters_.vi_failures);
  }
  return cmd;
}

TelemetryOut ControlCore::finish_tick() {
  TelemetryOut tel;
  tel.tick = tick_;
  tel.estimate = xhat_;
  tel.measurement = meas_result_;
  tel.nis = meas_result_ == MeasurementResult::Fused ? ekf_.last_nis() : NAN;
  tel.budget_us = budget_us_;
  if (mode_ != Mode::Run || cfg_.controller != ControllerKind::Rhc) return tel;
  if (!have_estimate_) {
    tel.solve.status = SolveStatus::Failed;
    rhc_next_valid_ = false;
    rhc_.reset();
    return tel;
  }
  tel.solve = rhc_.solve(x_pred_, time_ + dt_, clock_, received_us_);
  rhc_next_valid_ = tel.solve.status != SolveStatus::Failed && rhc_.first_input().allFinite();
  if (rhc_next_valid_) {
    rhc_next_ = rhc_.first_input();
  } else {
    ++counters_.vi_failures;
  }
  return tel;
}

bool ControlCore::check_watchdog(std::uint64_t now_us, CommandOut* cmd) {
  if (mode_ != Mode::Run) return false;
  if (static_cast<Real>(now_us - last_measurement_us_) <= cfg_.watchdog_s * 1e6) return false;
  leave_run(Mode::Stop, StopReason::Watchdog);
  ++counters_.watchdog_trips;
  *cmd = hold_command(tick_, hold_, kCmdWatchdog);
  return true;
}

bool ControlCore::push_reference(Real t, const Output& y) {
  if (!(t >= 0.0 && t <= kMaxTimeS) || !(y.cwiseAbs().array() <= kWorkspaceM).all()) return false;
  bool dropped_needed = false;
  const bool ok = ref_.push(t, y, time_, &dropped_needed);
  if (dropped_needed) ++counters_.reference_overflow;
  return ok;
}

}  // namespace virhc
