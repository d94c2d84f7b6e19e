/**
 * @file hal.hpp
 * @brief The only interface between the portable control core and a target.
 *
 * The core never touches ttys, sockets, UART registers or clocks: each target
 * implements these functions once: runtime/hal/posix (a tty or pty), runtime/hal/board
 * (the emulated boards' UART and timers), runtime/hal/inproc (the firmware inside the Python
 * binding) and tests/fuzz/fake_hal.cpp (the fuzz harnesses' queued input, fixed clock).
 * All functions are called from the single firmware loop; none may allocate.
 */
#pragma once

#include <cstddef>
#include <cstdint>

namespace virhc::hal {

/** @brief Monotonic time in microseconds since an arbitrary origin (wraps after ~584k years). */
std::uint64_t now_us();

/**
 * @brief Start a timed interval here: durations measured from now on depend only on the
 * work done (the board restarts the sub-microsecond phase of its clock; a no-op on POSIX).
 */
void mark_time();

/** @brief Copy up to @p max received bytes into @p buf without blocking; returns the count. */
std::size_t read(std::uint8_t* buf, std::size_t max);

/** @brief Send @p n bytes; blocks until they are handed to the link. */
void write(const std::uint8_t* buf, std::size_t n);

/** @brief Sleep until input may be available or @p timeout_us has passed (may return early). */
void wait_for_input(std::uint32_t timeout_us);

/** @brief Deepest stack use seen so far in bytes (stack painting), or 0 where unknown. */
std::uint32_t stack_high_water_bytes();

/** @brief Size of the stack region in bytes, or 0 where unknown. */
std::uint32_t stack_size_bytes();

}  // namespace virhc::hal
