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
#include "reference.hpp"

namespace virhc {

enum class ControllerKind : std::uint8_t { Ik = 0, Lqr = 1, Rhc = 2, FullFf = 3, FullFb = 4 };

/** @brief Command limits of the reference setup (robot x within [-1, 1] m). */
struct Limits {
  double xr_min = -1.0, xr_max = 1.0;  ///< robot position [m]
  double r_min = 0.3, r_max = 1.5;     ///< string length [m]
  double v_xr_max = 3.0;               ///< robot speed [m/s]
  double v_r_max = 2.0;                ///< winch speed [m/s]
};

struct ControllerConfig {
  ControllerKind controller = ControllerKind::Rhc;
  bool cold_start = false;
  bool streamed_reference = false;
  int horizon = 15;
  int max_iterations = 0;       ///< 0 = no cap
  double rate_hz = 10.0;
  std::uint32_t budget_us = 0;  ///< 0 = the default fraction of the period
  double tolerance = 1e-6;      ///< RHC |dcost| tolerance
  double duration_s = 10.0;
  CostWeights weights;
  Limits limits;
  SuperellipseParams ellipse;
  EkfNoise noise;
  double watchdog_s = 1.0;
};

/** @brief CONFIGURE field numbers (protocol order; arrays count as one field). */
enum ConfigField : std::uint8_t {
  kFieldController = 0, kFieldFlags, kFieldHorizon, kFieldMaxIterations, kFieldRate, kFieldBudget,
  kFieldTolerance, kFieldDuration, kFieldQ, kFieldR, kFieldP, kFieldLimits, kFieldReference,
  kFieldMeasStd, kFieldProcStd, kFieldWatchdog, kFieldNone = 255
};

/** @brief Why a configuration was refused. */
struct ConfigError {
  std::uint8_t field = kFieldNone;
  bool over_capacity = false;  ///< else a bad value
  const char* message = "";
};

constexpr double kMinRateHz = 1.0;
constexpr double kMaxRateHz = 200.0;
/** @brief Every position the firmware accepts (measured or referenced) is within +-this [m]. */
constexpr double kWorkspaceM = 5.0;
/** @brief A measured robot position or string length this far outside its limits is implausible [m]. */
constexpr double kPlausibleMarginM = 0.25;
/** @brief Largest MEASUREMENT / REFERENCE_POINT time [s] (a run is at most an hour; this leaves room). */
constexpr double kMaxTimeS = 1e6;
/** @brief Ranges of the CONFIGURE values (protocol.md lists them). */
constexpr double kMaxWeight = 1e6;
constexpr double kMinRWeight = 1e-9;
constexpr double kMinTolerance = 1e-12, kMaxTolerance = 1e3;
constexpr double kMaxDurationS = 3600.0;
constexpr double kMaxSpeed = 10.0;             ///< m/s
constexpr double kMinMeasStd = 1e-9, kMaxMeasStd = 1.0;  ///< m
constexpr double kMaxProcStd = 10.0;           ///< state units per step
constexpr double kMinEllipsePower = 0.1, kMaxEllipsePower = 100.0;
constexpr double kMinPeriodS = 0.1;
constexpr double kMaxWatchdogS = 60.0;
/** @brief Share of the period the optimizer may use when budget_us is 0. */
constexpr double kDefaultBudgetFraction = 0.8;

/** @brief Check ranges and capacities; fills @p err and returns false when refused. */
bool validate(const ControllerConfig& c, ConfigError* err);

/** @brief Steps of the full-horizon plan: round(duration * rate). */
int plan_steps(const ControllerConfig& c);

/** @brief The optimizer budget in microseconds (budget_us, or the default share of the period). */
std::uint32_t effective_budget_us(const ControllerConfig& c);

}  // namespace virhc
