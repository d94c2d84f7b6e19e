/**
 * @file core_loop_binding.cpp
 * @brief core_loop: the control core in closed loop with the VI as plant, on the C++ tests'
 * fake clock (tests/cpp/closed_loop.hpp), input barriers on or off at run time.
 *
 * The closed loop's plant and defaults are the crane's (its start configuration and weights),
 * so only a crane build has it.
 */
#include <cmath>
#include <string>

#include <nanobind/stl/string.h>

#include "arrays.hpp"
#include "closed_loop.hpp"
#include "core_binding.hpp"

namespace virhc_py {

using namespace virhc;

namespace {

nb::dict core_loop(int kind, double rate, int ticks, bool barriers, const In& speeda, double eps_start,
                   double eps_final, double margin) {
  Input speed;
  take(speeda, speed.data(), kNu, "speed");
  BarrierSettings bs;
  bs.eps_start = eps_start;
  bs.eps_final = eps_final;
  bs.margin = margin;
  ControllerConfig cfg = virhc_test::default_config(static_cast<ControllerKind>(kind), rate);
  cfg.limits.speed = speed;
  ControlCore& c = virhc_test::core();
  c.reset();
  bs.enabled = barriers;
  c.set_barrier(bs);
  nb::dict out;
  ConfigError err;
  if (!c.configure(cfg, &err)) {
    out["refused"] = std::string(err.message);
    return out;
  }
  const std::uint32_t before = c.counters().clamped_commands;
  if (!c.start().ok) {
    out["refused"] = std::string("start failed");
    return out;
  }
  virhc_test::VirtualPlant plant(rate);
  static ModelVi vi;
  Params prm = default_params();
  prm[0] = 1.0 / rate;
  vi.set_params(prm);
  vi.set_servo_tau(Input::Zero());
  static Reference ref(&vi);
  ref.set_builtin(cfg.reference);
  const double dt = 1.0 / rate;
  int clamped = 0, failed = 0;
  double max_speed = 0.0, sq = 0.0;
  for (int k = 0; k < ticks; ++k) {
    const double t = k * dt;
    const CommandOut cmd = c.on_measurement(static_cast<std::uint32_t>(k), t, true, plant.q(),
                                            virhc_test::fake_clock());
    const TelemetryOut tel = c.finish_tick();
    clamped += (cmd.flags & kCmdClamped) != 0;
    failed += tel.solve.status == SolveStatus::Failed;
    max_speed = std::fmax(max_speed, cmd.velocity.cwiseAbs().maxCoeff());
    if (!plant.step(cmd.target)) break;
    sq += (plant.q().head<kNd>() - ref.configs(t + dt).head<kNd>()).squaredNorm();
  }
  out["clamped_flags"] = clamped;
  out["counter"] = c.counters().clamped_commands - before;
  out["max_speed"] = max_speed;
  out["failed"] = failed;
  out["rms"] = std::sqrt(sq / ticks);
  return out;
}

}  // namespace

void bind_core_loop(nb::module_& m) {
  m.def("core_loop", &core_loop, nb::arg("controller"), nb::arg("rate"), nb::arg("ticks"), nb::arg("barriers"),
        nb::arg("speed"), nb::arg("eps_start") = 1e-2, nb::arg("eps_final") = 1e-4, nb::arg("margin") = 0.02,
        "core_loop(controller, rate, ticks, barriers, speed, eps_start, eps_final, margin) -> {clamped_flags, "
        "counter, max_speed, failed, rms} (or {refused}): the control core against the VI as plant, fake clock");
}

}  // namespace virhc_py
