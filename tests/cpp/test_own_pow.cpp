// runtime/math/own_pow.c (the small board builds' pow) against the C library's, on a grid
// that covers where the generated superellipse calls it and far beyond, and pow's special
// cases (C99 Annex F) that a plausible argument could reach.
#include <cmath>
#include <limits>

#include "check.hpp"
#include "own_pow.h"

#undef pow

namespace {

double relative_error(double got, double want) {
  if (got == want) return 0.0;
  return std::fabs(got - want) / std::fabs(want);
}

}  // namespace

TEST(own_pow_matches_the_c_library_where_the_reference_calls_it) {
  // |cos|, |sin| in [0, 1] to the power 2 / n, n in [0.5, 10]: within 1e-14 relative
  // (2.9e-15 measured, 13 ulp).
  double worst = 0.0;
  for (int i = 1; i <= 1000; ++i) {
    const double x = i / 1000.0;
    for (double n = 0.5; n <= 10.0; n += 0.25) worst = std::fmax(worst, relative_error(virhc_pow(x, 2.0 / n), std::pow(x, 2.0 / n)));
  }
  CHECK(worst < 1e-14);
}

TEST(own_pow_matches_the_c_library_over_wide_ranges) {
  // exp(y log x) carries y log x's rounding into the result: an error of about
  // (|y log x| + a few) ulp, so the bound grows with it (1.7e-13 measured at |y log x| = 620).
  double worst = 0.0;
  for (double e = -300.0; e <= 300.0; e += 7.3) {
    const double x = std::pow(10.0, e) * 1.2345;
    for (double y = -3.0; y <= 3.0; y += 0.37) {
      const double want = std::pow(x, y);
      if (!std::isfinite(want) || want < 1e-300) continue;
      const double allowed = 4e-16 * (std::fabs(y * std::log(x)) + 10.0);
      worst = std::fmax(worst, relative_error(virhc_pow(x, y), want) / allowed);
    }
  }
  CHECK(worst < 1.0);
}

TEST(own_pow_special_cases) {
  const double inf = std::numeric_limits<double>::infinity();
  CHECK(virhc_pow(0.0, 2.5) == 0.0 && virhc_pow(0.0, -1.0) == inf && virhc_pow(5.0, 0.0) == 1.0);
  CHECK(virhc_pow(1.0, NAN) == 1.0 && std::isnan(virhc_pow(NAN, 2.0)) && std::isnan(virhc_pow(2.0, NAN)));
  CHECK(std::isnan(virhc_pow(-2.0, 0.5)));
  CHECK_NEAR(virhc_pow(-2.0, 3.0), -8.0, 1e-14);
  CHECK_NEAR(virhc_pow(-2.0, 2.0), 4.0, 1e-14);
  CHECK(virhc_pow(inf, 2.0) == inf && virhc_pow(inf, -2.0) == 0.0);
  CHECK(virhc_pow(2.0, inf) == inf && virhc_pow(0.5, inf) == 0.0 && virhc_pow(2.0, -inf) == 0.0);
  CHECK(virhc_pow(10.0, 400.0) == inf && virhc_pow(10.0, -400.0) == 0.0);
}

VIRHC_TEST_MAIN
