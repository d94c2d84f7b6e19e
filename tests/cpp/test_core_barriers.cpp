// The control core against the VI as plant with tight speed limits: without the barriers the
// final clamp acts and each action is counted; with them RHC plans within the limits, so the
// clamp never acts, no window fails, and the payload still tracks.
#include <cmath>

#include "check.hpp"
#include "closed_loop.hpp"

using namespace virhc;
using virhc_test::core;
using virhc_test::default_config;
using virhc_test::fake_clock;
using virhc_test::VirtualPlant;

namespace {

struct LoopResult {
  int clamped_flags = 0, failed = 0;
  std::uint32_t counted = 0;
  double max_speed = 0.0, rms = 0.0;
  bool refused = false;
};

LoopResult run(double rate, bool barriers, const Input& speed) {
  BarrierSettings bs;
  bs.eps_start = 1e-2;
  bs.eps_final = 1e-4;
  bs.margin = 0.02;
  bs.enabled = barriers;
  ControllerConfig cfg = default_config(ControllerKind::Rhc, rate);
  cfg.limits.speed = speed;
  ControlCore& c = core();
  c.reset();
  c.set_barrier(bs);
  LoopResult out;
  ConfigError err;
  if (!c.configure(cfg, &err) || !c.start().ok) {
    out.refused = true;
    return out;
  }
  const std::uint32_t before = c.counters().clamped_commands;
  VirtualPlant plant(rate);
  static ModelVi vi;
  Params prm = default_params();
  prm[0] = 1.0 / rate;
  vi.set_params(prm);
  static Reference ref(&vi);
  ref.set_builtin(cfg.reference);
  const double dt = 1.0 / rate;
  const int ticks = static_cast<int>(10 * rate);
  double sq = 0.0;
  for (int k = 0; k < ticks; ++k) {
    const double t = k * dt;
    const CommandOut cmd = c.on_measurement(static_cast<std::uint32_t>(k), t, true, plant.q(), fake_clock());
    const TelemetryOut tel = c.finish_tick();
    out.clamped_flags += (cmd.flags & kCmdClamped) != 0;
    out.failed += tel.solve.status == SolveStatus::Failed;
    out.max_speed = std::fmax(out.max_speed, cmd.velocity.cwiseAbs().maxCoeff());
    if (!plant.step(cmd.target)) break;
    sq += (plant.q().head<kNd>() - ref.configs(t + dt).head<kNd>()).squaredNorm();
  }
  out.counted = c.counters().clamped_commands - before;
  out.rms = std::sqrt(sq / ticks);
  return out;
}

void check_case(double rate, double speed_xr, double speed_r) {
  Input speed;
  speed << speed_xr, speed_r;
  const LoopResult off = run(rate, false, speed);
  const LoopResult on = run(rate, true, speed);
  CHECK(!off.refused && !on.refused);
  CHECK(off.clamped_flags > 0 && off.counted == static_cast<std::uint32_t>(off.clamped_flags));
  CHECK(on.clamped_flags == 0 && on.counted == 0 && on.failed == 0);
  CHECK(on.max_speed <= std::fmax(speed_xr, speed_r));
  CHECK(on.rms < 0.015);  // metres: still tracking (1.2 to 1.3 cm here; 0.8 to 1.4 cm without bounds)
}

}  // namespace

TEST(rhc_with_barriers_never_needs_the_clamp_at_30_hz) { check_case(30, 3.0, 2.0); }
TEST(rhc_with_barriers_never_needs_the_clamp_under_tight_limits_at_30_hz) { check_case(30, 1.5, 1.5); }
TEST(rhc_with_barriers_never_needs_the_clamp_under_tight_limits_at_10_hz) { check_case(10, 1.5, 1.5); }

VIRHC_TEST_MAIN
