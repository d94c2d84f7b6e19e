/**
 * @file clock.cpp
 * @brief hal::now_us() from the FPGAIO 25 MHz counter, with its sub-microsecond phase
 *        restarted on TIMER0 by wait_for_input().
 *
 * Why the FPGAIO counter and not SysTick: it is 32 bits wide (SysTick is 24 bits and
 * would wrap every 0.67 s at 25 MHz, needing an interrupt to count wraps; interrupts
 * would then land inside timed code). A 32-bit counter wraps every 2^32 / 25 MHz =
 * 171.8 s, so the 64-bit extension below is exact as long as now_us() or
 * wait_for_input() runs at least once every 171 s (every firmware loop does).
 *
 * Why TIMER0 as well: under `qemu -icount` time is the instruction count, so the
 * instructions between two now_us() calls are deterministic, but the board wakes from
 * WFI at a host-dependent instant, i.e. at a random phase of the microsecond grid, and a
 * difference of two floored microsecond values would then come out one apart from run to
 * run. Writing TIMER0's VALUE restarts its tick grid at that exact instruction, so each
 * wait_for_input() ends by restarting it (clock_anchor()), and now_us() is
 *   max(floor(FPGAIO time at the anchor, in us), last value returned)
 *     + floor(TIMER0 time since the anchor, in us).
 * Elapsed times measured after a wait_for_input() are then a function of the instructions
 * executed only. The clock stays monotonic (enforced below) and lags true time by < 2 us.
 */
#include <cstdint>

#include "../hal.hpp"
#include "board_internal.hpp"
#include "mps2_an500_regs.hpp"

extern "C" std::uint32_t g_anchor_fpga_raw;
namespace virhc::board {
namespace {

/** A 32-bit tick counter extended into whole microseconds plus leftover ticks. */
struct TickAccumulator {
  std::uint32_t last = 0;  ///< raw value at the previous read
  std::uint64_t us = 0;    ///< whole microseconds accumulated
  std::uint32_t rem = 0;   ///< ticks not yet making a whole microsecond (< 25)

  /** Add @p ticks elapsed since the previous read (at most 2^32 - 1: one read per 171 s). */
  void add(std::uint32_t ticks) {
    us += ticks / reg::kTicksPerUs;
    rem += ticks % reg::kTicksPerUs;
    if (rem >= reg::kTicksPerUs) {
      rem -= reg::kTicksPerUs;
      ++us;
    }
  }
};

TickAccumulator g_fpga;       // FPGAIO counter (counts up) since clock_init()
TickAccumulator g_since;      // TIMER0 (counts down) since the last anchor
std::uint64_t g_anchor_us = 0;  // g_fpga.us at the last anchor
std::uint64_t g_last_us = 0;    // last value returned, for monotonicity

constexpr std::uint32_t kTimerFull = 0xFFFFFFFFu;

void track_fpga() {
  const std::uint32_t raw = reg::at(reg::kFpgaioCounter);
  g_fpga.add(raw - g_fpga.last);  // modular: correct across one wrap
  g_fpga.last = raw;
}

void restart_timer0() {
  reg::at(reg::kTimer0 + reg::kTimerValue) = kTimerFull;
  g_since = TickAccumulator{kTimerFull, 0, 0};
}

}  // namespace

void clock_init() {
  reg::at(reg::kTimer0 + reg::kTimerCtrl) = 0;
  reg::at(reg::kTimer0 + reg::kTimerReload) = kTimerFull;
  reg::at(reg::kTimer0 + reg::kTimerCtrl) = reg::kTimerCtrlEnable;  // no interrupt
  g_fpga = TickAccumulator{reg::at(reg::kFpgaioCounter), 0, 0};
  g_anchor_us = 0;
  g_last_us = 0;
  restart_timer0();
}

void clock_anchor() {
  const std::uint32_t primask = irq_save();
  track_fpga();
  restart_timer0();
  g_anchor_fpga_raw = reg::at(reg::kFpgaioCounter);
  // The two counters' tick grids differ by up to a tick, so the FPGAIO time can floor to
  // just below the last value returned. Start the new base there instead of clamping
  // later readings: then every reading until the next anchor is base + TIMER0 time, and
  // differences between them depend on the instructions executed only.
  g_anchor_us = g_fpga.us > g_last_us ? g_fpga.us : g_last_us;
  irq_restore(primask);
}

}  // namespace virhc::board

// ---- TEMPORARY TRACE ----
extern "C" {
volatile std::uint32_t g_isr_rx = 0, g_isr_t1 = 0, g_tx_spins = 0;
struct TraceCall { std::uint32_t t0, fpga, isr; };
struct TraceTick { std::uint32_t ncalls, isr_at_mark, spins_at_mark, anchor_fpga; TraceCall c[64]; };
__attribute__((section(".psram_bss"))) TraceTick g_trace[160];
volatile std::uint32_t g_trace_n = 0;
volatile std::uint32_t g_trace_on = 0;
std::uint32_t g_anchor_fpga_raw = 0;
}

namespace virhc::hal {

void mark_time() {
  virhc::board::clock_anchor();
  const std::uint32_t n = g_trace_n;
  if (n < 160) {
    g_trace[n].ncalls = 0;
    g_trace[n].isr_at_mark = g_isr_rx + (g_isr_t1 << 16);
    g_trace[n].spins_at_mark = g_tx_spins;
    g_trace[n].anchor_fpga = g_anchor_fpga_raw;
  }
  g_trace_n = n + 1;
  g_trace_on = 1;
}

std::uint64_t now_us() {
  using namespace virhc::board;
  const std::uint32_t primask = irq_save();
  track_fpga();  // only to keep its wrap count; the value comes from TIMER0
  const std::uint32_t value = reg::at(reg::kTimer0 + reg::kTimerValue);
  g_since.add(g_since.last - value);  // down-counter: elapsed = previous - current
  g_since.last = value;
  if (g_trace_on && g_trace_n - 1 < 160) {
    TraceTick& tt = g_trace[g_trace_n - 1];
    if (tt.ncalls < 64) {
      tt.c[tt.ncalls] = TraceCall{0xFFFFFFFFu - value, reg::at(reg::kFpgaioCounter) - g_anchor_fpga_raw,
                                  g_isr_rx + (g_isr_t1 << 16)};
    } else {
      tt.c[63] = TraceCall{0xFFFFFFFFu - value, reg::at(reg::kFpgaioCounter) - g_anchor_fpga_raw,
                                  g_isr_rx + (g_isr_t1 << 16)};
    }
    ++tt.ncalls;
  }
  std::uint64_t us = g_anchor_us + g_since.us;
  // The two counters round differently by up to a tick; never let time run backwards.
  if (us < g_last_us) us = g_last_us;
  g_last_us = us;
  irq_restore(primask);
  return us;
}

}  // namespace virhc::hal
