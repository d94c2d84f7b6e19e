/*
 * pow(x, y) as exp(y log x) for the small board builds (CMake VIRHC_OWN_POW): the generated
 * code of the crane calls pow twice (its built-in superellipse's |cos|^(2/n)), and newlib's pow
 * links 7.6 KB of code and tables (pow, __pow_log_data, __exp_data) that a 64 KiB image cannot
 * spare. log and exp below are range-reduced series, each to about 1 ulp; y log x's own rounding
 * then carries into the result, about (|y log x| + a few) ulp: 2.9e-15 relative at worst where
 * the reference calls it (x in [0, 1], y = 2 / n), measured by tests/cpp/test_own_pow.cpp.
 */
#include "own_pow.h"

#undef pow

/* log z for a finite z > 0: z = m 2^e, m in [sqrt(1/2), sqrt(2)), log m = 2 atanh(s) with
 * s = (m - 1) / (m + 1), |s| <= 0.172, by its series to s^23 (s^24 < 1e-18). */
static double log_positive(double z) {
  int e = 0;
  double m = frexp(z, &e);
  if (m < 0.70710678118654752) {
    m *= 2.0;
    --e;
  }
  const double s = (m - 1.0) / (m + 1.0), s2 = s * s;
  double series = 1.0 / 23.0;
  for (int k = 21; k >= 1; k -= 2) series = 1.0 / k + s2 * series;
  return e * 0.69314718055994530942 + 2.0 * s * series;
}

/* e^x: x = k ln 2 + r with |r| <= ln 2 / 2 (ln 2 in two parts, so r keeps its digits), e^r by
 * its Taylor series to r^15 (0.347^16 / 16! < 1e-20), then scaled by 2^k. */
static double exp_any(double x) {
  if (x > 709.8) return HUGE_VAL;
  if (x < -745.2) return 0.0;
  const double k = nearbyint(x * 1.4426950408889634074);
  const double r = (x - k * 6.93147180369123816490e-01) - k * 1.90821492927058770002e-10;
  double term = 1.0, sum = 1.0;
  for (int n = 1; n <= 15; ++n) {
    term *= r / n;
    sum += term;
  }
  return ldexp(sum, (int)k);
}

static int is_odd_integer(double y) {
  const double half = 0.5 * y;
  return y == floor(y) && half != floor(half);
}

double virhc_pow(double x, double y) {
  if (y == 0.0 || x == 1.0) return 1.0;
  if (isnan(x) || isnan(y)) return NAN;
  if (x < 0.0) {
    if (y != floor(y)) return NAN; /* a negative base to a non-integer power */
    const double p = virhc_pow(-x, y);
    return is_odd_integer(y) ? -p : p;
  }
  if (x == 0.0) return y > 0.0 ? 0.0 : HUGE_VAL;
  if (isinf(x)) return y > 0.0 ? HUGE_VAL : 0.0;
  if (isinf(y)) return (x > 1.0) == (y > 0.0) ? HUGE_VAL : 0.0;
  return exp_any(y * log_positive(x));
}
