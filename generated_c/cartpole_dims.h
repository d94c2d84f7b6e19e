/* GENERATED FILE - DO NOT EDIT.
 * Written by virhc codegen (generator version 4, CasADi 3.8.2)
 * from model "cartpole" (hash c0b456740138d73a).
 * Regenerate with `python -m virhc codegen`; `python -m virhc codegen --check` tells if stale.
 */

#ifndef CARTPOLE_DIMS_H
#define CARTPOLE_DIMS_H

#include <math.h>  /* HUGE_VAL: an unlimited bound */

#define CARTPOLE_GENERATOR_VERSION 4  /* emitted interface version */
#define CARTPOLE_MODEL_NAME "cartpole"
#define CARTPOLE_MODEL_HASH "c0b456740138d73a"  /* hash of the symbolic model */
#define CARTPOLE_MODEL_HASH_U64 0xc0b456740138d73aULL

#define CARTPOLE_NQ 2  /* configurations, dynamic first */
#define CARTPOLE_ND 2  /* dynamic configurations */
#define CARTPOLE_NK 0  /* kinematic configurations */
#define CARTPOLE_NC 0  /* holonomic constraints */
#define CARTPOLE_NX 4  /* state [q, p, v] */
#define CARTPOLE_NF 1  /* force inputs */
#define CARTPOLE_NU 1  /* input u_k = [rho_{k+1}, f_k]: kinematic configurations, then forces */
#define CARTPOLE_NW 2  /* step unknowns [q2_dyn, lambda] */
#define CARTPOLE_NPRM 7  /* run-time parameters, dt first */
#define CARTPOLE_KINEMATIC_ROWS_SEPARATE 1  /* A, B rows q_kin,i and v_i: nonzero only in columns q_kin,i, v_i and u_i */
#define CARTPOLE_VELOCITY_COLUMNS_ZERO 1  /* A's columns v: zero (no row reads v) */

#define CARTPOLE_IX_XC 0
#define CARTPOLE_IX_THETA 1
#define CARTPOLE_IX_P_XC 2
#define CARTPOLE_IX_P_THETA 3
#define CARTPOLE_IU_F 0
#define CARTPOLE_PRM_DT 0
#define CARTPOLE_PRM_MC 1
#define CARTPOLE_PRM_MP 2
#define CARTPOLE_PRM_L 3
#define CARTPOLE_PRM_G 4
#define CARTPOLE_PRM_B 5
#define CARTPOLE_PRM_C 6

#define CARTPOLE_DEFAULT_PRM {0.1, 1.0, 0.1, 0.5, 9.81, 0.1, 0.001}  /* dt, mc, mp, l, g, b, c */
#define CARTPOLE_NEWTON_TOL 1e-12  /* 2-norm of the step residual */
#define CARTPOLE_NEWTON_MAX_ITER 20

/* The model's controller facts (virhc/codegen/model.py; docs/models.md). */
#define CARTPOLE_MODEL_DESCRIPTION "cart-pole: a pole of length l upright on a cart pushed by a force F"
#define CARTPOLE_NY 1  /* tracked outputs y = h(q, prm) */
#define CARTPOLE_NREF 3  /* reference map unknowns [q, nu, lambda] */
#define CARTPOLE_IY_X_TIP 0
#define CARTPOLE_CONFIG_NAMES {"xc", "theta"}
#define CARTPOLE_CONFIG_UNITS {"m", "rad"}
#define CARTPOLE_CONFIG_MEANINGS {"cart position", "pole angle from upright"}
#define CARTPOLE_OUTPUT_NAMES {"x_tip"}
#define CARTPOLE_PARAM_NAMES {"dt", "mc", "mp", "l", "g", "b", "c"}  /* dt first */
#define CARTPOLE_PARAM_UNITS {"s", "kg", "kg", "m", "m/s^2", "N s/m", "N m s/rad"}
#define CARTPOLE_PARAM_MEANINGS {"time step", "cart mass", "pole (tip) mass", "pole length", "gravitational acceleration", "cart friction", "pole joint damping"}

#define CARTPOLE_INPUT_MIN {-20.0}  /* limits per input: position (a force input: force) range */
#define CARTPOLE_INPUT_MAX {20.0}
#define CARTPOLE_INPUT_SPEED_MAX {400.0}  /* |rate| limits */
#define CARTPOLE_INPUT_ACCEL_MAX {HUGE_VAL}  /* |acceleration| limits (planning only) */
#define CARTPOLE_NMEAS 2  /* measured configurations */
#define CARTPOLE_MEASURED {1, 1}  /* per configuration */
#define CARTPOLE_MEAS_STD_DEFAULT {0.001, 0.002}  /* default measurement noise std, per configuration (0 if not measured) */
#define CARTPOLE_FILTER_MEAS_STD {0.002, 0.003}  /* CONFIGURE meas_std default, per configuration */
#define CARTPOLE_FILTER_PROC_STD {0.001, 0.001, 0.01, 0.01}  /* CONFIGURE proc_std default, per state */
#define CARTPOLE_PLAUSIBLE_MIN {-2.0, -1.5707963267948966}  /* plausibility bounds, per configuration */
#define CARTPOLE_PLAUSIBLE_MAX {2.0, 1.5707963267948966}
#define CARTPOLE_NR 2  /* parameters of the built-in reference */
#define CARTPOLE_IR_A 0
#define CARTPOLE_IR_T 1
#define CARTPOLE_REF_PARAM_NAMES {"a", "T"}
#define CARTPOLE_REF_PARAM_UNITS {"m", "s"}
#define CARTPOLE_REF_PARAM_DEFAULT {0.25, 8.0}
#define CARTPOLE_REF_PARAM_MIN {0.0, 1.0}  /* accepted range, per parameter */
#define CARTPOLE_REF_PARAM_MAX {1.0, 3600.0}
#define CARTPOLE_REFERENCE_TOL 1e-12  /* 2-norm of the reference map's KKT residual */
#define CARTPOLE_REFERENCE_MAX_ITER 30

/* Path constraints c(q, u, prm) <= 0 (virhc/codegen/path_constraints.py): the runtime compiles their code only when there are some. */
#define CARTPOLE_PATH_CONSTRAINTS 2  /* c(q, u, prm) <= 0 per stage of a plan */
#define CARTPOLE_IPC_RAIL_MAX 0
#define CARTPOLE_IPC_RAIL_MIN 1
#define CARTPOLE_PATH_CONSTRAINT_NAMES {"rail_max", "rail_min"}
#define CARTPOLE_PATH_CONSTRAINT_SCALES {1.8, 1.8}  /* the barrier's slack is -c / scale */

/* The cost output y(x, u, prm) the output cost weighs (virhc/codegen/cost_output.py; default: the tracked output). */
#define CARTPOLE_NYC 1  /* cost outputs: the length of CONFIGURE y_weight */
#define CARTPOLE_COST_OUTPUT_NAMES {"x_tip"}

#endif /* CARTPOLE_DIMS_H */
