/* GENERATED FILE - DO NOT EDIT.
 * Written by virhc codegen (generator version 1, CasADi 3.8.2)
 * from model "pendcart" (hash 8a94f075a94ea3c2).
 * Regenerate with `python -m codegen`; `python -m codegen --check` tells if stale.
 */

#ifndef PENDCART_DIMS_H
#define PENDCART_DIMS_H

#define PENDCART_GENERATOR_VERSION 1  /* emitted interface version */
#define PENDCART_MODEL_NAME "pendcart"
#define PENDCART_MODEL_HASH "8a94f075a94ea3c2"  /* hash of the symbolic model */
#define PENDCART_MODEL_HASH_U64 0x8a94f075a94ea3c2ULL

#define PENDCART_NQ 2  /* configurations, dynamic first */
#define PENDCART_ND 1  /* dynamic configurations */
#define PENDCART_NK 1  /* kinematic configurations */
#define PENDCART_NC 0  /* holonomic constraints */
#define PENDCART_NX 4  /* state [q, p, v] */
#define PENDCART_NU 1  /* input u_k = rho_{k+1} */
#define PENDCART_NW 1  /* step unknowns [q2_dyn, lambda] */
#define PENDCART_NPRM 5  /* run-time parameters, dt first */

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

#endif /* PENDCART_DIMS_H */
