/**
 * @file closed_loop.hpp
 * @brief A minimal in-process closed loop for the C++ tests: the control core
 * against the crane VI itself as plant (no link, a fake clock).
 */
#pragma once

#include <cstdint>

#include "control_core.hpp"

namespace virhc_test {

/** @brief A fake monotonic clock the test advances by hand. */
inline std::uint64_t& fake_now() {
  static std::uint64_t now = 1000;
  return now;
}
inline std::uint64_t fake_clock() { return fake_now() += 1; }  // every read costs 1 us

/** @brief The one control core of a test binary (static storage: it holds the optimizer's arrays). */
inline virhc::ControlCore& core() {
  static virhc::ControlCore c(&fake_clock);
  return c;
}

inline virhc::ControllerConfig default_config(virhc::ControllerKind kind, double rate, int horizon = 15) {
  virhc::ControllerConfig c;
  c.controller = kind;
  c.rate_hz = rate;
  c.horizon = horizon;
  c.weights.q << 100, 100, 0.1, 0.1, 0.01, 0.01, 0.1, 0.1;  // virhc/host/settings.py Q_DIAG
  c.weights.r << 0.1, 0.1;
  c.weights.p = c.weights.q;
  return c;
}

/** @brief The plant: the VI at the controller's step, starting at rest where the reference starts. */
struct VirtualPlant {
  virhc::ModelVi vi;
  virhc::State x;
  explicit VirtualPlant(double rate) {
    virhc::Params prm = virhc::default_params();
    prm[CRANE_PRM_DT] = 1.0 / rate;
    vi.set_params(prm);
    virhc::Config q0;
    q0 << 0.0, 0.0, 0.0, 1.0;
    vi.rest_state(q0, &x);
  }
  bool step(const virhc::Input& target) {
    virhc::State next;
    virhc::StepSolution w;
    if (vi.step(x, target, &next, &w) != virhc::Status::Ok) return false;
    x = next;
    return true;
  }
  virhc::Config q() const { return x.head<virhc::kNq>(); }
};

}  // namespace virhc_test
