/**
 * @file int64_to_double.cpp
 * @brief uint64 -> double on the FPU, replacing libgcc's software routine (CMake
 *        VIRHC_BOARD_FPU_UL2D, for builds that must fit a small flash).
 *
 * FPv5 converts 32-bit integers only, so the compiler calls __aeabi_ul2d for the microsecond
 * differences the receding horizon turns into doubles, and libgcc's version brings its
 * whole software double-precision adder (840 B more text than this). Here: hi * 2^32 is exact, and the
 * one rounding of hi * 2^32 + lo is the correctly rounded result, as libgcc's: same bits.
 */
#include <cstdint>

// The run-time ABI helpers use the base (integer-register) calling convention.
extern "C" __attribute__((pcs("aapcs"))) double __aeabi_ul2d(std::uint64_t v) {
  const auto hi = static_cast<std::uint32_t>(v >> 32);
  const auto lo = static_cast<std::uint32_t>(v);
  return static_cast<double>(hi) * 4294967296.0 + static_cast<double>(lo);
}
