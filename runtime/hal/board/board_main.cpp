// <model>_fw for the emulated boards (Cortex-M7 or -M4F): the same firmware loop as the host build.
#include <cstdint>

#include "board/board.hpp"
#include "board/fmt.hpp"
#include "firmware.hpp"

extern "C" void virhc_board_report_fault(const char* what, std::uint32_t pc, std::uint32_t lr,
                                         std::uint32_t xpsr) {
  // Report over the link as a protocol LOG frame, then stop: a faulted controller must
  // not command anything (the host's watchdog and the missing replies say so too).
  char text[120];
  virhc::board::fmt::Line line(text, sizeof text - 1);
  line.str("FAULT ").str(what).str(" pc=").hex(pc).str(" lr=").hex(lr).str(" xpsr=").hex(xpsr);
  text[line.size()] = '\0';
  virhc::firmware::send_log(2, text);
  for (;;) {
    __asm volatile("wfi");
  }
}

int main() {
  virhc::firmware::init(virhc::firmware::Target::Board);
  for (;;) virhc::firmware::poll(50000);
}
