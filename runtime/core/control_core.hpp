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
 *
 * Safety invariants, whatever arrives: every command is finite, its target lies
 * within the configured position limits, its velocity within the speed limits and
 * never further out of a limit for the estimate or the measurement; outside RUN
 * the velocity is zero. The estimator cannot freeze: without an estimate (lost
 * prediction, non-finite state) it re-initializes from the next plausible
 * measurement, and after watchdog_s of ticks without a usable measurement the run
 * stops with a reason (StopReason).
 */
#pragma once

#include <array>
#include <cstdint>

#include "config.hpp"
#include "controller_set.hpp"
#include "ekf.hpp"
#include "optimizer.hpp"
#include "reference.hpp"
#include "rhc.hpp"

namespace virhc {

// The codes the core reports are the protocol's (generated from its schema), so a mode,
// a flag or a stop reason means the same inside and on the wire.
using proto::Mode;
using proto::StopReason;
using proto::kCmdClamped;
using proto::kCmdFault;
using proto::kCmdSafe;
using proto::kCmdWatchdog;

struct CommandOut {
  std::uint32_t tick = 0;
  Mode mode = Mode::Idle;
  std::uint8_t flags = 0;
  Input velocity = Input::Zero();  ///< input velocities (a force input: its rate) [input units/s]
  Input target = Input::Zero();    ///< inputs at the next tick (a force input: applied until then) [input units]
};

struct TelemetryOut {
  std::uint32_t tick = 0;
  State estimate = State::Zero();
  SolveReport solve;
  MeasurementResult measurement = MeasurementResult::Fused;
  Real nis = NAN;  ///< Ekf::last_nis() of this tick's measurement (NaN: none fused by the filter's update)
  std::uint32_t budget_us = 0;
};

struct StartReport {
  bool ok = false;
  bool preempted = false;              ///< an ESTOP stopped the preparation
  std::uint8_t field = kFieldNone;     ///< the CONFIGURE field that makes START impossible
  const char* message = "controller preparation failed";
  SolveStatus status = SolveStatus::None;  ///< full horizon: how the plan's optimization ended
  int iterations = 0;
  Real cost = 0.0;
  Real dcost = 0.0;
  std::uint32_t compute_us = 0;
};

/** @brief Counters the core keeps (the link layer keeps its own). */
struct CoreCounters {
  std::uint32_t rejected_measurements = 0;
  std::uint32_t missing_measurements = 0;
  std::uint32_t watchdog_trips = 0;
  std::uint32_t vi_failures = 0;
  std::uint32_t solver_failures = 0;
  std::uint32_t reference_overflow = 0;  ///< streamed points dropped while still needed
  std::uint32_t estimator_resets = 0;    ///< estimates re-initialized after being lost
  std::uint32_t nonfinite_faults = 0;    ///< non-finite estimate or prediction caught
  std::uint32_t clamped_commands = 0;    ///< commands the final clamp changed (kCmdClamped; safe holds not counted)
};

class ControlCore {
 public:
  explicit ControlCore(ClockFn clock) : clock_(clock), opt_(&vi_), ref_(&vi_), rhc_(&opt_, &ref_) {}

  /** @brief Consulted inside long computations (START, the optimizer): stop them at once. */
  void set_preempt(PreemptFn f) { opt_.set_preempt(f); }

  /** @brief Validate and store a configuration (the caller checks the mode). */
  bool configure(const ControllerConfig& c, ConfigError* err);
  bool configured() const { return configured_; }
  const ControllerConfig& config() const { return cfg_; }

  /** @brief Prepare the controller (LQR gain, full-horizon plan) and enter RUN. */
  StartReport start();
  void stop() { leave_run(Mode::Stop, StopReason::Stop); }
  void estop() { leave_run(Mode::Estop, StopReason::Estop); }
  /** @brief Back to IDLE; streamed reference points are forgotten. */
  void reset();
  Mode mode() const { return mode_; }
  StopReason stop_reason() const { return stop_reason_; }

  /** @brief Fuse a measurement and return this tick's command. */
  CommandOut on_measurement(std::uint32_t tick, Real time, bool valid, const Config& q, std::uint64_t received_us);

  /** @brief Optimize for the next tick (RHC) and report; call after sending the command. */
  TelemetryOut finish_tick();

  /** @brief In RUN without measurements for watchdog_s: stop and return true with a zero command. */
  bool check_watchdog(std::uint64_t now_us, CommandOut* cmd);

  /** @brief Append a streamed reference point; false if refused (outside the workspace / not increasing). */
  bool push_reference(Real t, const Output& y);

  const CoreCounters& counters() const { return counters_; }

  /**
   * @brief RHC's input bounds (CONFIGURE-free: the default is the build's, input_barrier.hpp);
   * they take effect at the next START, with the configured position and speed limits.
   */
  void set_barrier(const BarrierSettings& s) { barrier_ = s; }
  const BarrierSettings& barrier() const { return barrier_; }

 private:
  Input controller_input(std::uint32_t tick, Real time, const State& xhat);
  /**
   * @brief The command for @p wanted from @p here, kept within every limit (see the file
   * comment); with the actuators' estimated velocities @p moving, also within accel_max.
   */
  CommandOut make_command(std::uint32_t tick, const Input& wanted, const Input& here, const Input* measured,
                          std::uint8_t flags, const Input* moving = nullptr);
  /** @brief Zero velocity, holding @p at (clamped to the limits). */
  CommandOut hold_command(std::uint32_t tick, const Input& at, std::uint8_t flags);
  bool plausible(const Config& q) const;
  /** @brief Where the actuators are: the kinematic inputs at @p q, the forces last commanded. */
  Input actuators(const Config& q) const {
    Input u = hold_;
    u.head<kNk>() = q.tail<kNk>();
    return u;
  }
  /** @brief Carry the estimate over @p skipped ticks the host never sent (the plant kept moving). */
  void catch_up(std::uint32_t skipped);
  /** @brief Update the estimate from this measurement; returns whether it was usable. */
  bool estimate(bool valid, const Config& q, bool time_ok);
  void leave_run(Mode mode, StopReason why);
  /** @brief The LQR gain about rest where the reference starts (and its cost-to-go, if asked). */
  Status compute_lqr_gain(MatA* cost_to_go = nullptr);
  // The full-horizon controllers (full_horizon.cpp, built only when kFullHorizonBuilt).
  StartReport plan_full_horizon();
  Input plan_input(std::uint32_t tick, const State& xhat) const;
  StartReport start_rhc(const State& x0);

  ClockFn clock_;
  ControllerConfig cfg_;
  bool configured_ = false;
  Mode mode_ = Mode::Idle;
  StopReason stop_reason_ = StopReason::None;
  ModelVi vi_;
  Optimizer opt_;
  Reference ref_;
  RecedingHorizon rhc_;
  Ekf ekf_;
  CoreCounters counters_;
  BarrierSettings barrier_;
  Real dt_ = 0.1;
  std::uint32_t budget_us_ = 0;

  // Per-tick state.
  bool have_estimate_ = false;     ///< xhat_ and the EKF's prediction are usable
  bool initialized_once_ = false;  ///< the run had an estimate before (a new one is a reset)
  int ticks_unobserved_ = 0;       ///< consecutive ticks without a usable measurement
  int unobserved_limit_ = 1;       ///< ticks of watchdog_s: more and the run stops
  Input hold_ = Input::Zero();     ///< the last target commanded (finite, within the limits)
  Input last_velocity_ = Input::Zero();  ///< the last velocity commanded
  bool have_tick_ = false;         ///< a measurement of this run has arrived (tick_ is its tick)
  std::uint32_t skipped_ = 0;      ///< ticks missing before this measurement
  std::uint32_t tick_ = 0;
  Real time_ = 0.0;
  std::uint64_t received_us_ = 0;
  std::uint64_t last_measurement_us_ = 0;
  State xhat_ = State::Zero();
  MeasurementResult meas_result_ = MeasurementResult::Fused;
  State x_pred_ = State::Zero();
  bool rhc_next_valid_ = false;
  Input rhc_next_ = Input::Zero();

  // Controller data.
  Gain lqr_gain_ = Gain::Zero();
  // The full-horizon plan: none without those controllers.
  static constexpr int kPlanCapacity = kFullHorizonBuilt ? kMaxHorizon : 0;
  int plan_n_ = 0;
  std::array<State, kPlanCapacity + 1> plan_x_{};
  std::array<Input, kPlanCapacity> plan_u_{};
  std::array<Gain, kPlanCapacity> plan_k_{};
};

}  // namespace virhc
