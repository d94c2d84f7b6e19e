/**
 * @file capacity.hpp
 * @brief The horizon capacity and the (A, B) storage, sized to the model and to a RAM budget.
 *
 * Nearly all of a firmware's RAM is arrays with one entry per step of the horizon capacity (the
 * optimizer's iterate, trial, reference, gains and directions, and the full-horizon plan). Their
 * bytes per step follow from the model's sizes alone, so a build can choose its capacity from
 * the RAM a chip has instead of one figure for every model:
 *
 * - VIRHC_MAX_HORIZON (CMake `VIRHC_MAX_HORIZON`, `virhc build --horizon-capacity N`) sets it;
 * - else, with a budget VIRHC_STAGE_RAM_BUDGET (bytes for these arrays: CMake derives it from
 *   the board's `VIRHC_RAM_BUDGET` less the stack and `VIRHC_RAM_RESERVE`), the target
 *   VIRHC_HORIZON_TARGET (320: a 10 s plan at 32 Hz) if it fits with the first 64 stages' (A, B)
 *   stored (VIRHC_STORED_LINEARIZATION_TARGET), else the most steps that fit beside those;
 * - else (no budget: the host) the target.
 *
 * What the budget has left then keeps the first stages' (A, B) (kStoredLinearizations; all of
 * them without a budget). VIRHC_STORE_LINEARIZATION (0 or 1), when defined, stores none or all.
 * INFO horizon_capacity reports the result; a CONFIGURE horizon above it is refused.
 */
#pragma once

#include <cstddef>

#include "controller_set.hpp"
#include "model_types.hpp"

#ifndef VIRHC_HORIZON_TARGET
#define VIRHC_HORIZON_TARGET 320
#endif
#ifndef VIRHC_STAGE_RAM_BUDGET
#define VIRHC_STAGE_RAM_BUDGET 0
#endif
#ifndef VIRHC_STORED_LINEARIZATION_TARGET
#define VIRHC_STORED_LINEARIZATION_TARGET 64
#endif

namespace virhc {

/** @brief Bytes of one stage's stored (A, B). */
constexpr std::size_t kLinearizationBytes = sizeof(MatA) + sizeof(MatB);

/** @brief Bytes per step of capacity of the optimizer's arrays without stored (A, B)
 * (optimizer.hpp checks them). */
constexpr std::size_t optimizer_stage_bytes() {
  return 6 * sizeof(State)                               // x, trial x, x_ref, l_x, adjoint, dx
         + 6 * sizeof(Input)                             // u, trial u, u_ref, c, l_u, du
         + 2 * sizeof(StepSolution) + 2 * sizeof(Gain);  // w, trial w; projection and descent gains
}

/** @brief Bytes per step of capacity of the full-horizon plan (none without those controllers). */
constexpr std::size_t plan_stage_bytes() {
  return kFullHorizonBuilt ? sizeof(State) + sizeof(Input) + sizeof(Gain) : 0;
}

/** @brief Bytes per step of capacity of the whole build, (A, B) aside. */
constexpr std::size_t stage_bytes() { return optimizer_stage_bytes() + plan_stage_bytes(); }

constexpr std::size_t kStageRamBudget = VIRHC_STAGE_RAM_BUDGET;
constexpr int kHorizonTarget = VIRHC_HORIZON_TARGET;
static_assert(kHorizonTarget >= 1, "VIRHC_HORIZON_TARGET must be at least 1");

constexpr bool fits(int steps, int stored) {
  return kStageRamBudget == 0 || static_cast<std::size_t>(steps) * stage_bytes() +
                                         static_cast<std::size_t>(stored) * kLinearizationBytes <=
                                     kStageRamBudget;
}

/** @brief Stages whose (A, B) the budget keeps before it gives steps of capacity (the windows a
 * receding horizon runs each tick: those should not pay for recomputation). */
constexpr int kStoredTarget = VIRHC_STORED_LINEARIZATION_TARGET;
static_assert(kStoredTarget >= 0, "VIRHC_STORED_LINEARIZATION_TARGET must not be negative");

constexpr int capacity_that_fits() {
  if (fits(kHorizonTarget, kStoredTarget < kHorizonTarget ? kStoredTarget : kHorizonTarget)) return kHorizonTarget;
  const std::size_t kept = static_cast<std::size_t>(kStoredTarget) * kLinearizationBytes;
  const std::size_t left = kStageRamBudget > kept ? kStageRamBudget - kept : kStageRamBudget;
  const std::size_t n = left / stage_bytes();
  return n < static_cast<std::size_t>(kHorizonTarget) ? static_cast<int>(n) : kHorizonTarget;
}

#ifdef VIRHC_MAX_HORIZON
/** @brief Compile-time horizon capacity (steps). */
constexpr int kMaxHorizon = VIRHC_MAX_HORIZON;
#else
constexpr int kMaxHorizon = capacity_that_fits();
#endif
static_assert(kMaxHorizon >= 1, "the RAM budget holds no step of the horizon: raise VIRHC_RAM_BUDGET");

constexpr int stored_linearizations_that_fit() {
  if (kStageRamBudget == 0) return kMaxHorizon;
  const std::size_t used = static_cast<std::size_t>(kMaxHorizon) * stage_bytes();
  if (used >= kStageRamBudget) return 0;
  const std::size_t n = (kStageRamBudget - used) / kLinearizationBytes;
  return n < static_cast<std::size_t>(kMaxHorizon) ? static_cast<int>(n) : kMaxHorizon;
}

/**
 * @brief How many of the first stages keep their (A, B) from the linearization pass for the
 * passes after it. A stage beyond them computes its (A, B) again in every pass from its stored
 * step solution, into one scratch slot: the same inputs to the same generated code, so the same
 * bits, for (nx + nu) * nx reals less per stage and up to four more linearizations of that stage
 * per iteration (more when a Newton direction falls back). So a window shorter than this runs at
 * full speed and a longer one (a full-horizon plan) still fits.
 */
#ifdef VIRHC_STORE_LINEARIZATION
constexpr int kStoredLinearizations = VIRHC_STORE_LINEARIZATION != 0 ? kMaxHorizon : 0;
#else
constexpr int kStoredLinearizations = stored_linearizations_that_fit();
#endif
static_assert(fits(kMaxHorizon, kStoredLinearizations),
              "the horizon capacity (--horizon-capacity, VIRHC_MAX_HORIZON) and stored linearizations "
              "(VIRHC_STORE_LINEARIZATION) do "
              "not fit VIRHC_STAGE_RAM_BUDGET: ask fewer steps, or a larger VIRHC_RAM_BUDGET");

}  // namespace virhc
