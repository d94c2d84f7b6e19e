/**
 * @file stack.cpp
 * @brief Stack use from painting: Reset_Handler fills the stack region with
 *        VIRHC_BOARD_STACK_PAINT before anything runs on it.
 */
#include <cstdint>

#include "../hal.hpp"
#include "board_layout.h"

extern "C" std::uint32_t __stack_bottom[], __stack_top[];  // mps2_sections.ld

namespace virhc::hal {

// Scans up from the bottom of the stack (it grows down) to the first overwritten word.
// The cost grows with the unused part of the stack (about 3 instructions per free word:
// ~50k for an untouched 64 KiB stack), so call it from telemetry, not every cycle.
std::uint32_t stack_high_water_bytes() {
  const volatile std::uint32_t* p = __stack_bottom;
  while (p < __stack_top && *p == VIRHC_BOARD_STACK_PAINT) ++p;
  return static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(__stack_top) -
                                    reinterpret_cast<std::uintptr_t>(p));
}

std::uint32_t stack_size_bytes() {
  return static_cast<std::uint32_t>(reinterpret_cast<std::uintptr_t>(__stack_top) -
                                    reinterpret_cast<std::uintptr_t>(__stack_bottom));
}

}  // namespace virhc::hal
