/**
 * @file control_core.hpp
 * @brief The portable control core: (time, measurement) in, command out.
 *
 * Knows nothing of links, bytes or clocks beyond the ClockFn it is given. Per
 * tick in RUN: fuse the measurement (EKF), send the command for this tick at
 * once (RHC: computed during the previous tick for the window that starts now;
 * the other controllers compute theirs on the spot), predict the next state
 * with the VI, and then, in finish_tick(), optimize the window that starts at
 * the next tick within the budget. A solver failure degrades to a safe command
 * (hold the kinematic configuration: zero velocity), never to a garbage number.
 */
#pragma once

#include <array>
#include <cstdint>

#include "config.hpp"
#include "ekf.hpp"
#include "optimizer.hpp"
#include "reference.hpp"
#include "rhc.hpp"

namespace virhc {

enum class Mode : std::uint8_t { Idle = 0, Run = 1, Stop = 2, Estop = 3 };

/** @brief Command flags (COMMAND.flags). */
enum CommandFlags : std::uint8_t { kCmdClamped = 1, kCmdWatchdog = 2, kCmdSafe = 4 };

struct CommandOut {
  std::uint32_t tick = 0;
  Mode mode = Mode::Idle;
  std::uint8_t flags = 0;
  Input velocity = Input::Zero();  ///< (v_xr, v_r) [m/s]
  Input target = Input::Zero();    ///< (xr, r) expected at the next tick [m]
};

struct TelemetryOut {
  std::uint32_t tick = 0;
  State estimate = State::Zero();
  SolveReport solve;
  MeasurementResult measurement = MeasurementResult::Fused;
  std::uint32_t budget_us = 0;
};

struct StartReport {
  bool ok = false;
  SolveStatus status = SolveStatus::None;  ///< full horizon: how the plan's optimization ended
  int iterations = 0;
  double cost = 0.0;
  double dcost = 0.0;
  std::uint32_t compute_us = 0;
};

/** @brief Counters the core keeps (the link layer keeps its own). */
struct CoreCounters {
  std::uint32_t rejected_measurements = 0;
  std::uint32_t missing_measurements = 0;
  std::uint32_t watchdog_trips = 0;
  std::uint32_t vi_failures = 0;
  std::uint32_t solver_failures = 0;
  std::uint32_t reference_overflow = 0;
};

class ControlCore {
 public:
  explicit ControlCore(ClockFn clock) : clock_(clock), opt_(&vi_), rhc_(&opt_, &ref_) {}

  /** @brief Validate and store a configuration (the caller checks the mode). */
  bool configure(const ControllerConfig& c, ConfigError* err);
  bool configured() const { return configured_; }
  const ControllerConfig& config() const { return cfg_; }

  /** @brief Prepare the controller (LQR gain, full-horizon plan) and enter RUN. */
  StartReport start();
  void stop() { mode_ = Mode::Stop; }
  void estop() { mode_ = Mode::Estop; }
  void reset() { mode_ = Mode::Idle; }
  Mode mode() const { return mode_; }

  /** @brief Fuse a measurement and return this tick's command. */
  CommandOut on_measurement(std::uint32_t tick, double time, bool valid, const Config& q, std::uint64_t received_us);

  /** @brief Optimize for the next tick (RHC) and report; call after sending the command. */
  TelemetryOut finish_tick();

  /** @brief In RUN without measurements for watchdog_s: stop and return true with a zero command. */
  bool check_watchdog(std::uint64_t now_us, CommandOut* cmd);

  /** @brief Append a streamed reference point; false if refused (non-finite / not increasing). */
  bool push_reference(double t, double xm, double ym);

  const CoreCounters& counters() const { return counters_; }

 private:
  Input controller_input(std::uint32_t tick, double time, const State& xhat);
  CommandOut make_command(std::uint32_t tick, const Input& wanted, const State& xhat, std::uint8_t flags);
  Status compute_lqr_gain();
  StartReport plan_full_horizon();

  ClockFn clock_;
  ControllerConfig cfg_;
  bool configured_ = false;
  Mode mode_ = Mode::Idle;
  CraneVi vi_;
  Optimizer opt_;
  Reference ref_;
  RecedingHorizon rhc_;
  Ekf ekf_;
  CoreCounters counters_;
  double dt_ = 0.1;
  std::uint32_t budget_us_ = 0;

  // Per-tick state.
  bool first_tick_ = true;
  std::uint32_t tick_ = 0;
  double time_ = 0.0;
  std::uint64_t received_us_ = 0;
  std::uint64_t last_measurement_us_ = 0;
  State xhat_ = State::Zero();
  MeasurementResult meas_result_ = MeasurementResult::Fused;
  bool prediction_ok_ = false;
  State x_pred_ = State::Zero();
  bool rhc_next_valid_ = false;
  Input rhc_next_ = Input::Zero();

  // Controller data.
  Gain lqr_gain_ = Gain::Zero();
  int plan_n_ = 0;
  std::array<State, kMaxHorizon + 1> plan_x_{};
  std::array<Input, kMaxHorizon> plan_u_{};
  std::array<Gain, kMaxHorizon> plan_k_{};
};

}  // namespace virhc
