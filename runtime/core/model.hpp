/**
 * @file model.hpp
 * @brief Fixed-size types and a checked wrapper around the build's generated model.
 *
 * Every size and every model fact comes from the generated headers through
 * virhc_model.h (CMake VIRHC_MODEL): the runtime names no model. This wrapper is the
 * only place that calls generated code, and it checks every return value.
 */
#pragma once

#include <Eigen/Core>

#include "status.hpp"
#include "virhc_model.h"

static_assert(VIRHC_GENERATOR_VERSION == 1, "runtime written for generator version 1: regenerate or update");

namespace virhc {

constexpr int kNx = VIRHC_NX;
constexpr int kNu = VIRHC_NU;
constexpr int kNq = VIRHC_NQ;
constexpr int kNd = VIRHC_ND;
constexpr int kNw = VIRHC_NW;
constexpr int kNy = VIRHC_NY;
constexpr int kNr = VIRHC_NR;
constexpr int kNref = VIRHC_NREF;
constexpr int kNprm = VIRHC_NPRM;
/** Inputs u = [kinematic configurations at the next step (kNk), force inputs (kNf)]. */
constexpr int kNk = VIRHC_NK;
constexpr int kNf = kNu - kNk;
static_assert(kNq == kNd + kNk && kNf >= 0, "the kinematic configurations are the tail of q and the first inputs");

using State = Eigen::Matrix<double, kNx, 1>;
using Input = Eigen::Matrix<double, kNu, 1>;
using Config = Eigen::Matrix<double, kNq, 1>;
using Output = Eigen::Matrix<double, kNy, 1>;
using StepSolution = Eigen::Matrix<double, kNw, 1>;
using MatA = Eigen::Matrix<double, kNx, kNx>;
using MatB = Eigen::Matrix<double, kNx, kNu>;
using MatUU = Eigen::Matrix<double, kNu, kNu>;
using Gain = Eigen::Matrix<double, kNu, kNx>;
using Params = Eigen::Matrix<double, kNprm, 1>;
/** The model's physical parameters: Params without dt (what CONFIGURE params carries). */
using ModelParams = Eigen::Matrix<double, kNprm - 1, 1>;
/** Parameters of the model's built-in reference (what CONFIGURE reference carries). */
using ReferenceParams = Eigen::Matrix<double, kNr, 1>;
/** Unknowns of the reference map: [q, output multipliers, constraint multipliers]. */
using ReferenceSolution = Eigen::Matrix<double, kNref, 1>;

/** @brief The model's facts from its description, as fixed-size vectors. */
struct ModelFacts {
  static Params default_params();
  static ReferenceParams default_reference();
  static ReferenceParams reference_min();
  static ReferenceParams reference_max();
  static Input input_min();        ///< actuator position limits
  static Input input_max();
  static Input input_speed_max();  ///< |velocity| limits
  static Config plausible_min();   ///< plausibility bounds of a measured configuration
  static Config plausible_max();
  static Config measurement_std();
};

/** @brief The input that stands still at configuration @p q: its kinematic part, no force. */
inline Input rest_input(const Config& q) {
  Input u = Input::Zero();
  u.head<kNk>() = q.tail<kNk>();
  return u;
}

/** @brief Default parameter vector [dt, model parameters...] from the dims header. */
inline Params default_params() { return ModelFacts::default_params(); }

/** @brief The model's discrete system x_{k+1} = f(x_k, u_k) at one parameter vector. */
class ModelVi {
 public:
  explicit ModelVi(const Params& prm = default_params()) : prm_(prm) {}

  const Params& params() const { return prm_; }
  double dt() const { return prm_[0]; }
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

  /** @brief The model's built-in output reference at time @p t. */
  Status builtin_reference(double t, const ReferenceParams& r, Output* y) const;

  /**
   * @brief The reference map: the configuration for output @p y, by Newton on the generated
   * KKT correction from the model's guess, or else from @p warm (a nearby solution).
   */
  Status reference_configuration(const Output& y, const Config* warm, Config* q, int* iterations = nullptr) const;

 private:
  Status reference_newton(const Output& y, ReferenceSolution* z, int* iterations) const;

  Params prm_;
};

}  // namespace virhc
