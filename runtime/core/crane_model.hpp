/**
 * @file crane_model.hpp
 * @brief Fixed-size types and a checked wrapper around the generated crane VI.
 *
 * Every size comes from generated_c/crane_dims.h; the wrapper is the only place
 * that calls generated code, and it checks every return value.
 */
#pragma once

#include <Eigen/Core>

#include "status.hpp"

extern "C" {
#include "crane_dims.h"
#include "crane_vi.h"
}

static_assert(CRANE_GENERATOR_VERSION == 1, "runtime written for generator version 1: regenerate or update");

namespace virhc {

constexpr int kNx = CRANE_NX;
constexpr int kNu = CRANE_NU;
constexpr int kNq = CRANE_NQ;
constexpr int kNd = CRANE_ND;
constexpr int kNw = CRANE_NW;
constexpr int kNprm = CRANE_NPRM;

using State = Eigen::Matrix<double, kNx, 1>;
using Input = Eigen::Matrix<double, kNu, 1>;
using Config = Eigen::Matrix<double, kNq, 1>;
using StepSolution = Eigen::Matrix<double, kNw, 1>;
using MatA = Eigen::Matrix<double, kNx, kNx>;
using MatB = Eigen::Matrix<double, kNx, kNu>;
using MatUU = Eigen::Matrix<double, kNu, kNu>;
using Gain = Eigen::Matrix<double, kNu, kNx>;
using Params = Eigen::Matrix<double, kNprm, 1>;
/** The model's physical parameters: Params without dt (what CONFIGURE params carries). */
using ModelParams = Eigen::Matrix<double, kNprm - 1, 1>;

/** @brief Default parameter vector [dt, m, g, c, h0] from the dims header. */
inline Params default_params() {
  static constexpr double values[kNprm] = CRANE_DEFAULT_PRM;
  return Params(values);
}

/** @brief The crane's discrete system x_{k+1} = f(x_k, u_k) at one parameter vector. */
class CraneVi {
 public:
  explicit CraneVi(const Params& prm = default_params()) : prm_(prm) {}

  const Params& params() const { return prm_; }
  double dt() const { return prm_[CRANE_PRM_DT]; }
  void set_params(const Params& prm) { prm_ = prm; }

  /**
   * @brief Solve one step by Newton's method on the generated correction.
   * @param[out] w the converged step solution, reused by linearize / hessian_z.
   * @param[out] iterations Newton corrections evaluated.
   */
  Status step(const State& x, const Input& u, State* x_next, StepSolution* w, int* iterations = nullptr) const;

  /** @brief A = df/dx, B = df/du at a converged step solution @p w. */
  Status linearize(const State& x, const Input& u, const StepSolution& w, MatA* a, MatB* b) const;

  /** @brief Second derivatives of z^T f(x, u) at a converged @p w. */
  Status hessian_z(const State& x, const Input& u, const StepSolution& w, const State& z, MatA* hxx,
                   MatB* hxu, MatUU* huu) const;

  /**
   * @brief The state a trajectory through @p q_prev and then @p q has at @p q:
   * momentum D2 Ld(q_prev, q), kinematic velocity (q - q_prev)/dt (no solve needed).
   */
  Status state_through(const Config& q_prev, const Config& q, State* x) const;

  /** @brief The state at configuration @p q after a step of standing still. */
  Status rest_state(const Config& q, State* x) const;

 private:
  Params prm_;
};

}  // namespace virhc
