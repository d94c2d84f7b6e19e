/**
 * @file mps2_an500_regs.hpp
 * @brief Register addresses of the MPS2 AN500 peripherals the HAL uses (internal).
 *
 * Addresses and bits as modelled by QEMU 7.2 `-M mps2-an500` (docs/board.md) and the
 * CMSDK / ARMv7-M documentation. `-M mps2-an386` (the Cortex-M4F board) has the same
 * peripherals at the same addresses and interrupt lines, so this file serves both.
 */
#pragma once

#include <cstdint>

namespace virhc::board::reg {

/** @brief A memory-mapped 32-bit register at @p addr. */
inline volatile std::uint32_t& at(std::uintptr_t addr) {
  return *reinterpret_cast<volatile std::uint32_t*>(addr);
}

// CMSDK APB UART0.
constexpr std::uintptr_t kUart0 = 0x40004000;
constexpr std::uintptr_t kUartData = kUart0 + 0x00;
constexpr std::uintptr_t kUartState = kUart0 + 0x04;  // bit0 TX full, bit1 RX full
constexpr std::uintptr_t kUartCtrl = kUart0 + 0x08;
constexpr std::uintptr_t kUartIntStatus = kUart0 + 0x0C;  // write 1 to clear
constexpr std::uintptr_t kUartBaudDiv = kUart0 + 0x10;
constexpr std::uint32_t kUartStateTxFull = 1u << 0;
constexpr std::uint32_t kUartStateRxFull = 1u << 1;
constexpr std::uint32_t kUartStateRxOverrun = 1u << 3;
constexpr std::uint32_t kUartCtrlTxEn = 1u << 0;
constexpr std::uint32_t kUartCtrlRxEn = 1u << 1;
constexpr std::uint32_t kUartCtrlRxIntEn = 1u << 3;
constexpr std::uint32_t kUartIntRx = 1u << 1;
constexpr std::uint32_t kUartBaudDiv115200 = 217;  // 25 MHz / 115200 (QEMU ignores it)

// CMSDK APB timers 0 and 1: 32-bit down-counters at the 25 MHz peripheral clock.
constexpr std::uintptr_t kTimer0 = 0x40000000;
constexpr std::uintptr_t kTimer1 = 0x40001000;
constexpr std::uintptr_t kTimerCtrl = 0x00;
constexpr std::uintptr_t kTimerValue = 0x04;
constexpr std::uintptr_t kTimerReload = 0x08;
constexpr std::uintptr_t kTimerIntStatus = 0x0C;  // write 1 to clear
constexpr std::uint32_t kTimerCtrlEnable = 1u << 0;
constexpr std::uint32_t kTimerCtrlIrqEnable = 1u << 3;

// FPGA I/O: free-running 32-bit counter at 25 MHz.
constexpr std::uintptr_t kFpgaioCounter = 0x40028018;
constexpr std::uint32_t kTicksPerUs = 25;

// Interrupt numbers (NVIC lines) of the MPS2 AN385/AN386/AN500 images.
constexpr unsigned kIrqUart0Rx = 0;
constexpr unsigned kIrqTimer1 = 9;

// NVIC and System Control Block.
constexpr std::uintptr_t kNvicIser0 = 0xE000E100;
constexpr std::uintptr_t kNvicIcpr0 = 0xE000E280;
constexpr std::uintptr_t kNvicIpr0 = 0xE000E400;  // one byte per IRQ
constexpr std::uintptr_t kScbCcr = 0xE000ED14;
constexpr std::uintptr_t kScbShpr1 = 0xE000ED18;  // MemManage, BusFault, UsageFault
constexpr std::uintptr_t kScbShcsr = 0xE000ED24;
constexpr std::uintptr_t kScbCfsr = 0xE000ED28;
constexpr std::uintptr_t kScbHfsr = 0xE000ED2C;
constexpr std::uintptr_t kScbMmfar = 0xE000ED34;
constexpr std::uintptr_t kScbBfar = 0xE000ED38;
constexpr std::uint32_t kCcrDiv0Trp = 1u << 4;
constexpr std::uint32_t kShcsrMemFaultEna = 1u << 16;
constexpr std::uint32_t kShcsrBusFaultEna = 1u << 17;
constexpr std::uint32_t kShcsrUsgFaultEna = 1u << 18;

/** @brief Set the priority byte of NVIC line @p irq (higher value = lower priority). */
inline void nvic_set_priority(unsigned irq, std::uint8_t prio) {
  *reinterpret_cast<volatile std::uint8_t*>(kNvicIpr0 + irq) = prio;
}
/** @brief Enable NVIC line @p irq. */
inline void nvic_enable(unsigned irq) { at(kNvicIser0 + 4 * (irq / 32)) = 1u << (irq % 32); }
/** @brief Clear a pending request on NVIC line @p irq. */
inline void nvic_clear_pending(unsigned irq) {
  at(kNvicIcpr0 + 4 * (irq / 32)) = 1u << (irq % 32);
}

}  // namespace virhc::board::reg
