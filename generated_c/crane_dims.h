/* GENERATED FILE - DO NOT EDIT.
 * Written by virhc codegen (generator version 4, CasADi 3.8.2)
 * from model "crane" (hash b2638d15f30ee2ba).
 * Regenerate with `python -m virhc codegen`; `python -m virhc codegen --check` tells if stale.
 */

#ifndef CRANE_DIMS_H
#define CRANE_DIMS_H

#define CRANE_GENERATOR_VERSION 4  /* emitted interface version */
#define CRANE_MODEL_NAME "crane"
#define CRANE_MODEL_HASH "b2638d15f30ee2ba"  /* hash of the symbolic model */
#define CRANE_MODEL_HASH_U64 0xb2638d15f30ee2baULL

#define CRANE_NQ 4  /* configurations, dynamic first */
#define CRANE_ND 2  /* dynamic configurations */
#define CRANE_NK 2  /* kinematic configurations */
#define CRANE_NC 1  /* holonomic constraints */
#define CRANE_NX 8  /* state [q, p, v] */
#define CRANE_NF 0  /* force inputs */
#define CRANE_NU 2  /* input u_k = [rho_{k+1}, f_k]: kinematic configurations, then forces */
#define CRANE_NW 3  /* step unknowns [q2_dyn, lambda] */
#define CRANE_NPRM 5  /* run-time parameters, dt first */
#define CRANE_KINEMATIC_ROWS_SEPARATE 1  /* A, B rows q_kin,i and v_i: nonzero only in columns q_kin,i, v_i and u_i */
#define CRANE_VELOCITY_COLUMNS_ZERO 1  /* A's columns v: zero (no row reads v) */

#define CRANE_IX_XM 0
#define CRANE_IX_YM 1
#define CRANE_IX_XR 2
#define CRANE_IX_R 3
#define CRANE_IX_P_XM 4
#define CRANE_IX_P_YM 5
#define CRANE_IX_V_XR 6
#define CRANE_IX_V_R 7
#define CRANE_IU_XR 0
#define CRANE_IU_R 1
#define CRANE_PRM_DT 0
#define CRANE_PRM_M 1
#define CRANE_PRM_G 2
#define CRANE_PRM_C 3
#define CRANE_PRM_H0 4

#define CRANE_DEFAULT_PRM {0.1, 0.1244, 9.81, 0.05, 1.0}  /* dt, m, g, c, h0 */
#define CRANE_NEWTON_TOL 1e-12  /* 2-norm of the step residual */
#define CRANE_NEWTON_MAX_ITER 20

/* The model's controller facts (virhc/codegen/model.py; docs/models.md). */
#define CRANE_MODEL_DESCRIPTION "planar crane: payload (xm, ym) hanging from robot xr at height h0 on a string of length r"
#define CRANE_NY 2  /* tracked outputs y = h(q, prm) */
#define CRANE_NREF 7  /* reference map unknowns [q, nu, lambda] */
#define CRANE_IY_XM 0
#define CRANE_IY_YM 1
#define CRANE_CONFIG_NAMES {"xm", "ym", "xr", "r"}
#define CRANE_CONFIG_UNITS {"m", "m", "m", "m"}
#define CRANE_CONFIG_MEANINGS {"payload horizontal position", "payload height", "robot position on the rail", "string length"}
#define CRANE_OUTPUT_NAMES {"xm", "ym"}
#define CRANE_PARAM_NAMES {"dt", "m", "g", "c", "h0"}  /* dt first */
#define CRANE_PARAM_UNITS {"s", "kg", "m/s^2", "N s/m", "m"}
#define CRANE_PARAM_MEANINGS {"time step", "payload mass", "gravitational acceleration", "linear damping on the payload velocity", "rail height"}

#define CRANE_INPUT_MIN {-1.0, 0.3}  /* limits per input: position (a force input: force) range */
#define CRANE_INPUT_MAX {1.0, 1.5}
#define CRANE_INPUT_SPEED_MAX {3.0, 2.0}  /* |rate| limits */
#define CRANE_INPUT_ACCEL_MAX {20.0, 20.0}  /* |acceleration| limits (planning only) */
#define CRANE_NMEAS 4  /* measured configurations */
#define CRANE_MEASURED {1, 1, 1, 1}  /* per configuration */
#define CRANE_MEAS_STD_DEFAULT {0.002, 0.002, 0.0005, 0.0005}  /* default measurement noise std, per configuration (0 if not measured) */
#define CRANE_FILTER_MEAS_STD {0.003, 0.003, 0.001, 0.001}  /* CONFIGURE meas_std default, per configuration */
#define CRANE_FILTER_PROC_STD {0.001, 0.001, 0.001, 0.001, 0.005, 0.005, 0.1, 0.1}  /* CONFIGURE proc_std default, per state */
#define CRANE_PLAUSIBLE_MIN {-5.0, -5.0, -1.25, 0.001}  /* plausibility bounds, per configuration */
#define CRANE_PLAUSIBLE_MAX {5.0, 5.0, 1.25, 1.75}
#define CRANE_NR 5  /* parameters of the built-in reference */
#define CRANE_IR_RX 0
#define CRANE_IR_RY 1
#define CRANE_IR_N 2
#define CRANE_IR_TPER 3
#define CRANE_IR_R0 4
#define CRANE_REF_PARAM_NAMES {"rx", "ry", "n", "tper", "r0"}
#define CRANE_REF_PARAM_UNITS {"m", "m", "-", "s", "m"}
#define CRANE_REF_PARAM_DEFAULT {0.5, 0.125, 2.5, 10.0, 1.0}
#define CRANE_REF_PARAM_MIN {0.0, 0.0, 0.1, 0.1, 0.001}  /* accepted range, per parameter */
#define CRANE_REF_PARAM_MAX {5.0, 5.0, 100.0, 3600.0, 5.0}
#define CRANE_REFERENCE_TOL 1e-12  /* 2-norm of the reference map's KKT residual */
#define CRANE_REFERENCE_MAX_ITER 30

/* Path constraints c(q, u, prm) <= 0 (virhc/codegen/path_constraints.py): the runtime compiles their code only when there are some. */
#define CRANE_PATH_CONSTRAINTS 0  /* c(q, u, prm) <= 0 per stage of a plan */

/* The cost output y(x, u, prm) the output cost weighs (virhc/codegen/cost_output.py; default: the tracked output). */
#define CRANE_NYC 2  /* cost outputs: the length of CONFIGURE y_weight */
#define CRANE_COST_OUTPUT_NAMES {"xm", "ym"}

#endif /* CRANE_DIMS_H */
