/**
 * @file model.hpp
 * @brief A checked wrapper around the build's generated model, and the model's facts.
 *
 * Every size and every model fact comes from the generated headers through
 * virhc_model.h (CMake VIRHC_MODEL): the runtime names no model. This wrapper is the
 * only place that calls generated code, and it checks every return value.
 */
#pragma once

#include "model_types.hpp"
#include "servo_lag.hpp"
#include "status.hpp"

namespace virhc {

/** @brief The model's facts from its description, as fixed-size vectors. */
struct ModelFacts {
  static Params default_params();
  static ReferenceParams default_reference();
  static ReferenceParams reference_min();
  static ReferenceParams reference_max();
  static Input input_min();        ///< actuator position limits
  static Input input_max();
  static Input input_speed_max();  ///< |velocity| limits
  /** @brief The same three as the description gives them (what INFO reports), in double. */
  static void input_limits(double (&min)[kNu], double (&max)[kNu], double (&speed)[kNu]);
  static Config plausible_min();   ///< plausibility bounds of a measured configuration
  static Config plausible_max();
  static Config measurement_std();
  static Config filter_meas_std();  ///< the estimator's default noise (CONFIGURE meas_std default)
  static State filter_proc_std();   ///< (CONFIGURE proc_std default)
  /** @brief Each path constraint's scale (the barrier's slack is -c / scale); unused entries 1. */
  static PathValues path_scales();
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
  Real dt() const { return prm_[0]; }
  void set_params(const Params& prm) {
    prm_ = prm;
    if (kActuatorModelBuilt) servo_.set(servo_.tau(), dt());
  }
  /**
   * @brief The actuators' first-order velocity servos (servo_lag.hpp), folded into every
   * step and its derivatives: per input the time constant, 0 = ideal (the default).
   */
  void set_servo_tau(const Input& tau) {
    if (kActuatorModelBuilt) servo_.set(tau, dt());
  }
  /** @brief The acceleration bounds' gain of each input (ServoLag::accel_gain; ones: ideal). */
  Input accel_gain() const { return servo_active() ? servo_.accel_gain() : Input::Ones(); }

  /**
   * @brief Solve one step by Newton's method on the generated correction.
   * @param[out] w the converged step solution, reused by linearize / hessian_z.
   * @param[out] iterations Newton corrections evaluated.
   */
  Status step(const State& x, const Input& u, State* x_next, StepSolution* w, int* iterations = nullptr) const;

  /**
   * @brief Whether every A from linearize has zero columns for the kinematic velocities:
   * the model declares it (VIRHC_FACT(VELOCITY_COLUMNS_ZERO)) and no servo is folded in.
   */
  bool linearization_velocity_free() const { return VIRHC_FACT(VELOCITY_COLUMNS_ZERO) != 0 && !servo_active(); }

  /** @brief A = df/dx, B = df/du at a converged step solution @p w. */
  Status linearize(const State& x, const Input& u, const StepSolution& w, MatA* a, MatB* b) const;

  /** @brief Second derivatives of z^T f(x, u) at a converged @p w. */
  Status hessian_z(const State& x, const Input& u, const StepSolution& w, const State& z, MatA* hxx,
                   MatB* hxu, MatUU* huu) const;

  /**
   * @brief The path constraints c(x, u) <= 0 (the model's c(q, u, prm) at the head of x), their
   * Jacobians and the Hessian of wc' c; the commanded input u, not what a servo reaches.
   * Only a model with path constraints (kNpc > 0) has them; for others they return
   * BadArgument and the generated code has no such functions.
   */
  Status path_constraint(const State& x, const Input& u, PathValues* c) const;
  Status path_jacobian(const State& x, const Input& u, PathJx* cx, PathJu* cu) const;
  Status path_hessian_w(const State& x, const Input& u, const PathValues& wc, MatA* hxx, MatB* hxu,
                        MatUU* huu) const;

  /**
   * @brief The cost output y(x, u) (the model's cost_output, default its tracked output at the
   * head of x), its Jacobians and the Hessian of wy' y; the commanded input u, as the path
   * constraints take it.
   */
  Status cost_output(const State& x, const Input& u, CostOutput* y) const;
  Status cost_jacobian(const State& x, const Input& u, CostJx* yx, CostJu* yu) const;
  Status cost_hessian_w(const State& x, const Input& u, const CostOutput& wy, MatA* hxx, MatB* hxu,
                        MatUU* huu) const;

  /**
   * @brief The state a trajectory through @p q_prev and then @p q has at @p q:
   * momentum D2 Ld(q_prev, q), kinematic velocity (q - q_prev)/dt (no solve needed).
   */
  Status state_through(const Config& q_prev, const Config& q, State* x) const;

  /** @brief The state at configuration @p q after a step of standing still. */
  Status rest_state(const Config& q, State* x) const;

  /** @brief The model's built-in output reference at time @p t. */
  Status builtin_reference(Real t, const ReferenceParams& r, Output* y) const;

  /**
   * @brief The reference map: the configuration for output @p y, by Newton on the generated
   * KKT correction from the model's guess, or else from @p warm (a nearby solution).
   */
  Status reference_configuration(const Output& y, const Config* warm, Config* q, int* iterations = nullptr) const;

 private:
  Status reference_newton(const Output& y, ReferenceSolution* z, int* iterations) const;
  /** @brief The kinematic inputs the actuators reach for (x, u): what the VI steps with. */
  Input vi_input(const State& x, const Input& u) const { return servo_active() ? servo_.reached(x, u) : u; }
  bool servo_active() const { return kActuatorModelBuilt && servo_.active(); }

  Params prm_;
  ServoLag servo_;
};

}  // namespace virhc
