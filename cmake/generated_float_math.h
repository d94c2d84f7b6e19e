/*
 * Included before the generated C of a float build (CMake VIRHC_REAL=float): CasADi writes
 * sin(x), sqrt(x), ...; with casadi_real = float those would promote to double, which a
 * single-precision FPU computes in software. After <math.h> the names become the float
 * functions (newlib's <tgmath.h> does not compile with GCC 12's type-generic builtin).
 */
#include <math.h>

#define sin sinf
#define cos cosf
#define tan tanf
#define asin asinf
#define acos acosf
#define atan atanf
#define atan2 atan2f
#define sinh sinhf
#define cosh coshf
#define tanh tanhf
#define exp expf
#define log logf
#define sqrt sqrtf
#define pow powf
#define fabs fabsf
#define fmin fminf
#define fmax fmaxf
#define floor floorf
#define ceil ceilf
#define copysign copysignf
#define erf erff
