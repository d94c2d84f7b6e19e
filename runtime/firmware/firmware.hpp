/**
 * @file firmware.hpp
 * @brief The firmware loop: frames in, control core, frames out, watchdog.
 *
 * Portable: it talks to the world only through virhc::hal. The POSIX main
 * (runtime/hal/posix) and the board main (runtime/hal/board) both call it.
 */
#pragma once

#include <cstdint>

#include "protocol_enums.hpp"

namespace virhc::firmware {

/** @brief Which build this is, reported in INFO. */
using Target = proto::Target;

/** @brief Set up the control core (before poll()); called again, it resets everything to power-up. */
void init(Target target);

/** @brief Handle every byte received so far and the watchdog; waits at most @p wait_us for input. */
void poll(std::uint32_t wait_us);

/** @brief Send a LOG frame (e.g. from a fault handler). */
void send_log(std::uint8_t level, const char* text);

}  // namespace virhc::firmware
