/**
 * @file wait.cpp
 * @brief hal::wait_for_input(): sleep in WFI until a UART byte or a TIMER1 time-out.
 *
 * WFI rather than a poll loop: under QEMU an idle core costs no host CPU and, with
 * `-icount sleep=on` (the default), board time keeps following host time while idle, so
 * time-outs mean what they say. TIMER1 (not SysTick) is the wake-up source because it is
 * 32 bits wide: one shot covers any time-out up to 171 s without re-arming.
 */
#include <cstdint>

#include "../hal.hpp"
#include "board_internal.hpp"
#include "mps2_an500_regs.hpp"

namespace virhc::board {
namespace {

constexpr std::uintptr_t kCtrl = reg::kTimer1 + reg::kTimerCtrl;
constexpr std::uintptr_t kValue = reg::kTimer1 + reg::kTimerValue;
constexpr std::uintptr_t kReload = reg::kTimer1 + reg::kTimerReload;
constexpr std::uintptr_t kIntStatus = reg::kTimer1 + reg::kTimerIntStatus;
// Longest single sleep: 2^32 ticks at 25 MHz, rounded down. Longer waits return early.
constexpr std::uint32_t kMaxWaitUs = 171'000'000;

volatile bool g_wake_fired = false;

void wake_stop() {
  reg::at(kCtrl) = 0;
  reg::at(kIntStatus) = 1;
  reg::nvic_clear_pending(reg::kIrqTimer1);
  g_wake_fired = false;
}

void wake_start(std::uint32_t timeout_us) {
  const std::uint32_t ticks = timeout_us * reg::kTicksPerUs;  // < 2^32 by kMaxWaitUs
  wake_stop();
  reg::at(kReload) = ticks;
  reg::at(kValue) = ticks;
  reg::at(kCtrl) = reg::kTimerCtrlEnable | reg::kTimerCtrlIrqEnable;
}

}  // namespace

void wake_init() {
  wake_stop();
  reg::nvic_set_priority(reg::kIrqTimer1, 0xE0);  // below the faults (priority 0)
  reg::nvic_enable(reg::kIrqTimer1);
}

}  // namespace virhc::board

/** @brief TIMER1 interrupt: the wait_for_input() time-out expired (one shot). */
extern "C" void virhc_board_wake_timer_irq() {
  using namespace virhc::board;
  reg::at(reg::kTimer1 + reg::kTimerCtrl) = 0;
  reg::at(reg::kTimer1 + reg::kTimerIntStatus) = 1;
  g_wake_fired = true;
}

namespace virhc::hal {

void wait_for_input(std::uint32_t timeout_us) {
  using namespace virhc::board;
  if (timeout_us != 0 && !uart_rx_pending()) {
    wake_start(timeout_us < kMaxWaitUs ? timeout_us : kMaxWaitUs);
    // Check and sleep with interrupts masked: an interrupt that arrives between the
    // check and WFI stays pending and makes WFI return at once instead of being missed.
    const std::uint32_t primask = irq_save();
    if (!uart_rx_pending() && !g_wake_fired) {
      __asm volatile("dsb\n\twfi" ::: "memory");
    }
    irq_restore(primask);  // the pending handler (UART RX or TIMER1) runs here
    wake_stop();
  }
  // Every return restarts the clock's phase, so that what the caller times from here on
  // depends only on the instructions it executes (see clock.cpp).
  clock_anchor();
}

}  // namespace virhc::hal
