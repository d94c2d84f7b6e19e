/**
 * @file reference.hpp
 * @brief The payload reference: the built-in superellipse or streamed timestamped points.
 *
 * Either way the kinematic part follows by inverse kinematics (robot above the
 * payload, string length = height difference); momenta and velocities are zero.
 */
#pragma once

#include <array>
#include <cstdint>

#include "crane_model.hpp"

namespace virhc {

/** @brief Superellipse parameters (reference code defaults). */
struct SuperellipseParams {
  double rx = 0.5;    ///< half-width [m]
  double ry = 0.125;  ///< half-height [m]
  double n = 2.5;     ///< power
  double tper = 10.0; ///< period [s]; the path holds its end point afterwards
  double r0 = 1.0;    ///< initial string length [m]
};

/** @brief Capacity of the streamed-point buffer. */
constexpr int kMaxStreamPoints = 1024;

class Reference {
 public:
  void set_superellipse(const SuperellipseParams& p, double h0) {
    ellipse_ = p;
    h0_ = h0;
  }
  void set_streamed(bool on) { streamed_ = on; }
  bool streamed() const { return streamed_; }
  void clear_stream() { count_ = head_ = 0; }

  /**
   * @brief Append a streamed point; times must increase.
   * @return false (and nothing stored) for a non-finite or non-increasing point. When
   * full the oldest point is dropped; @p dropped_needed is set only if the reference at
   * time @p now still depended on it (the normal reuse of the ring is no loss).
   */
  bool push(double t, double xm, double ym, double now, bool* dropped_needed);

  int stream_size() const { return count_; }

  /** @brief Payload position (xm, ym) at time @p t. */
  void payload(double t, double* xm, double* ym) const;

  /** @brief Reference configurations [xm, ym, xr, r] at time @p t (inverse kinematics). */
  Config configs(double t) const;

  /** @brief Reference state: configurations at @p t, zero momenta and velocities. */
  State state(double t) const;

  /** @brief Reference input for the step from @p t: the kinematic configs at @p t + dt. */
  Input input(double t, double dt) const { return configs(t + dt).tail<kNu>(); }

 private:
  struct Point {
    double t, xm, ym;
  };
  const Point& at(int i) const { return points_[(head_ + i) % kMaxStreamPoints]; }

  SuperellipseParams ellipse_;
  double h0_ = 1.0;
  bool streamed_ = false;
  std::array<Point, kMaxStreamPoints> points_{};
  int head_ = 0;
  int count_ = 0;
};

}  // namespace virhc
