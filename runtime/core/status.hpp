/**
 * @file status.hpp
 * @brief Status codes of the runtime, each with a short fixed message.
 */
#pragma once

#include <cstdint>

namespace virhc {

/** @brief Outcome of a runtime operation; Ok is zero. */
enum class Status : std::uint8_t {
  Ok = 0,
  ViNonFinite,      ///< a Newton iterate or residual was NaN/inf
  ViNotConverged,   ///< Newton reached its iteration cap
  GeneratedCallFailed,  ///< a generated function returned nonzero
  NotPositiveDefinite,  ///< a Riccati stage Hessian is not positive definite
  LineSearchFailed,     ///< no Armijo trial lowered the cost
  BudgetExhausted,      ///< the deadline passed inside an iteration
  BadArgument,          ///< a size or value out of range
  NotConverged,         ///< an iterative computation did not settle
  Preempted,            ///< stopped at once because an ESTOP arrived
};

/** @brief A short, fixed, human-readable message for @p s. */
constexpr const char* message(Status s) {
  switch (s) {
    case Status::Ok: return "ok";
    case Status::ViNonFinite: return "VI step: non-finite Newton iterate";
    case Status::ViNotConverged: return "VI step: Newton did not converge";
    case Status::GeneratedCallFailed: return "generated function failed";
    case Status::NotPositiveDefinite: return "LQ stage Hessian not positive definite";
    case Status::LineSearchFailed: return "line search found no decrease";
    case Status::BudgetExhausted: return "time budget exhausted";
    case Status::BadArgument: return "argument out of range";
    case Status::NotConverged: return "iteration did not converge";
    case Status::Preempted: return "preempted by ESTOP";
  }
  return "unknown status";
}

}  // namespace virhc
