/**
 * @file fault_report.cpp
 * @brief Weak default of virhc_board_report_fault(): one text line on UART0, then sleep.
 *
 * In a file of its own so that a firmware defining the function never links this one.
 */
#include <cstdint>

#include "../hal.hpp"
#include "board.hpp"
#include "fmt.hpp"

extern "C" __attribute__((weak)) void virhc_board_report_fault(const char* what,
                                                               std::uint32_t pc,
                                                               std::uint32_t lr,
                                                               std::uint32_t xpsr) {
  char buf[160];
  virhc::board::fmt::Line line(buf, sizeof buf);
  // Leading CR LF ends whatever partial line the firmware was sending.
  line.str("\r\nFAULT ").str(what).str(" pc=").hex(pc).str(" lr=").hex(lr);
  line.str(" xpsr=").hex(xpsr).str("\r\n");
  virhc::hal::write(line.data(), line.size());  // polled: works in handler mode
  for (;;) {
    // The fault has the highest configurable priority, so no interrupt wakes this.
    __asm volatile("wfi");
  }
}
