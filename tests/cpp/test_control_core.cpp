// The control core in a closed loop with the VI as plant: every controller runs,
// commands stay finite and within limits, the anytime property holds.
#include <cmath>

#include "check.hpp"
#include "closed_loop.hpp"

using namespace virhc;
using virhc_test::core;
using virhc_test::default_config;
using virhc_test::fake_clock;
using virhc_test::VirtualPlant;

namespace {

struct RunResult {
  double rms_error = 0.0;
  int converged = 0, budget = 0, failed = 0, max_iterations = 0;
  bool commands_ok = true;
};

RunResult run(const ControllerConfig& cfg, int ticks) {
  ControlCore& c = core();
  c.reset();
  ConfigError err;
  RunResult res;
  if (!c.configure(cfg, &err)) {
    std::printf("  configure refused: %s\n", err.message);
    res.commands_ok = false;
    return res;
  }
  const StartReport sr = c.start();
  CHECK(sr.ok);
  VirtualPlant plant(cfg.rate_hz);
  Params prm = default_params();
  prm[0] = 1.0 / cfg.rate_hz;
  static ModelVi vi;
  vi.set_params(prm);
  static Reference ref(&vi);
  ref.set_builtin(cfg.reference);
  const double dt = 1.0 / cfg.rate_hz;
  double sq = 0.0;
  for (int k = 0; k < ticks; ++k) {
    const double t = k * dt;
    const CommandOut cmd = c.on_measurement(static_cast<std::uint32_t>(k), t, true, plant.q(), fake_clock());
    const TelemetryOut tel = c.finish_tick();
    const Limits& l = cfg.limits;
    if (!cmd.target.allFinite() || !cmd.velocity.allFinite() || cmd.target[0] < l.min[0] - 1e-12 ||
        cmd.target[0] > l.max[0] + 1e-12 || std::fabs(cmd.velocity[0]) > l.speed[0] + 1e-12)
      res.commands_ok = false;
    res.converged += tel.solve.status == SolveStatus::Converged;
    res.budget += tel.solve.status == SolveStatus::Budget;
    res.failed += tel.solve.status == SolveStatus::Failed;
    if (tel.solve.iterations > res.max_iterations) res.max_iterations = tel.solve.iterations;
    if (!plant.step(cmd.target)) {
      res.commands_ok = false;
      break;
    }
    const Config qr = ref.configs(t + dt);
    sq += (plant.q().head<2>() - qr.head<2>()).squaredNorm();
  }
  res.rms_error = std::sqrt(sq / ticks);
  return res;
}

}  // namespace

TEST(every_controller_runs_the_superellipse) {
  const ControllerKind kinds[] = {ControllerKind::Ik, ControllerKind::Lqr, ControllerKind::Rhc,
                                  ControllerKind::FullFf, ControllerKind::FullFb};
  double rms[5];
  for (int i = 0; i < 5; ++i) {
    const RunResult r = run(default_config(kinds[i], 10.0), 100);
    CHECK(r.commands_ok);
    rms[i] = r.rms_error;
    std::printf("  controller %d: rms payload error %.4f m\n", i, r.rms_error);
  }
  // On its own model the optimizing controllers must beat open-loop inverse kinematics.
  CHECK(rms[2] < 0.5 * rms[0]);
  CHECK(rms[4] < 0.5 * rms[0]);
}

TEST(generous_budget_converges_every_rhc_window) {
  ControllerConfig cfg = default_config(ControllerKind::Rhc, 10.0);
  cfg.budget_us = 90000;  // the fake clock advances 1 us per read: plenty
  const RunResult r = run(cfg, 100);
  CHECK(r.commands_ok);
  CHECK(r.converged == 100);
  CHECK(r.max_iterations <= 12);
}

TEST(one_iteration_budget_still_gives_valid_commands) {
  ControllerConfig cfg = default_config(ControllerKind::Rhc, 10.0);
  cfg.max_iterations = 1;
  const RunResult r = run(cfg, 100);
  CHECK(r.commands_ok);
  CHECK(r.failed == 0);
  CHECK(r.max_iterations == 1);
  CHECK(r.budget > 50);  // mostly stopped by the cap, not converged
  CHECK(r.rms_error < 0.1);
}

TEST(configure_refuses_bad_values_naming_the_field) {
  ControlCore& c = core();
  ConfigError err;
  ControllerConfig cfg = default_config(ControllerKind::Rhc, 10.0);
  cfg.horizon = kMaxHorizon + 1;
  CHECK(!c.configure(cfg, &err) && err.field == field_id(ConfigureField::Horizon) && err.over_capacity);
  cfg = default_config(ControllerKind::Rhc, -3.0);
  CHECK(!c.configure(cfg, &err) && err.field == field_id(ConfigureField::RateHz) && !err.over_capacity);
  cfg = default_config(ControllerKind::Rhc, 10.0);
  cfg.weights.r[1] = NAN;
  CHECK(!c.configure(cfg, &err) && err.field == field_id(ConfigureField::RDiag));
  cfg = default_config(ControllerKind::FullFb, 30.0);
  cfg.duration_s = 20.0;  // 600 steps
  CHECK(!c.configure(cfg, &err) && err.field == field_id(ConfigureField::DurationS) && err.over_capacity);
}

TEST(nan_measurement_is_rejected_and_counted) {
  ControlCore& c = core();
  c.reset();
  ConfigError err;
  CHECK(c.configure(default_config(ControllerKind::Lqr, 10.0), &err));
  CHECK(c.start().ok);
  VirtualPlant plant(10.0);
  c.on_measurement(0, 0.0, true, plant.q(), fake_clock());
  c.finish_tick();
  const std::uint32_t before = c.counters().rejected_measurements;
  Config bad = plant.q();
  bad[1] = NAN;
  const CommandOut cmd = c.on_measurement(1, 0.1, true, bad, fake_clock());
  const TelemetryOut tel = c.finish_tick();
  CHECK(c.counters().rejected_measurements == before + 1);
  CHECK(tel.measurement == MeasurementResult::Rejected);
  CHECK(cmd.target.allFinite() && tel.estimate.allFinite());
  const std::uint32_t missing = c.counters().missing_measurements;
  c.on_measurement(2, 0.2, false, plant.q(), fake_clock());
  CHECK(c.finish_tick().measurement == MeasurementResult::Missing);
  CHECK(c.counters().missing_measurements == missing + 1);
}

TEST(watchdog_stops_with_zero_velocity) {
  ControlCore& c = core();
  c.reset();
  ConfigError err;
  ControllerConfig cfg = default_config(ControllerKind::Ik, 10.0);
  cfg.watchdog_s = 0.5;
  CHECK(c.configure(cfg, &err));
  CHECK(c.start().ok);
  VirtualPlant plant(10.0);
  const std::uint64_t t0 = fake_clock();
  c.on_measurement(0, 0.0, true, plant.q(), t0);
  CommandOut cmd;
  CHECK(!c.check_watchdog(t0 + 400000, &cmd));
  CHECK(c.check_watchdog(t0 + 600000, &cmd));
  CHECK(cmd.velocity.isZero() && (cmd.flags & kCmdWatchdog) && c.mode() == Mode::Stop);
}

TEST(ekf_resyncs_after_consistent_disagreement_instead_of_locking_out) {
  Ekf ekf;
  State x0 = State::Zero();
  x0[CRANE_IX_R] = 1.0;
  ekf.reset(x0);
  Config z;
  z << 0.5, 0.0, 0.5, 1.0;  // 0.5 m from the prediction: beyond the 0.25 m gate
  CHECK(ekf.update(z, true) == MeasurementResult::Rejected);
  CHECK(ekf.update(z, true) == MeasurementResult::Rejected);
  CHECK(ekf.update(z, true) == MeasurementResult::Resynced);
  CHECK((ekf.x().head<kNq>() - z).cwiseAbs().maxCoeff() < 1e-15);
  // A NaN is never taken, however often it comes, and does not count as disagreement.
  Config bad = z;
  bad[0] = NAN;
  for (int i = 0; i < 5; ++i) CHECK(ekf.update(bad, true) == MeasurementResult::Rejected);
  CHECK(ekf.update(z, true) == MeasurementResult::Fused);
}

VIRHC_TEST_MAIN
