/* GENERATED FILE - DO NOT EDIT.
 * Written by virhc codegen (generator version 1, CasADi 3.8.2)
 * from model "crane" (hash b94bb8712ec8d863).
 * Regenerate with `python -m codegen`; `python -m codegen --check` tells if stale.
 */

#ifndef CRANE_DIMS_H
#define CRANE_DIMS_H

#define CRANE_GENERATOR_VERSION 1  /* emitted interface version */
#define CRANE_MODEL_NAME "crane"
#define CRANE_MODEL_HASH "b94bb8712ec8d863"  /* hash of the symbolic model */
#define CRANE_MODEL_HASH_U64 0xb94bb8712ec8d863ULL

#define CRANE_NQ 4  /* configurations, dynamic first */
#define CRANE_ND 2  /* dynamic configurations */
#define CRANE_NK 2  /* kinematic configurations */
#define CRANE_NC 1  /* holonomic constraints */
#define CRANE_NX 8  /* state [q, p, v] */
#define CRANE_NU 2  /* input u_k = rho_{k+1} */
#define CRANE_NW 3  /* step unknowns [q2_dyn, lambda] */
#define CRANE_NPRM 5  /* run-time parameters, dt first */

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

#endif /* CRANE_DIMS_H */
