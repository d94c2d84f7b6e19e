/**
 * @file preempt.hpp
 * @brief Preemption points: how long computations give way to an ESTOP.
 *
 * Every loop that can run for more than a fraction of a millisecond (the loops over the
 * horizon, the DARE iteration, filling a capacity-size reference) asks the hook every
 * kPreemptEvery passes; the firmware's hook reads the input and says whether an ESTOP
 * has arrived, and the loop then returns Status::Preempted at once.
 */
#pragma once

namespace virhc {

/** @brief True when the computation must stop now; nullptr = never. */
using PreemptFn = bool (*)();

/** @brief Passes of a loop between two questions (a power of two). */
constexpr int kPreemptEvery = 8;

/** @brief At every kPreemptEvery-th pass @p k of a loop: whether @p hook says stop. */
inline bool preempt_due(PreemptFn hook, int k) {
  return hook && (k & (kPreemptEvery - 1)) == kPreemptEvery - 1 && hook();
}

}  // namespace virhc
