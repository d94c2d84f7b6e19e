// A fake HAL for the fuzz harnesses: input from a queue the harness fills, output to a
// sink the harness checks, and a deterministic clock (no real time anywhere).
#pragma once

#include <cstddef>
#include <cstdint>

namespace fake_hal {

using Sink = void (*)(const std::uint8_t* bytes, std::size_t n, void* ctx);

struct Settings {
  std::uint32_t call_us = 50;    ///< every now_us() call advances the clock by this
  std::uint32_t byte_us = 87;    ///< every byte read() hands out (115200 baud: 87 us)
  std::size_t chunk = 64;        ///< read() hands out at most this many bytes per call
};

/** @brief Back to power-up: empty queues, clock at @p t0, no sinks. */
void reset(std::uint64_t t0, const Settings& s);
void set_settings(const Settings& s);
const Settings& settings();

/** @brief Queue bytes for read(). Returns false (nothing queued) when the queue is full. */
bool feed(const std::uint8_t* bytes, std::size_t n);
std::size_t pending();

/** @brief Where write() delivers (the checker), and an observer of every byte read() hands out. */
void set_output_sink(Sink sink, void* ctx);
void set_input_observer(Sink sink, void* ctx);

/** @brief The clock without advancing it; advance it by @p us. */
std::uint64_t peek_clock();
void advance(std::uint64_t us);

}  // namespace fake_hal
