/**
 * @file config.hpp
 * @brief Everything a run is configured with, and its validation.
 *
 * Field numbers follow the CONFIGURE message (runtime/protocol.md) so an error
 * can name the offending field.
 */
#pragma once

#include <cstdint>

#include "cost.hpp"
#include "ekf.hpp"
#include "preempt.hpp"
#include "protocol_enums.hpp"
#include "reference.hpp"

namespace virhc {

/** @brief The controllers, as CONFIGURE names them (generated from the protocol schema). */
using ControllerKind = proto::Controller;

/** @brief Command limits per input (defaults: the model's actuator limits). */
struct Limits {
  Input min = ModelFacts::input_min();        ///< position [input units]
  Input max = ModelFacts::input_max();
  Input speed = ModelFacts::input_speed_max();  ///< |velocity| [input units/s]
};

struct ControllerConfig {
  ControllerKind controller = ControllerKind::Rhc;
  bool cold_start = false;
  bool streamed_reference = false;
  bool input_bounds = false;  ///< RHC plans within the limits and accel_max (input_barrier.hpp)
  bool terminal_lqr = false;  ///< RHC's terminal cost is the LQR's cost-to-go instead of diag(p)
  int horizon = 15;
  int max_iterations = 0;       ///< 0 = no cap
  Real rate_hz = 10.0;
  std::uint32_t budget_us = 0;  ///< 0 = the default fraction of the period
  Real tolerance = 1e-6;        ///< RHC |dcost| tolerance
  Real duration_s = 10.0;
  CostWeights weights;
  Limits limits;
  ReferenceParams reference = ModelFacts::default_reference();  ///< the built-in reference's parameters
  EkfNoise noise;
  Real watchdog_s = 1.0;
  ModelParams params = default_params().tail<kNprm - 1>();  ///< the model's physical parameters (no dt)
  Input servo_tau = Input::Zero();  ///< the prediction's velocity servo time constants [s], 0 = ideal
  Real latency_s = 0.0;             ///< age of a measurement's sample on arrival [s]
  Input accel_max = Input::Zero();  ///< planning bound of each input's acceleration [input units/s^2], 0 = none
  int substeps = 1;                 ///< VI steps per control interval, 1..kMaxSubsteps (ModelVi::set_substeps)
};

using proto::ConfigureField;
/** @brief A CONFIGURE field's wire index, what ERROR.field carries. */
constexpr std::uint8_t field_id(ConfigureField f) { return static_cast<std::uint8_t>(f); }
constexpr std::uint8_t kFieldNone = proto::kNoField;

/** @brief Why a configuration was refused. */
struct ConfigError {
  std::uint8_t field = kFieldNone;
  bool over_capacity = false;  ///< else a bad value
  const char* message = "";
};

/** @brief Every position the firmware accepts (measured or referenced) is within +-this [m]. */
constexpr Real kWorkspaceM = proto::kWorkspaceM;
/** @brief A measured input configuration this far outside its limits is implausible [input units]. */
constexpr Real kPlausibleMarginM = proto::kPlausibleMarginM;
/** @brief Largest MEASUREMENT / REFERENCE_POINT time [s] (a run is at most an hour; this leaves room). */
constexpr Real kMaxTimeS = proto::kMaxTimeS;
/** @brief Share of the period the optimizer may use when budget_us is 0. */
constexpr Real kDefaultBudgetFraction = 0.8;

/**
 * @brief Check a configuration: each field's own range (the generated proto::validate of
 * its CONFIGURE form), then the relations between fields and the capacities of this build.
 * Fills @p err (the first refused field in wire order) and returns false when refused.
 */
bool validate(const ControllerConfig& c, ConfigError* err, PreemptFn look = nullptr);
/** @brief Intervals the built-in reference path is checked at over [0, duration_s] (protocol.md section 9). */
constexpr int kReferencePathSamples = static_cast<int>(proto::kReferencePathSamples);
/**
 * @brief Why the built-in reference of @p c cannot be run (nullptr when it can): its start
 * has no configuration or is outside the configured limits, or the path, sampled at
 * kReferencePathSamples + 1 times over [0, duration_s], leaves the workspace or the model's
 * plausibility bounds. @p look is asked every kPreemptEvery samples, for its reading of the
 * input only (the check does not stop).
 */
const char* reference_path_refusal(const ControllerConfig& c, PreemptFn look = nullptr);
/** @brief Steps of the full-horizon plan: round(duration * rate). */
int plan_steps(const ControllerConfig& c);

/** @brief The optimizer budget in microseconds (budget_us, or the default share of the period). */
std::uint32_t effective_budget_us(const ControllerConfig& c);

}  // namespace virhc
