/**
 * @file uart.cpp
 * @brief UART0 (CMSDK APB UART at 0x40004000): hal::read()/hal::write().
 *
 * RX: interrupt 0 (UART0 RX on the AN385/AN386/AN500 images) moves bytes into a ring
 * buffer. The CMSDK UART holds a single byte; while the ring is full the handler leaves
 * it in the UART, which makes QEMU hold back the rest of the host's data (no byte is
 * dropped) until read() frees space and drains it. TX blocks on the TX-full bit.
 */
#include <cstddef>
#include <cstdint>

#include "../hal.hpp"
#include "board_internal.hpp"
#include "mps2_an500_regs.hpp"

namespace virhc::board {
namespace {

constexpr std::uint32_t kRingSize = 1024;  // power of two
static_assert((kRingSize & (kRingSize - 1)) == 0, "ring size must be a power of two");

// Single producer (the RX interrupt) and single consumer (read()); the indices run freely
// and are reduced modulo kRingSize on access. Both sides also run with IRQs masked
// where they touch the UART, so no further ordering is needed.
std::uint8_t g_ring[kRingSize];
volatile std::uint32_t g_head = 0;  // written by the producer
volatile std::uint32_t g_tail = 0;  // written by the consumer

/** Move bytes from the UART into the ring while both allow it. IRQs must be masked. */
void drain_uart() {
  std::uint32_t head = g_head;
  while ((reg::at(reg::kUartState) & reg::kUartStateRxFull) != 0 && head - g_tail < kRingSize) {
    g_ring[head % kRingSize] = static_cast<std::uint8_t>(reg::at(reg::kUartData));
    ++head;
  }
  g_head = head;
}

}  // namespace

void uart_init() {
  reg::at(reg::kUartCtrl) = 0;
  reg::at(reg::kUartBaudDiv) = reg::kUartBaudDiv115200;  // must be >= 16 before enabling
  reg::at(reg::kUartIntStatus) = 0xF;
  reg::at(reg::kUartCtrl) = reg::kUartCtrlTxEn | reg::kUartCtrlRxEn | reg::kUartCtrlRxIntEn;
  reg::nvic_set_priority(reg::kIrqUart0Rx, 0xE0);  // below the faults (priority 0)
  reg::nvic_enable(reg::kIrqUart0Rx);
}

bool uart_rx_pending() {
  return g_head != g_tail || (reg::at(reg::kUartState) & reg::kUartStateRxFull) != 0;
}

}  // namespace virhc::board

/** @brief UART0 RX interrupt: move the received byte(s) into the ring buffer. */
extern "C" void virhc_board_uart0_rx_irq() {
  using namespace virhc::board;
  // The RX interrupt status is latched until cleared; clear it before reading DATA, so
  // that a byte arriving after the read raises it again instead of being lost.
  reg::at(reg::kUartIntStatus) = reg::kUartIntRx;
  // Real hardware can overrun (QEMU holds data back instead); clear the sticky flag.
  if ((reg::at(reg::kUartState) & reg::kUartStateRxOverrun) != 0) {
    reg::at(reg::kUartState) = reg::kUartStateRxOverrun;
  }
  drain_uart();
}

namespace virhc::hal {

std::size_t read(std::uint8_t* buf, std::size_t max) {
  using namespace virhc::board;
  const std::uint32_t primask = irq_save();
  std::size_t n = 0;
  std::uint32_t tail = g_tail;
  while (n < max && tail != g_head) {
    buf[n++] = g_ring[tail % kRingSize];
    ++tail;
  }
  g_tail = tail;
  // A byte left in the UART while the ring was full raises no new interrupt: take it now.
  drain_uart();
  irq_restore(primask);
  return n;
}

void write(const std::uint8_t* buf, std::size_t n) {
  using namespace virhc::board;
  for (std::size_t i = 0; i < n; ++i) {
    while ((reg::at(reg::kUartState) & reg::kUartStateTxFull) != 0) {
    }
    reg::at(reg::kUartData) = buf[i];
  }
}

}  // namespace virhc::hal
