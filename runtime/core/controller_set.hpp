/**
 * @file controller_set.hpp
 * @brief Which controllers this build contains (CMake VIRHC_CONTROLLERS).
 *
 * `all` builds every controller; `rhc` leaves out the full-horizon ones (full-ff, full-fb),
 * whose plan of duration * rate stages must sit in RAM whole, so that a small board keeps
 * only what ik, lqr and rhc need. CONFIGURE refuses a controller that is not built in.
 */
#pragma once

#include "protocol_enums.hpp"

#ifndef VIRHC_FULL_HORIZON
#define VIRHC_FULL_HORIZON 1
#endif

namespace virhc {

/** @brief Whether full-ff and full-fb are built in (their code is full_horizon.cpp). */
constexpr bool kFullHorizonBuilt = VIRHC_FULL_HORIZON != 0;

constexpr bool is_full_horizon(proto::Controller c) {
  return c == proto::Controller::FullFf || c == proto::Controller::FullFb;
}

/** @brief Why @p c cannot run in this build (an ERROR message), or nullptr when it can. */
constexpr const char* controller_not_built(proto::Controller c) {
  if (kFullHorizonBuilt || !is_full_horizon(c)) return nullptr;
  return c == proto::Controller::FullFf ? "full-ff not built in (VIRHC_CONTROLLERS=rhc)"
                                        : "full-fb not built in (VIRHC_CONTROLLERS=rhc)";
}

}  // namespace virhc
