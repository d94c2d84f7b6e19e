/**
 * @file selftest_main.cpp
 * @brief Bring-up firmware: answers one-line ASCII requests on UART0 using only hal.hpp.
 *
 *   ping          -> pong
 *   board         -> "<board> <QEMU machine>" it was built for, e.g. "m4f mps2-an386"
 *   time          -> now_us() in decimal
 *   stack         -> "<high-water bytes> <stack size bytes>"
 *   spin N        -> "<elapsed us> <checksum>": N rounds of fixed double-precision work
 *                    (multiply-adds, an 8x8 Eigen product, an 8x8 LLT solve)
 *   idle US       -> sleeps US microseconds in wait_for_input(), replies the elapsed us
 *   fault         -> integer division by zero: UsageFault, reported by the fault handler
 *   anything else -> "err ..."
 * Replies end in CR LF. Formatting is by hand: newlib printf would pull in malloc.
 */
#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "board/fmt.hpp"
#include "hal.hpp"

namespace {

using virhc::board::fmt::Line;
namespace hal = virhc::hal;

void reply(Line& line) {
  line.str("\r\n");
  hal::write(line.data(), line.size());
}

void reply(const char* text) {
  hal::write(reinterpret_cast<const std::uint8_t*>(text), std::strlen(text));
  hal::write(reinterpret_cast<const std::uint8_t*>("\r\n"), 2);
}

/** Parses a whole decimal number; false on anything else or overflow past 10^9. */
bool parse_u32(const char* s, std::uint32_t& out) {
  if (*s == '\0') return false;
  std::uint32_t v = 0;
  for (; *s != '\0'; ++s) {
    if (*s < '0' || *s > '9' || v > 100'000'000u) return false;
    v = v * 10 + static_cast<std::uint32_t>(*s - '0');
  }
  out = v;
  return true;
}

/**
 * Fixed double-precision work, @p rounds times. Each round depends on the previous one
 * so that nothing can be hoisted out of the loop. The product is a lazy (coefficient-
 * based) one: Eigen's GEMM path for 8x8 would link a dead malloc fallback.
 */
double spin(std::uint32_t rounds) {
  using M8 = Eigen::Matrix<double, 8, 8>;
  using V8 = Eigen::Matrix<double, 8, 1>;
  M8 a;
  V8 b;
  double arr[32];
  for (int i = 0; i < 8; ++i) {
    b(i) = 1.0 + 0.125 * i;
    for (int j = 0; j < 8; ++j) a(i, j) = 1.0 / (1.0 + i + j) + (i == j ? 1.0 : 0.0);
  }
  for (int k = 0; k < 32; ++k) arr[k] = 0.03125 * k - 0.5;

  double acc = 0.0;
  for (std::uint32_t r = 0; r < rounds; ++r) {
    for (int k = 0; k < 32; ++k) {
      acc = acc * 0.9990234375 + arr[k] * 1.0009765625;
      arr[k] = arr[k] * 0.999 + acc * 1e-6;
    }
    M8 s = a.lazyProduct(a.transpose());
    s.diagonal().array() += 8.0;  // symmetric positive definite
    const Eigen::LLT<M8> llt(s);
    const V8 x = llt.solve(b);
    b = 0.5 * (b + x) + V8::Constant(0.25);
    a.diagonal() += 1e-3 * x;
    acc += x.sum();
  }
  return acc;
}

std::uint64_t bits_of(double v) {
  std::uint64_t u;
  std::memcpy(&u, &v, sizeof u);
  return u;
}

}  // namespace

/** Out of line and unspecialised, so that a test can match the fault PC to this symbol. */
extern "C" __attribute__((noipa)) std::uint32_t virhc_selftest_divide(std::uint32_t n,
                                                                      std::uint32_t d) {
  return n / d;
}

namespace {

void handle(const char* cmd) {
  char buf[96];
  Line line(buf, sizeof buf);
  std::uint32_t n = 0;
  if (std::strcmp(cmd, "ping") == 0) {
    reply("pong");
  } else if (std::strcmp(cmd, "time") == 0) {
    reply(line.dec(hal::now_us()));
  } else if (std::strcmp(cmd, "stack") == 0) {
    reply(line.dec(hal::stack_high_water_bytes()).put(' ').dec(hal::stack_size_bytes()));
  } else if (std::strncmp(cmd, "spin ", 5) == 0 && parse_u32(cmd + 5, n)) {
    const std::uint64_t t0 = hal::now_us();
    const double checksum = spin(n);
    const std::uint64_t t1 = hal::now_us();
    reply(line.dec(t1 - t0).put(' ').hex(bits_of(checksum), 16));
  } else if (std::strncmp(cmd, "idle ", 5) == 0 && parse_u32(cmd + 5, n)) {
    const std::uint64_t t0 = hal::now_us();
    std::uint64_t elapsed = 0;
    while (elapsed < n) {
      hal::wait_for_input(static_cast<std::uint32_t>(n - elapsed));
      elapsed = hal::now_us() - t0;
    }
    reply(line.dec(elapsed));
  } else if (std::strcmp(cmd, "board") == 0) {
    reply(VIRHC_BOARD_NAME " " VIRHC_BOARD_MACHINE);
  } else if (std::strcmp(cmd, "fault") == 0) {
    volatile std::uint32_t zero = 0;  // DIV_0_TRP is on: this traps (UsageFault)
    reply(line.str("err no fault: ").dec(virhc_selftest_divide(1, zero)));
  } else {
    reply("err unknown command (ping, board, time, stack, spin N, idle US, fault)");
  }
}

}  // namespace

int main() {
  char cmd[64];
  std::size_t len = 0;
  bool overflow = false;
  for (;;) {
    // One byte per wait: the path from the last wait_for_input() (which restarts the
    // clock's phase) to a command is then the same however the bytes were batched, and
    // `spin N` reports the same time on every run.
    hal::wait_for_input(1'000'000);
    std::uint8_t c;
    if (hal::read(&c, 1) != 1 || c == '\r') continue;
    if (c != '\n') {
      if (len + 1 < sizeof cmd) {
        cmd[len++] = static_cast<char>(c);
      } else {
        overflow = true;
      }
      continue;
    }
    cmd[len] = '\0';
    if (overflow) {
      reply("err line too long");
    } else if (len > 0) {
      handle(cmd);
    }
    len = 0;
    overflow = false;
  }
}
