/**
 * @file board_internal.hpp
 * @brief Functions shared between the board HAL's own files (not for firmware code).
 */
#pragma once

#include <cstdint>

namespace virhc::board {

/** @brief Mask interrupts (PRIMASK) and return the previous mask for irq_restore(). */
inline std::uint32_t irq_save() {
  std::uint32_t primask;
  __asm volatile("mrs %0, primask\n\tcpsid i" : "=r"(primask)::"memory");
  return primask;
}
/** @brief Restore the interrupt mask returned by irq_save(). */
inline void irq_restore(std::uint32_t primask) {
  __asm volatile("msr primask, %0" ::"r"(primask) : "memory");
}

/** @brief Board bring-up run by the reset code before static constructors and main. */
void init();

/** @brief Configure UART0 (115200 8N1, RX interrupt into the ring buffer). */
void uart_init();
/** @brief True when received bytes wait in the ring buffer or the UART. */
bool uart_rx_pending();

/** @brief Start the free-running counters behind hal::now_us(). */
void clock_init();
/**
 * @brief Restart the sub-microsecond phase of hal::now_us() at this instruction.
 *
 * Called by hal::wait_for_input() on every return; see clock.cpp for why.
 */
void clock_anchor();

/** @brief Configure TIMER1 as the one-shot wake-up source of wait_for_input(). */
void wake_init();

/** @brief Enable the configurable faults and the divide-by-zero trap; set priorities. */
void fault_init();

}  // namespace virhc::board
