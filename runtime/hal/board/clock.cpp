/**
 * @file clock.cpp
 * @brief hal::now_us() from the FPGAIO 25 MHz counter, with its sub-microsecond phase
 *        restarted on TIMER0 by wait_for_input() and hal::mark_time().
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
 * run. Writing TIMER0's VALUE restarts its tick grid at that exact instruction (measured:
 * the ticks from the write to a later read are the same whatever the phase of the write),
 * so every anchor restarts it, and now_us() is
 *   base at the last anchor + floor(TIMER0 time since the anchor, in us).
 * The two anchors differ only in their base:
 *   - clock_anchor() (every return of wait_for_input()) re-syncs to the FPGAIO counter:
 *     base = max(floor(FPGAIO time, in us), last value returned). After a sleep, board
 *     time has followed host time, and this brings now_us() back to it.
 *   - hal::mark_time() continues from the clock's own reading: base = the value now_us()
 *     would return there (the sub-microsecond remainder is dropped). Durations measured
 *     across it (e.g. from a wait_for_input() to after the mark) then stay a function of
 *     the instructions executed too, instead of picking up the FPGAIO phase.
 * The clock stays monotonic (both bases are >= the last value returned) and lags true
 * board time by < 2 us, plus < 1 us per mark_time() since the last wait_for_input().
 *
 * The second condition for exact durations: the instructions the clock code itself
 * executes between the restart and each TIMER0 read must not depend on host-timed data.
 * The FPGAIO value (kept for its wrap count) and the bases depend on the instant the
 * board woke, so everything from the TIMER0 write on is straight-line code, the same
 * instructions whatever the values (no branch on them; `if`s on host-timed values
 * once added 4 instructions to about half of the now_us() calls, at random, and with it
 * a 1 us difference to a quarter of the optimizer's compute_us between runs). After
 * changing this file, check the disassembly of hal::now_us(), clock_anchor() and
 * hal::mark_time() for conditional branches (`arm-none-eabi-objdump -d`); IT blocks are
 * fine: QEMU counts the instructions of an IT block whether their condition holds or not.
 */
#include <cstdint>

#include "../hal.hpp"
#include "board_internal.hpp"
#include "mps2_an500_regs.hpp"

namespace virhc::board {
namespace {

static_assert(reg::kTicksPerUs <= 32, "carry trick below assumes at most 32 ticks per us");

/** A 32-bit tick counter extended into whole microseconds plus leftover ticks. */
struct TickAccumulator {
  std::uint32_t last = 0;  ///< raw value at the previous read
  std::uint64_t us = 0;    ///< whole microseconds accumulated
  std::uint32_t rem = 0;   ///< ticks not yet making a whole microsecond (< kTicksPerUs)

  /**
   * Add @p ticks elapsed since the previous read (at most 2^32 - 1: one read per 171 s).
   * Branch-free: the instruction count must not depend on the values (see the header).
   */
  void add(std::uint32_t ticks) {
    const std::uint32_t whole = ticks / reg::kTicksPerUs;  // umull + shift: no branch
    const std::uint32_t r = rem + (ticks - whole * reg::kTicksPerUs);  // < 2 * kTicksPerUs - 1
    // 1 iff r >= kTicksPerUs: r + (32 - kTicksPerUs) < 64 reaches 32 exactly then.
    const std::uint32_t carry = (r + (32u - reg::kTicksPerUs)) >> 5;
    rem = r - carry * reg::kTicksPerUs;
    us += whole + carry;
  }
};

/** max(a, b) without a branch (a mask from the comparison's carry). */
inline std::uint64_t max_u64(std::uint64_t a, std::uint64_t b) {
  const std::uint64_t mask = 0 - static_cast<std::uint64_t>(a < b);
  return a ^ ((a ^ b) & mask);
}

TickAccumulator g_fpga;       // FPGAIO counter (counts up) since clock_init()
TickAccumulator g_since;      // TIMER0 (counts down) since the last anchor
std::uint64_t g_anchor_us = 0;  // base of now_us() since the last anchor
std::uint64_t g_last_us = 0;    // last value returned, for monotonicity

constexpr std::uint32_t kTimerFull = 0xFFFFFFFFu;

void track_fpga() {
  const std::uint32_t raw = reg::at(reg::kFpgaioCounter);
  g_fpga.add(raw - g_fpga.last);  // modular: correct across one wrap
  g_fpga.last = raw;
}

/** Bring g_since up to TIMER0's current value; returns now_us()'s value. IRQs masked. */
std::uint64_t read_locked() {
  const std::uint32_t value = reg::at(reg::kTimer0 + reg::kTimerValue);
  track_fpga();  // only to keep its wrap count; the value comes from TIMER0
  g_since.add(g_since.last - value);  // down-counter: elapsed = previous - current
  g_since.last = value;
  // base >= g_last_us at the anchor and g_since only grows: this is monotonic by
  // construction; the (branch-free) max only guards it.
  const std::uint64_t us = max_u64(g_anchor_us + g_since.us, g_last_us);
  g_last_us = us;
  return us;
}

/**
 * Start a new anchor with @p base_us at this instruction. The TIMER0 write is the anchor
 * instant; what follows it is straight-line code. IRQs masked.
 */
inline void restart_at(std::uint64_t base_us) {
  reg::at(reg::kTimer0 + reg::kTimerValue) = kTimerFull;
  g_since = TickAccumulator{kTimerFull, 0, 0};
  g_anchor_us = base_us;
  g_last_us = base_us;
}

}  // namespace

void clock_init() {
  reg::at(reg::kTimer0 + reg::kTimerCtrl) = 0;
  reg::at(reg::kTimer0 + reg::kTimerReload) = kTimerFull;
  reg::at(reg::kTimer0 + reg::kTimerCtrl) = reg::kTimerCtrlEnable;  // no interrupt
  g_fpga = TickAccumulator{reg::at(reg::kFpgaioCounter), 0, 0};
  g_last_us = 0;
  restart_at(0);
}

void clock_anchor() {
  const std::uint32_t primask = irq_save();
  // Everything that depends on the FPGAIO value happens before the restart.
  (void)read_locked();  // keeps TIMER0's and the FPGAIO's counts (and g_last_us) current
  // The two counters' tick grids differ by up to a tick, so the FPGAIO time can floor to
  // just below the last value returned. Start the new base there instead of clamping
  // later readings: then every reading until the next anchor is base + TIMER0 time, and
  // differences between them depend on the instructions executed only.
  restart_at(max_u64(g_fpga.us, g_last_us));
  irq_restore(primask);
}

}  // namespace virhc::board

namespace virhc::hal {

void mark_time() {
  using namespace virhc::board;
  const std::uint32_t primask = irq_save();
  restart_at(read_locked());
  irq_restore(primask);
}

std::uint64_t now_us() {
  using namespace virhc::board;
  const std::uint32_t primask = irq_save();
  const std::uint64_t us = read_locked();
  irq_restore(primask);
  return us;
}

}  // namespace virhc::hal
