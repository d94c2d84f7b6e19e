/* GENERATED FILE - DO NOT EDIT.
 * Written by virhc codegen (generator version 4, CasADi 3.8.2)
 * from model "pendcart" (hash f1f6731e57f4ee16).
 * Regenerate with `python -m virhc codegen`; `python -m virhc codegen --check` tells if stale.
 */

#ifndef PENDCART_DIMS_H
#define PENDCART_DIMS_H

#define PENDCART_GENERATOR_VERSION 4  /* emitted interface version */
#define PENDCART_MODEL_NAME "pendcart"
#define PENDCART_MODEL_HASH "f1f6731e57f4ee16"  /* hash of the symbolic model */
#define PENDCART_MODEL_HASH_U64 0xf1f6731e57f4ee16ULL

#define PENDCART_NQ 2  /* configurations, dynamic first */
#define PENDCART_ND 1  /* dynamic configurations */
#define PENDCART_NK 1  /* kinematic configurations */
#define PENDCART_NC 0  /* holonomic constraints */
#define PENDCART_NX 4  /* state [q, p, v] */
#define PENDCART_NF 0  /* force inputs */
#define PENDCART_NU 1  /* input u_k = [rho_{k+1}, f_k]: kinematic configurations, then forces */
#define PENDCART_NW 1  /* step unknowns [q2_dyn, lambda] */
#define PENDCART_NPRM 5  /* run-time parameters, dt first */
#define PENDCART_KINEMATIC_ROWS_SEPARATE 1  /* A, B rows q_kin,i and v_i: nonzero only in columns q_kin,i, v_i and u_i */
#define PENDCART_VELOCITY_COLUMNS_ZERO 1  /* A's columns v: zero (no row reads v) */

#define PENDCART_IX_THETA 0
#define PENDCART_IX_XC 1
#define PENDCART_IX_P_THETA 2
#define PENDCART_IX_V_XC 3
#define PENDCART_IU_XC 0
#define PENDCART_PRM_DT 0
#define PENDCART_PRM_M 1
#define PENDCART_PRM_L 2
#define PENDCART_PRM_G 3
#define PENDCART_PRM_C 4

#define PENDCART_DEFAULT_PRM {0.1, 0.3, 0.5, 9.81, 0.01}  /* dt, m, l, g, c */
#define PENDCART_NEWTON_TOL 1e-12  /* 2-norm of the step residual */
#define PENDCART_NEWTON_MAX_ITER 20

/* The model's controller facts (virhc/codegen/model.py; docs/models.md). */
#define PENDCART_MODEL_DESCRIPTION "pendulum of length l on a cart whose position xc is prescribed"
#define PENDCART_NY 1  /* tracked outputs y = h(q, prm) */
#define PENDCART_NREF 3  /* reference map unknowns [q, nu, lambda] */
#define PENDCART_IY_X_TIP 0
#define PENDCART_CONFIG_NAMES {"theta", "xc"}
#define PENDCART_CONFIG_UNITS {"rad", "m"}
#define PENDCART_CONFIG_MEANINGS {"pendulum angle from hanging straight down", "cart position"}
#define PENDCART_OUTPUT_NAMES {"x_tip"}
#define PENDCART_PARAM_NAMES {"dt", "m", "l", "g", "c"}  /* dt first */
#define PENDCART_PARAM_UNITS {"s", "kg", "m", "m/s^2", "N m s/rad"}
#define PENDCART_PARAM_MEANINGS {"time step", "bob mass", "pendulum length", "gravitational acceleration", "viscous damping of the joint"}

#define PENDCART_INPUT_MIN {-1.0}  /* limits per input: position (a force input: force) range */
#define PENDCART_INPUT_MAX {1.0}
#define PENDCART_INPUT_SPEED_MAX {2.0}  /* |rate| limits */
#define PENDCART_INPUT_ACCEL_MAX {10.0}  /* |acceleration| limits (planning only) */
#define PENDCART_NMEAS 2  /* measured configurations */
#define PENDCART_MEASURED {1, 1}  /* per configuration */
#define PENDCART_MEAS_STD_DEFAULT {0.002, 0.0005}  /* default measurement noise std, per configuration (0 if not measured) */
#define PENDCART_FILTER_MEAS_STD {0.002, 0.0005}  /* CONFIGURE meas_std default, per configuration */
#define PENDCART_FILTER_PROC_STD {0.001, 0.001, 0.001, 0.001}  /* CONFIGURE proc_std default, per state */
#define PENDCART_PLAUSIBLE_MIN {-6.283185307179586, -1.25}  /* plausibility bounds, per configuration */
#define PENDCART_PLAUSIBLE_MAX {6.283185307179586, 1.25}
#define PENDCART_NR 2  /* parameters of the built-in reference */
#define PENDCART_IR_A 0
#define PENDCART_IR_T 1
#define PENDCART_REF_PARAM_NAMES {"a", "T"}
#define PENDCART_REF_PARAM_UNITS {"m", "s"}
#define PENDCART_REF_PARAM_DEFAULT {0.3, 4.0}
#define PENDCART_REF_PARAM_MIN {0.0, 0.5}  /* accepted range, per parameter */
#define PENDCART_REF_PARAM_MAX {1.0, 3600.0}
#define PENDCART_REFERENCE_TOL 1e-12  /* 2-norm of the reference map's KKT residual */
#define PENDCART_REFERENCE_MAX_ITER 30

/* Path constraints c(q, u, prm) <= 0 (virhc/codegen/path_constraints.py): the runtime compiles their code only when there are some. */
#define PENDCART_PATH_CONSTRAINTS 0  /* c(q, u, prm) <= 0 per stage of a plan */

/* The cost output y(x, u, prm) the output cost weighs (virhc/codegen/cost_output.py; default: the tracked output). */
#define PENDCART_NYC 1  /* cost outputs: the length of CONFIGURE y_weight */
#define PENDCART_COST_OUTPUT_NAMES {"x_tip"}

#endif /* PENDCART_DIMS_H */
