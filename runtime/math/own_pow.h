/*
 * Included before the generated C of a build with CMake VIRHC_OWN_POW (the small board builds):
 * CasADi writes pow(x, y); this makes it virhc_pow (own_pow.c), which needs none of newlib's
 * 7.6 KB of pow code and tables.
 */
#ifndef VIRHC_OWN_POW_H
#define VIRHC_OWN_POW_H

#include <math.h>

#ifdef __cplusplus
extern "C" {
#endif
/** @brief pow(x, y) to a few ulp: exp(y log |x|), with pow's special cases and signs. */
double virhc_pow(double x, double y);
#ifdef __cplusplus
}
#endif

#define pow virhc_pow

#endif
