/* GENERATED FILE - DO NOT EDIT.
 * Written by virhc codegen (generator version 4, CasADi 3.8.2)
 * from model "crane3d" (hash 92b793eb74a5770a).
 * Regenerate with `python -m virhc codegen`; `python -m virhc codegen --check` tells if stale.
 */

#ifndef CRANE3D_DIMS_H
#define CRANE3D_DIMS_H

#define CRANE3D_GENERATOR_VERSION 4  /* emitted interface version */
#define CRANE3D_MODEL_NAME "crane3d"
#define CRANE3D_MODEL_HASH "92b793eb74a5770a"  /* hash of the symbolic model */
#define CRANE3D_MODEL_HASH_U64 0x92b793eb74a5770aULL

#define CRANE3D_NQ 6  /* configurations, dynamic first */
#define CRANE3D_ND 3  /* dynamic configurations */
#define CRANE3D_NK 3  /* kinematic configurations */
#define CRANE3D_NC 1  /* holonomic constraints */
#define CRANE3D_NX 12  /* state [q, p, v] */
#define CRANE3D_NF 0  /* force inputs */
#define CRANE3D_NU 3  /* input u_k = [rho_{k+1}, f_k]: kinematic configurations, then forces */
#define CRANE3D_NW 4  /* step unknowns [q2_dyn, lambda] */
#define CRANE3D_NPRM 5  /* run-time parameters, dt first */
#define CRANE3D_KINEMATIC_ROWS_SEPARATE 1  /* A, B rows q_kin,i and v_i: nonzero only in columns q_kin,i, v_i and u_i */
#define CRANE3D_VELOCITY_COLUMNS_ZERO 1  /* A's columns v: zero (no row reads v) */

#define CRANE3D_IX_XM 0
#define CRANE3D_IX_YM 1
#define CRANE3D_IX_ZM 2
#define CRANE3D_IX_XR 3
#define CRANE3D_IX_ZR 4
#define CRANE3D_IX_R 5
#define CRANE3D_IX_P_XM 6
#define CRANE3D_IX_P_YM 7
#define CRANE3D_IX_P_ZM 8
#define CRANE3D_IX_V_XR 9
#define CRANE3D_IX_V_ZR 10
#define CRANE3D_IX_V_R 11
#define CRANE3D_IU_XR 0
#define CRANE3D_IU_ZR 1
#define CRANE3D_IU_R 2
#define CRANE3D_PRM_DT 0
#define CRANE3D_PRM_M 1
#define CRANE3D_PRM_G 2
#define CRANE3D_PRM_C 3
#define CRANE3D_PRM_H0 4

#define CRANE3D_DEFAULT_PRM {0.1, 0.1244, 9.81, 0.05, 1.0}  /* dt, m, g, c, h0 */
#define CRANE3D_NEWTON_TOL 1e-12  /* 2-norm of the step residual */
#define CRANE3D_NEWTON_MAX_ITER 20

/* The model's controller facts (virhc/codegen/model.py; docs/models.md). */
#define CRANE3D_MODEL_DESCRIPTION "gantry crane: payload (xm, ym, zm) on a rope of length r from a hook at (xr, h0, zr)"
#define CRANE3D_NY 3  /* tracked outputs y = h(q, prm) */
#define CRANE3D_NREF 10  /* reference map unknowns [q, nu, lambda] */
#define CRANE3D_IY_XM 0
#define CRANE3D_IY_YM 1
#define CRANE3D_IY_ZM 2
#define CRANE3D_CONFIG_NAMES {"xm", "ym", "zm", "xr", "zr", "r"}
#define CRANE3D_CONFIG_UNITS {"m", "m", "m", "m", "m", "m"}
#define CRANE3D_CONFIG_MEANINGS {"payload x", "payload height", "payload z", "hook x (gantry)", "hook z (trolley)", "rope length"}
#define CRANE3D_OUTPUT_NAMES {"xm", "ym", "zm"}
#define CRANE3D_PARAM_NAMES {"dt", "m", "g", "c", "h0"}  /* dt first */
#define CRANE3D_PARAM_UNITS {"s", "kg", "m/s^2", "N s/m", "m"}
#define CRANE3D_PARAM_MEANINGS {"time step", "payload mass", "gravitational acceleration", "linear damping on the payload velocity", "gantry height"}

#define CRANE3D_INPUT_MIN {-1.0, -1.0, 0.3}  /* limits per input: position (a force input: force) range */
#define CRANE3D_INPUT_MAX {1.0, 1.0, 1.5}
#define CRANE3D_INPUT_SPEED_MAX {3.0, 3.0, 2.0}  /* |rate| limits */
#define CRANE3D_INPUT_ACCEL_MAX {20.0, 20.0, 20.0}  /* |acceleration| limits (planning only) */
#define CRANE3D_NMEAS 6  /* measured configurations */
#define CRANE3D_MEASURED {1, 1, 1, 1, 1, 1}  /* per configuration */
#define CRANE3D_MEAS_STD_DEFAULT {0.002, 0.002, 0.002, 0.0005, 0.0005, 0.0005}  /* default measurement noise std, per configuration (0 if not measured) */
#define CRANE3D_FILTER_MEAS_STD {0.003, 0.003, 0.003, 0.001, 0.001, 0.001}  /* CONFIGURE meas_std default, per configuration */
#define CRANE3D_FILTER_PROC_STD {0.001, 0.001, 0.001, 0.001, 0.001, 0.001, 0.005, 0.005, 0.005, 0.01, 0.01, 0.01}  /* CONFIGURE proc_std default, per state */
#define CRANE3D_PLAUSIBLE_MIN {-5.0, -5.0, -5.0, -1.25, -1.25, 0.001}  /* plausibility bounds, per configuration */
#define CRANE3D_PLAUSIBLE_MAX {5.0, 5.0, 5.0, 1.25, 1.25, 1.75}
#define CRANE3D_NR 5  /* parameters of the built-in reference */
#define CRANE3D_IR_AX 0
#define CRANE3D_IR_AZ 1
#define CRANE3D_IR_DY 2
#define CRANE3D_IR_T 3
#define CRANE3D_IR_R0 4
#define CRANE3D_REF_PARAM_NAMES {"ax", "az", "dy", "T", "r0"}
#define CRANE3D_REF_PARAM_UNITS {"m", "m", "m", "s", "m"}
#define CRANE3D_REF_PARAM_DEFAULT {0.4, 0.25, 0.2, 12.0, 1.0}
#define CRANE3D_REF_PARAM_MIN {0.0, 0.0, -2.0, 0.5, 0.001}  /* accepted range, per parameter */
#define CRANE3D_REF_PARAM_MAX {5.0, 5.0, 2.0, 3600.0, 5.0}
#define CRANE3D_REFERENCE_TOL 1e-12  /* 2-norm of the reference map's KKT residual */
#define CRANE3D_REFERENCE_MAX_ITER 30

/* Path constraints c(q, u, prm) <= 0 (virhc/codegen/path_constraints.py): the runtime compiles their code only when there are some. */
#define CRANE3D_PATH_CONSTRAINTS 0  /* c(q, u, prm) <= 0 per stage of a plan */

/* The cost output y(x, u, prm) the output cost weighs (virhc/codegen/cost_output.py; default: the tracked output). */
#define CRANE3D_NYC 3  /* cost outputs: the length of CONFIGURE y_weight */
#define CRANE3D_COST_OUTPUT_NAMES {"xm", "ym", "zm"}

#endif /* CRANE3D_DIMS_H */
