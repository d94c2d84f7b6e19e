// Fake HAL (runtime/hal/hal.hpp) for fuzz_firmware: see fake_hal.hpp.
#include "fake_hal.hpp"

#include <cstring>

#include "hal/hal.hpp"

namespace fake_hal {
namespace {
constexpr std::size_t kQueueCap = 1 << 16;
std::uint8_t g_queue[kQueueCap];
std::size_t g_head = 0, g_tail = 0;  // linear buffer, compacted when drained
std::uint64_t g_clock = 0;
Settings g_settings;
Sink g_out = nullptr;
void* g_out_ctx = nullptr;
Sink g_in = nullptr;
void* g_in_ctx = nullptr;
}  // namespace

void reset(std::uint64_t t0, const Settings& s) {
  g_head = g_tail = 0;
  g_clock = t0;
  g_settings = s;
  g_out = g_in = nullptr;
  g_out_ctx = g_in_ctx = nullptr;
}

void set_settings(const Settings& s) { g_settings = s; }
const Settings& settings() { return g_settings; }

bool feed(const std::uint8_t* bytes, std::size_t n) {
  if (g_head == g_tail) g_head = g_tail = 0;
  if (n > kQueueCap - g_tail) return false;
  std::memcpy(g_queue + g_tail, bytes, n);
  g_tail += n;
  return true;
}

std::size_t pending() { return g_tail - g_head; }

void set_output_sink(Sink sink, void* ctx) {
  g_out = sink;
  g_out_ctx = ctx;
}

void set_input_observer(Sink sink, void* ctx) {
  g_in = sink;
  g_in_ctx = ctx;
}

std::uint64_t peek_clock() { return g_clock; }
void advance(std::uint64_t us) { g_clock += us; }

}  // namespace fake_hal

namespace virhc::hal {

std::uint64_t now_us() {
  fake_hal::g_clock += fake_hal::g_settings.call_us;
  return fake_hal::g_clock;
}

void mark_time() {}

std::size_t read(std::uint8_t* buf, std::size_t max) {
  using namespace fake_hal;
  std::size_t n = pending();
  if (n > max) n = max;
  if (n > g_settings.chunk) n = g_settings.chunk;
  if (n == 0) return 0;
  std::memcpy(buf, g_queue + g_head, n);
  g_head += n;
  g_clock += static_cast<std::uint64_t>(n) * g_settings.byte_us;
  if (g_in) g_in(buf, n, g_in_ctx);
  return n;
}

void write(const std::uint8_t* buf, std::size_t n) {
  using namespace fake_hal;
  if (g_out) g_out(buf, n, g_out_ctx);
}

void wait_for_input(std::uint32_t timeout_us) {
  using namespace fake_hal;
  // Input that is already queued is "there at once"; otherwise the whole timeout passes.
  g_clock += pending() ? 1 : timeout_us;
}

std::uint32_t stack_high_water_bytes() { return 0; }
std::uint32_t stack_size_bytes() { return 0; }

}  // namespace virhc::hal
