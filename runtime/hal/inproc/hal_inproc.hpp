/**
 * @file hal_inproc.hpp
 * @brief The in-process HAL: the firmware's serial line as two byte buffers in memory, the
 * real monotonic clock.
 *
 * For a firmware linked into a host process (the Python module virhc_core_<model>): the host
 * appends what it sends to RX, runs the firmware loop, and takes what the loop wrote from TX.
 * There is one firmware and so one pair of buffers per process image; not thread-safe, the
 * caller serializes (the Python binding holds the GIL around each exchange).
 */
#pragma once

#include <cstddef>
#include <cstdint>

namespace virhc::inproc {

/** @brief Append @p n bytes to what the firmware will read. */
void rx_append(const std::uint8_t* data, std::size_t n);

/** @brief Bytes the firmware has written since the last take_tx(); copied into @p out up to @p max. */
std::size_t tx_size();
std::size_t take_tx(std::uint8_t* out, std::size_t max);

/** @brief Drop both buffers (a firmware re-init is a power-up: nothing in flight survives). */
void clear();

}  // namespace virhc::inproc
