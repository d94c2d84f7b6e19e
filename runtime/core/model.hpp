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

/**
 * @brief The model's discrete system x_{k+1} = f(x_k, u_k) over one control interval at one
 * parameter vector: K VI steps of dt / K (set_substeps; 1 by default).
 *
 * Substep j of K steps with the kinematic inputs at q + (j / K)(u - q), q the kinematic
 * configuration in x (a straight path to the commanded one, at the interval's speed), and the
 * force inputs held. The derivatives are those of the composed map, so the optimizer and the
 * estimator see one map per interval whatever K is. A state is the VI's at its last substep:
 * its momenta are those of a step of dt / K.
 */
class ModelVi {
 public:
  explicit ModelVi(const Params& prm = default_params()) : prm_(prm), sub_prm_(prm) {}

  const Params& params() const { return prm_; }
  /** @brief The control interval. */
  Real dt() const { return prm_[0]; }
  /** @brief One VI step: dt() / substeps(). */
  Real substep_dt() const { return sub_prm_[0]; }
  int substeps() const { return substeps_; }
  void set_params(const Params& prm) {
    prm_ = prm;
    update_substep();
  }
  /** @brief VI steps per control interval, 1..kMaxSubsteps (else BadArgument, nothing changed). */
  Status set_substeps(int k) {
    if (k < 1 || k > kMaxSubsteps) return Status::BadArgument;
    substeps_ = k;
    update_substep();
    return Status::Ok;
  }
  /**
   * @brief The actuators' first-order velocity servos (servo_lag.hpp), folded into every
   * VI step and its derivatives: per input the time constant, 0 = ideal (the default).
   */
  void set_servo_tau(const Input& tau) {
    if (!kActuatorModelBuilt) return;
    servo_.set(tau, dt());
    sub_servo_.set(tau, substep_dt());
  }
  /** @brief The acceleration bounds' gain of each input (ServoLag::accel_gain; ones: ideal). */
  Input accel_gain() const { return servo_active() ? servo_.accel_gain() : Input::Ones(); }

  /**
   * @brief Solve the interval's substeps, each by Newton's method on the generated correction.
   * @param[out] w the converged substep solutions, reused by linearize / hessian_z.
   * @param[out] iterations Newton corrections evaluated, summed over the substeps.
   */
  Status step(const State& x, const Input& u, State* x_next, StepSolution* w, int* iterations = nullptr) const;

  /**
   * @brief Whether every A from linearize has zero columns for the kinematic velocities:
   * the model declares it (VIRHC_FACT(VELOCITY_COLUMNS_ZERO)) and no servo is folded in.
   * It holds for the composed map too: each substep's input is interpolated from the
   * configurations in x, not its velocities, and no substep reads the velocities it is given.
   */
  bool linearization_velocity_free() const { return VIRHC_FACT(VELOCITY_COLUMNS_ZERO) != 0 && !servo_active(); }

  /** @brief A = df/dx, B = df/du of the interval's map at its converged solutions @p w. */
  Status linearize(const State& x, const Input& u, const StepSolution& w, MatA* a, MatB* b) const;

  /**
   * @brief Second derivatives of z^T f(x, u) of the interval's map at its converged @p w:
   * over the substeps, J_j' [l_j' D^2 f_j] J_j with l_K = z, l_{j-1} = A_j' l_j and J_j the
   * Jacobian of substep j's (state, input) by (x, u) (the inputs are affine in (x, u)).
   */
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
   * @brief The state a trajectory through @p q_prev and then @p q, one substep_dt() apart, has at
   * @p q: momentum D2 Ld(q_prev, q), kinematic velocity (q - q_prev)/substep_dt() (no solve).
   */
  Status state_through(const Config& q_prev, const Config& q, State* x) const;

  /** @brief The state at configuration @p q after a (sub)step of standing still: a fixed point
   * of the interval's map for the rest input. */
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
  /** @brief One VI step at @p prm with @p servo, and its derivatives (the generated code's). */
  Status step_once(const Params& prm, const ServoLag& servo, const State& x, const Input& u, State* x_next,
                   Real* w, int* iterations) const;
  Status state_once(const Params& prm, const ServoLag& servo, const State& x, const Input& u, const Real* w,
                    State* x_next) const;
  Status linearize_once(const Params& prm, const ServoLag& servo, const State& x, const Input& u, const Real* w,
                        MatA* a, MatB* b) const;
  Status hessian_once(const Params& prm, const ServoLag& servo, const State& x, const Input& u, const Real* w,
                      const State& z, MatA* hxx, MatB* hxu, MatUU* huu) const;
  Status linearize_chained(const State& x, const Input& u, const StepSolution& w, MatA* a, MatB* b) const;
  Status hessian_chained(const State& x, const Input& u, const StepSolution& w, const State& z, MatA* hxx,
                         MatB* hxu, MatUU* huu) const;
  /** @brief Substep @p j's (1..K) input: kinematic inputs on the straight path from x's. */
  Input substep_input(const State& x, const Input& u, int j) const;
  /** @brief Substep @p j's share of the commanded kinematic displacement, j / K. */
  Real substep_fraction(int j) const { return static_cast<Real>(j) / static_cast<Real>(substeps_); }
  void update_substep() {
    sub_prm_ = prm_;
    sub_prm_[0] = prm_[0] / static_cast<Real>(substeps_);
    if (kActuatorModelBuilt) {
      servo_.set(servo_.tau(), dt());
      sub_servo_.set(servo_.tau(), substep_dt());
    }
  }
  bool servo_active() const { return kActuatorModelBuilt && servo_.active(); }
  static bool servo_on(const ServoLag& servo) { return kActuatorModelBuilt && servo.active(); }

  Params prm_;
  Params sub_prm_;  ///< prm_ with dt / K
  int substeps_ = 1;
  ServoLag servo_;      ///< the servos over the interval (accel_gain)
  ServoLag sub_servo_;  ///< the same over one substep (what each VI step folds in)
};

}  // namespace virhc
