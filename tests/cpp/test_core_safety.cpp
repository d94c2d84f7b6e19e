// The control core's safety defects found by fuzzing, one test each (each failed on the
// code before the fix), and the invariants every command must satisfy.
#include <cmath>
#include <cstdint>

#include "check.hpp"
#include "closed_loop.hpp"
#include "config_message.hpp"

using namespace virhc;
using virhc_test::core;
using virhc_test::default_config;
using virhc_test::fake_clock;
using virhc_test::VirtualPlant;

namespace {

bool preempt_always() { return true; }

/** Configure and start @p cfg from IDLE; false if either is refused. */
bool start(const ControllerConfig& cfg) {
  ControlCore& c = core();
  c.set_preempt(nullptr);
  c.reset();
  ConfigError err;
  return c.configure(cfg, &err) && c.start().ok;
}

/** The invariants of every command: finite, within the limits, zero velocity outside RUN. */
bool command_safe(const CommandOut& cmd, const Limits& l) {
  if (!cmd.target.allFinite() || !cmd.velocity.allFinite()) return false;
  if ((cmd.target.array() < l.min.array()).any() || (cmd.target.array() > l.max.array()).any()) return false;
  if ((cmd.velocity.cwiseAbs().array() > l.speed.array()).any()) return false;
  return cmd.mode == Mode::Run || cmd.velocity.isZero();
}

Config configs(double xm, double ym, double xr, double r) {
  Config q;
  q << xm, ym, xr, r;
  return q;
}

}  // namespace

// D1: a tick >= 2^31 became a negative index into the plan (SIGSEGV on the host).
TEST(full_horizon_tick_past_2_to_the_31_holds_the_last_stage) {
  for (ControllerKind kind : {ControllerKind::FullFf, ControllerKind::FullFb}) {
    ControllerConfig cfg = default_config(kind, 10.0);
    cfg.duration_s = 2.0;
    CHECK(start(cfg));
    VirtualPlant plant(10.0);
    for (std::uint32_t tick : {0u, 0x80000000u, 0xFFFFFFFFu}) {
      const CommandOut cmd = core().on_measurement(tick, 0.0, true, plant.q(), fake_clock());
      core().finish_tick();
      CHECK(command_safe(cmd, cfg.limits));
      CHECK(!(cmd.flags & kCmdSafe));  // a plan stage, not the fallback
    }
  }
}

// D2: noise levels whose squares overflow made the EKF NaN and the command (nan, nan).
// The core refuses them by the schema's ranges (the generated check of the wire form).
TEST(noise_beyond_its_range_is_refused_and_names_the_field) {
  ControlCore& c = core();
  c.reset();
  ConfigError err;
  ControllerConfig cfg = default_config(ControllerKind::Lqr, 30.0);
  cfg.noise.proc_std[2] = 1.35e154;
  CHECK(!c.configure(cfg, &err) && err.field == field_id(ConfigureField::ProcStd));
  cfg = default_config(ControllerKind::Lqr, 30.0);
  cfg.noise.meas_std[0] = 1e200;
  CHECK(!c.configure(cfg, &err) && err.field == field_id(ConfigureField::MeasStd));
  cfg = default_config(ControllerKind::Rhc, 10.0);
  cfg.weights.q[0] = 1e300;
  CHECK(!c.configure(cfg, &err) && err.field == field_id(ConfigureField::QDiag));
  cfg = default_config(ControllerKind::Rhc, 1e9);  // a rate the wire would refuse
  CHECK(!c.configure(cfg, &err) && err.field == field_id(ConfigureField::RateHz));
  cfg = default_config(ControllerKind::Rhc, 10.0);
  cfg.controller = static_cast<ControllerKind>(7);
  CHECK(!c.configure(cfg, &err) && err.field == field_id(ConfigureField::Controller));
}

// A configuration goes to its wire form and back unchanged (the core validates the wire form).
TEST(config_message_round_trips) {
  ControllerConfig cfg = default_config(ControllerKind::FullFb, 20.0, 30);
  cfg.cold_start = true;
  cfg.streamed_reference = true;
  cfg.limits.speed[CRANE_IU_R] = 1.25;
  cfg.reference[CRANE_IR_TPER] = 7.5;
  cfg.noise.proc_std[5] = 0.125;
  const ControllerConfig back = from_message(to_message(cfg));
  CHECK(back.controller == cfg.controller && back.cold_start && back.streamed_reference);
  CHECK(back.horizon == cfg.horizon && back.rate_hz == cfg.rate_hz && back.watchdog_s == cfg.watchdog_s);
  CHECK(back.weights.q == cfg.weights.q && back.weights.r == cfg.weights.r && back.weights.p == cfg.weights.p);
  CHECK(back.limits.speed[CRANE_IU_R] == 1.25 && back.limits.min == cfg.limits.min && back.limits.max == cfg.limits.max);
  CHECK(back.reference[CRANE_IR_TPER] == 7.5 && back.reference == cfg.reference);
  CHECK(back.noise.meas_std == cfg.noise.meas_std && back.noise.proc_std == cfg.noise.proc_std);
}

// D3: an implausible first measurement became the estimate; the VI then failed from it,
// every later measurement was rejected, and limits were enforced against the frozen
// estimate while the robot was driven to xr = -30 m.
TEST(implausible_first_measurement_never_becomes_the_estimate) {
  ControllerConfig cfg = default_config(ControllerKind::Lqr, 30.0);
  CHECK(start(cfg));
  ControlCore& c = core();
  const CommandOut first = c.on_measurement(0, 0.0, true, configs(1e6, 0.0, 1e6, 1.0), fake_clock());
  c.finish_tick();
  CHECK(command_safe(first, cfg.limits) && (first.flags & kCmdSafe) && first.velocity.isZero());
  CHECK(c.counters().rejected_measurements >= 1);
  // The next plausible sample starts the estimate; the loop then tracks normally.
  VirtualPlant plant(30.0);
  for (int k = 1; k < 60; ++k) {
    const CommandOut cmd = c.on_measurement(static_cast<std::uint32_t>(k), k / 30.0, true, plant.q(), fake_clock());
    c.finish_tick();
    CHECK(command_safe(cmd, cfg.limits));
    if (k > 1) CHECK(!(cmd.flags & kCmdSafe));
    CHECK(plant.step(cmd.target));
  }
  CHECK(c.mode() == Mode::Run);
}

TEST(string_of_one_centimetre_is_implausible_and_cannot_lock_the_estimator) {
  ControllerConfig cfg = default_config(ControllerKind::Ik, 30.0);
  CHECK(start(cfg));
  ControlCore& c = core();
  VirtualPlant plant(30.0);
  CHECK(!(c.on_measurement(0, 0.0, true, plant.q(), fake_clock()).flags & kCmdSafe));
  const std::uint32_t rejected = c.counters().rejected_measurements;
  for (int k = 1; k <= 3; ++k) {  // three in-workspace samples with r = 0.01 once forced a resync
    const CommandOut cmd = c.on_measurement(static_cast<std::uint32_t>(k), k / 30.0, true, configs(0, 0.99, 0, 0.01), fake_clock());
    CHECK(command_safe(cmd, cfg.limits));
  }
  CHECK(c.counters().rejected_measurements == rejected + 3);
  const CommandOut cmd = c.on_measurement(4, 4 / 30.0, true, plant.q(), fake_clock());
  CHECK(c.finish_tick().measurement == MeasurementResult::Fused && !(cmd.flags & kCmdSafe));
}

TEST(no_usable_measurement_for_the_watchdog_time_stops_the_run_with_a_reason) {
  ControllerConfig cfg = default_config(ControllerKind::Lqr, 10.0);
  cfg.watchdog_s = 0.5;  // 5 ticks
  CHECK(start(cfg));
  ControlCore& c = core();
  VirtualPlant plant(10.0);
  c.on_measurement(0, 0.0, true, plant.q(), fake_clock());
  int k = 1;
  for (; k <= 5; ++k) {
    const CommandOut cmd = c.on_measurement(static_cast<std::uint32_t>(k), k * 0.1, true, configs(0, 0, 9, 1), fake_clock());
    CHECK(command_safe(cmd, cfg.limits) && cmd.mode == Mode::Run);
  }
  const CommandOut last = c.on_measurement(static_cast<std::uint32_t>(k), k * 0.1, true, configs(0, 0, 9, 1), fake_clock());
  CHECK(last.mode == Mode::Stop && (last.flags & kCmdFault) && last.velocity.isZero());
  CHECK(c.mode() == Mode::Stop && c.stop_reason() == StopReason::NoMeasurement);
}

TEST(lost_prediction_reinitializes_from_the_next_plausible_measurement) {
  ControllerConfig cfg = default_config(ControllerKind::Lqr, 30.0);
  cfg.limits.min[CRANE_IU_R] = 0.005;  // so that a 1 cm string is plausible and reaches the filter
  CHECK(start(cfg));
  ControlCore& c = core();
  VirtualPlant plant(30.0);
  c.on_measurement(0, 0.0, true, plant.q(), fake_clock());
  // Three samples of a 1 cm string force a resync; the VI has no step from there, so the
  // prediction is lost (before the fix every later measurement was rejected for ever).
  for (int k = 1; k <= 3; ++k)
    c.on_measurement(static_cast<std::uint32_t>(k), k / 30.0, true, configs(0, 0.99, 0, 0.01), fake_clock());
  CHECK(c.counters().vi_failures + c.counters().nonfinite_faults >= 1);
  const CommandOut lost = c.on_measurement(4, 4 / 30.0, false, plant.q(), fake_clock());
  CHECK(command_safe(lost, cfg.limits) && (lost.flags & kCmdSafe));
  const std::uint32_t resets = c.counters().estimator_resets;
  const CommandOut back = c.on_measurement(5, 5 / 30.0, true, plant.q(), fake_clock());
  CHECK(c.finish_tick().measurement == MeasurementResult::Resynced);
  CHECK(c.counters().estimator_resets == resets + 1 && !(back.flags & kCmdSafe));
  CHECK((c.finish_tick().estimate.head<kNq>() - plant.q()).cwiseAbs().maxCoeff() < 1e-12);
  CHECK(c.mode() == Mode::Run);
}

TEST(commands_never_drive_further_out_of_a_limit_by_estimate_or_measurement) {
  ControllerConfig cfg = default_config(ControllerKind::Ik, 10.0);
  CHECK(start(cfg));
  ControlCore& c = core();
  VirtualPlant plant(10.0);
  c.on_measurement(0, 0.0, true, plant.q(), fake_clock());
  c.finish_tick();
  // The sensor now says the robot is past its rail (1.2 m > 1 m) while the estimate
  // lags: nothing may push it further out, and the target stays on the rail.
  for (int k = 1; k < 6; ++k) {
    const CommandOut cmd = c.on_measurement(static_cast<std::uint32_t>(k), 2.5, true, configs(1.2, 0.0, 1.2, 1.0), fake_clock());
    c.finish_tick();
    CHECK(command_safe(cmd, cfg.limits));
    CHECK(cmd.velocity[0] <= 0.0);
  }
}

// D4: streamed points outlived their run; a second run from t = 0 was refused.
TEST(a_new_configuration_or_reset_forgets_the_streamed_points) {
  ControlCore& c = core();
  ConfigError err;
  ControllerConfig cfg = default_config(ControllerKind::Ik, 10.0);
  cfg.streamed_reference = true;
  for (int run = 0; run < 2; ++run) {
    CHECK(c.configure(cfg, &err));
    for (int i = 0; i < 20; ++i) CHECK(c.push_reference(0.1 * i, Output(0.01 * i, 0.0)));
    c.stop();
  }
  c.reset();
  CHECK(c.push_reference(0.0, Output(0.0, 0.0)));
}

// D5: refilling the ring in a long run is its normal use, not an overflow.
TEST(reusing_the_reference_ring_is_not_an_overflow) {
  ControllerConfig cfg = default_config(ControllerKind::Ik, 10.0);
  cfg.streamed_reference = true;
  cfg.duration_s = 3600.0;
  CHECK(start(cfg));
  ControlCore& c = core();
  VirtualPlant plant(10.0);
  const std::uint32_t before = c.counters().reference_overflow;
  int pushed = 0;
  for (int k = 0; k < 2000; ++k) {
    const double t = k * 0.1;
    for (; pushed * 0.05 <= t + 2.0; ++pushed) CHECK(c.push_reference(pushed * 0.05, Output(0.0, 0.0)));
    c.on_measurement(static_cast<std::uint32_t>(k), t, true, plant.q(), fake_clock());
    c.finish_tick();
  }
  CHECK(pushed > 2 * kMaxStreamPoints);
  CHECK(c.counters().reference_overflow == before);
  // Points the reference still needs, pushed too far ahead, are an overflow.
  for (int i = 0; i < kMaxStreamPoints + 10; ++i) c.push_reference(1000.0 + i, Output(0.0, 0.0));
  CHECK(c.counters().reference_overflow > before);
}

// D6: values accepted although they cannot work.
TEST(meaningless_values_are_refused_naming_the_field) {
  ControlCore& c = core();
  c.reset();
  ConfigError err;
  ControllerConfig cfg = default_config(ControllerKind::Ik, 10.0);
  cfg.watchdog_s = 1e300;
  CHECK(!c.configure(cfg, &err) && err.field == field_id(ConfigureField::WatchdogS));
  cfg.watchdog_s = 20.0;  // longer than the 10 s run
  CHECK(!c.configure(cfg, &err) && err.field == field_id(ConfigureField::WatchdogS));
  cfg.watchdog_s = 0.05;  // shorter than a period
  CHECK(!c.configure(cfg, &err) && err.field == field_id(ConfigureField::WatchdogS));
  cfg = default_config(ControllerKind::Ik, 10.0);
  cfg.limits.min[CRANE_IU_XR] = 2.0;  // inverted
  CHECK(!c.configure(cfg, &err) && err.field == field_id(ConfigureField::Limits));
  cfg = default_config(ControllerKind::Ik, 10.0);
  cfg.reference[CRANE_IR_R0] = 3.0;  // the path starts outside the string limits
  CHECK(!c.configure(cfg, &err) && err.field == field_id(ConfigureField::Reference));
  // RHC at 1 Hz: no window has a VI solution, so START is refused and names the rate.
  cfg = default_config(ControllerKind::Rhc, 1.0);
  cfg.watchdog_s = 2.0;
  CHECK(c.configure(cfg, &err));
  const StartReport sr = c.start();
  CHECK(!sr.ok && sr.field == field_id(ConfigureField::RateHz) && c.mode() != Mode::Run);
  CHECK(!c.push_reference(0.0, Output(1e300, 0.0)));
  CHECK(!c.push_reference(NAN, Output(0.0, 0.0)));
  CHECK(!c.push_reference(-1.0, Output(0.0, 0.0)));
}

TEST(outside_run_every_command_is_zero_velocity_and_within_the_limits) {
  ControlCore& c = core();
  c.reset();
  ConfigError err;
  ControllerConfig cfg = default_config(ControllerKind::Lqr, 10.0);
  CHECK(c.configure(cfg, &err));
  for (const Config& q : {configs(0, 0, 1e308, -1e308), configs(NAN, 0, INFINITY, 1), configs(0, 0, 0.5, 1.0)}) {
    const CommandOut cmd = c.on_measurement(7, 0.0, true, q, fake_clock());
    CHECK(command_safe(cmd, cfg.limits) && cmd.velocity.isZero() && cmd.mode == Mode::Idle);
  }
}

TEST(estop_preempts_a_capacity_size_plan_at_start) {
  ControlCore& c = core();
  c.reset();
  ConfigError err;
  ControllerConfig cfg = default_config(ControllerKind::FullFb, 32.0);
  cfg.duration_s = 10.0;  // 320 steps: the whole capacity
  CHECK(c.configure(cfg, &err));
  c.set_preempt(&preempt_always);
  const StartReport sr = c.start();
  c.set_preempt(nullptr);
  CHECK(!sr.ok && sr.preempted && sr.iterations <= 1);
  CHECK(c.mode() != Mode::Run);
}

TEST(estop_preempts_the_first_rhc_window_at_start) {
  ControlCore& c = core();
  c.reset();
  ConfigError err;
  CHECK(c.configure(default_config(ControllerKind::Rhc, 10.0, 40), &err));
  c.set_preempt(&preempt_always);
  const StartReport sr = c.start();
  c.set_preempt(nullptr);
  CHECK(!sr.ok && sr.preempted && c.mode() != Mode::Run);
}

TEST(estop_preempts_an_rhc_solve_and_the_iterate_stays_valid) {
  ControllerConfig cfg = default_config(ControllerKind::Rhc, 10.0, 40);
  CHECK(start(cfg));
  ControlCore& c = core();
  VirtualPlant plant(10.0);
  c.on_measurement(0, 0.0, true, plant.q(), fake_clock());
  c.set_preempt(&preempt_always);
  const TelemetryOut tel = c.finish_tick();
  c.set_preempt(nullptr);
  CHECK(tel.solve.status == SolveStatus::Budget || tel.solve.status == SolveStatus::Failed);
  CHECK(tel.solve.iterations <= 1);
  const CommandOut cmd = c.on_measurement(1, 0.1, true, plant.q(), fake_clock());
  CHECK(command_safe(cmd, cfg.limits));
}

// Lost MEASUREMENT frames: the prediction is carried over the ticks that never came
// (before, measurement k+1 was fused into the prediction made for tick k).
TEST(lost_ticks_are_missing_measurements_and_the_prediction_catches_up) {
  for (ControllerKind kind : {ControllerKind::Lqr, ControllerKind::Rhc}) {
    ControllerConfig cfg = default_config(kind, 30.0);
    CHECK(start(cfg));
    ControlCore& c = core();
    VirtualPlant plant(30.0);
    Input velocity = Input::Zero();
    double worst = 0.0;
    for (int k = 0; k < 150; ++k) {
      const bool lost = k % 5 == 2 || k % 7 == 3;  // about a third of the frames
      if (!lost) {
        const std::uint32_t missing = c.counters().missing_measurements;
        const CommandOut cmd = c.on_measurement(static_cast<std::uint32_t>(k), k / 30.0, true, plant.q(), fake_clock());
        const TelemetryOut tel = c.finish_tick();
        CHECK(command_safe(cmd, cfg.limits) && !(cmd.flags & kCmdSafe));
        if (k > 0) CHECK(tel.measurement == MeasurementResult::Fused);
        // Every tick is accounted for: lost ones are missing measurements.
        const int gap = k >= 1 && (((k - 1) % 5 == 2 || (k - 1) % 7 == 3)) ? 1 + (((k - 2) % 5 == 2 || (k - 2) % 7 == 3) ? 1 : 0) : 0;
        CHECK(c.counters().missing_measurements == missing + static_cast<std::uint32_t>(gap));
        worst = std::fmax(worst, (tel.estimate.head<kNq>() - plant.q()).cwiseAbs().maxCoeff());
        velocity = cmd.velocity;
      }
      // The plant keeps the last velocity when no command came.
      CHECK(plant.step(plant.q().segment<kNu>(kNd) + velocity / 30.0));
    }
    CHECK(worst < 1e-6);  // the VI plant is the model: the estimate follows it exactly
  }
}

VIRHC_TEST_MAIN
