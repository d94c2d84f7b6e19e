// The in-process HAL (hal_inproc.hpp): memory for the line, CLOCK_MONOTONIC for time.
#include "hal_inproc.hpp"

#include <time.h>

#include <cstring>
#include <vector>

#include "hal/hal.hpp"

namespace virhc::inproc {

namespace {
// Host-side storage: the buffers grow with what the host sends between polls (a board's
// UART ring would drop instead; a host has the memory and dropping would only hide bugs).
std::vector<std::uint8_t> g_rx;
std::size_t g_rx_head = 0;  // bytes of g_rx already read by the firmware
std::vector<std::uint8_t> g_tx;
}  // namespace

void rx_append(const std::uint8_t* data, std::size_t n) {
  if (g_rx_head == g_rx.size()) {  // all read: start over instead of growing forever
    g_rx.clear();
    g_rx_head = 0;
  }
  g_rx.insert(g_rx.end(), data, data + n);
}

std::size_t tx_size() { return g_tx.size(); }

std::size_t take_tx(std::uint8_t* out, std::size_t max) {
  const std::size_t n = g_tx.size() < max ? g_tx.size() : max;
  if (n) std::memcpy(out, g_tx.data(), n);
  g_tx.erase(g_tx.begin(), g_tx.begin() + static_cast<std::ptrdiff_t>(n));
  return n;
}

void clear() {
  g_rx.clear();
  g_rx_head = 0;
  g_tx.clear();
}

}  // namespace virhc::inproc

namespace virhc::hal {

// now_us, mark_time: runtime/hal/posix/monotonic_clock.cpp

std::size_t read(std::uint8_t* buf, std::size_t max) {
  const std::size_t avail = inproc::g_rx.size() - inproc::g_rx_head;
  const std::size_t n = avail < max ? avail : max;
  if (n) std::memcpy(buf, inproc::g_rx.data() + inproc::g_rx_head, n);
  inproc::g_rx_head += n;
  return n;
}

void write(const std::uint8_t* buf, std::size_t n) { inproc::g_tx.insert(inproc::g_tx.end(), buf, buf + n); }

void wait_for_input(std::uint32_t timeout_us) {
  // Nobody can append to RX while the firmware runs (the host called it), so waiting for
  // input is waiting out the timeout: real time passes, as it would on a quiet line.
  if (inproc::g_rx_head != inproc::g_rx.size() || timeout_us == 0) return;
  timespec ts{static_cast<time_t>(timeout_us / 1000000u), static_cast<long>(timeout_us % 1000000u) * 1000};
  nanosleep(&ts, nullptr);
}

std::uint32_t stack_high_water_bytes() { return 0; }
std::uint32_t stack_size_bytes() { return 0; }

}  // namespace virhc::hal
