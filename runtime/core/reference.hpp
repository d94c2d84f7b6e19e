/**
 * @file reference.hpp
 * @brief The output reference: the model's built-in one or streamed timestamped points.
 *
 * Either way the configurations follow by the model's reference map (a generated Newton
 * solve); momenta and velocities of the reference state are zero.
 */
#pragma once

#include <array>
#include <cmath>
#include <cstdint>

#include "model.hpp"

namespace virhc {

// CMake VIRHC_MAX_REFERENCE_POINTS. The full-horizon controllers need the whole run's points
// in the ring; the receding horizon only its window's (the host sends them (horizon + 3) periods ahead).
#ifndef VIRHC_MAX_REFERENCE_POINTS
#define VIRHC_MAX_REFERENCE_POINTS 1024
#endif

/** @brief Capacity of the streamed-point buffer (INFO reference_capacity). */
constexpr int kMaxStreamPoints = VIRHC_MAX_REFERENCE_POINTS;
static_assert(kMaxStreamPoints >= 2 && kMaxStreamPoints <= 65535, "INFO reports the capacity as a u16");

class Reference {
 public:
  /** @brief The VI whose parameters and reference map the configurations come from. */
  explicit Reference(const ModelVi* vi) : vi_(vi) {}

  void set_builtin(const ReferenceParams& r) {
    builtin_ = r;
    note_change(-INFINITY);
  }
  void set_streamed(bool on) {
    streamed_ = on;
    note_change(-INFINITY);
  }
  bool streamed() const { return streamed_; }
  void clear_stream() {
    count_ = head_ = 0;
    note_change(-INFINITY);
  }

  /**
   * @brief Append a streamed point; times must increase.
   * @return false (and nothing stored) for a non-finite or non-increasing point. When
   * full the oldest point is dropped; @p dropped_needed is set only if the reference at
   * time @p now still depended on it (the normal reuse of the ring is no loss).
   */
  bool push(Real t, const Output& y, Real now, bool* dropped_needed);

  int stream_size() const { return count_; }

  /** @brief The output reference at time @p t (NaN if the built-in one cannot be evaluated). */
  Output output(Real t) const;

  /**
   * @brief Reference configurations at time @p t by the reference map (NaN where it has no
   * solution), Newton warm-started from the last configuration found.
   */
  Config configs(Real t) const;

  /** @brief Reference state: configurations at @p t, zero momenta and velocities. */
  State state(Real t) const { return state_of(configs(t)); }
  static State state_of(const Config& q) {
    State x = State::Zero();
    x.head<kNq>() = q;
    return x;
  }

  /** @brief Reference input for the step from @p t: the kinematic configs at @p t + dt, no force. */
  Input input(Real t, Real dt) const { return rest_input(configs(t + dt)); }

  /**
   * @brief Times whose reference changed since the last call: at or after @p from, or before
   * @p below (a cache of earlier values is stale there). Resets the record.
   */
  void take_changes(Real* from, Real* below);

 private:
  struct Point {
    Real t;
    Eigen::Matrix<Real, kNy, 1, Eigen::DontAlign> y;  // unaligned: no padding in the 1024-point ring
  };
  const Point& at(int i) const { return points_[(head_ + i) % kMaxStreamPoints]; }
  void note_change(Real from) { changed_from_ = std::fmin(changed_from_, from); }

  const ModelVi* vi_;
  ReferenceParams builtin_ = ModelFacts::default_reference();
  bool streamed_ = false;
  std::array<Point, kMaxStreamPoints> points_{};
  int head_ = 0;
  int count_ = 0;
  Real changed_from_ = -INFINITY;
  Real changed_below_ = -INFINITY;
  mutable bool have_warm_ = false;
  mutable Config warm_ = Config::Zero();
};

}  // namespace virhc
