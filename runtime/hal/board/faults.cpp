/**
 * @file faults.cpp
 * @brief Fault configuration and the common fault path: decode CFSR/HFSR, take PC/LR/xPSR
 *        from the stacked exception frame, hand them to virhc_board_report_fault().
 */
#include <cstdint>

#include "board.hpp"
#include "board_internal.hpp"
#include "board_layout.h"
#include "fmt.hpp"
#include "mps2_an500_regs.hpp"

extern "C" std::uint32_t __stack_bottom[], __stack_top[];  // mps2_sections.ld
extern "C" std::uint32_t __ram_end[];                       // end of the board's RAM

namespace virhc::board {
namespace {

struct Cause {
  std::uint32_t mask;
  const char* name;
};
// CFSR bits in the order they are reported (first match wins).
constexpr Cause kCauses[] = {
    {1u << 25, "DIVBYZERO"}, {1u << 24, "UNALIGNED"}, {1u << 19, "NOCP"},
    {1u << 18, "INVPC"},     {1u << 17, "INVSTATE"},  {1u << 16, "UNDEFINSTR"},
    {1u << 12, "STKERR"},    {1u << 11, "UNSTKERR"},  {1u << 13, "LSPERR"},
    {1u << 9, "PRECISERR"},  {1u << 10, "IMPRECISERR"}, {1u << 8, "IBUSERR"},
    {1u << 4, "MSTKERR"},    {1u << 3, "MUNSTKERR"},  {1u << 5, "MLSPERR"},
    {1u << 1, "DACCVIOL"},   {1u << 0, "IACCVIOL"},
};
constexpr std::uint32_t kCfsrMmarValid = 1u << 7;
constexpr std::uint32_t kCfsrBfarValid = 1u << 15;
constexpr std::uint32_t kHfsrForced = 1u << 30;
constexpr std::uint32_t kHfsrVectTbl = 1u << 1;

const char* const kKindNames[] = {"NMI",      "HardFault",  "MemManage",
                                  "BusFault", "UsageFault", "unexpected interrupt"};

char g_what[96];  // the fault path runs once, so a static buffer is enough

const char* describe(std::uint32_t kind) {
  const std::uint32_t cfsr = reg::at(reg::kScbCfsr);
  const std::uint32_t hfsr = reg::at(reg::kScbHfsr);
  fmt::Line line(g_what, sizeof g_what - 1);
  line.str(kind < sizeof kKindNames / sizeof kKindNames[0] ? kKindNames[kind] : "fault");
  if (kind == VIRHC_BOARD_FAULT_HARD) {
    if ((hfsr & kHfsrVectTbl) != 0) line.str(": VECTTBL");
    if ((hfsr & kHfsrForced) != 0) line.str(" (forced)");
  }
  if (kind >= VIRHC_BOARD_FAULT_HARD && kind <= VIRHC_BOARD_FAULT_USAGE) {
    for (const Cause& c : kCauses) {
      if ((cfsr & c.mask) != 0) {
        line.str(": ").str(c.name);
        break;
      }
    }
    if ((cfsr & kCfsrMmarValid) != 0) line.str(" addr=").hex(reg::at(reg::kScbMmfar));
    if ((cfsr & kCfsrBfarValid) != 0) line.str(" addr=").hex(reg::at(reg::kScbBfar));
  }
  g_what[line.size()] = '\0';
  return g_what;
}

/** The 8-word basic frame must lie inside RAM to be read (an overflowed SP does not). */
bool frame_readable(const std::uint32_t* frame) {
  const auto a = reinterpret_cast<std::uintptr_t>(frame);
  return a % 4 == 0 && a >= reinterpret_cast<std::uintptr_t>(__stack_bottom) &&
         a + 8 * 4 <= reinterpret_cast<std::uintptr_t>(__ram_end);
}

}  // namespace

void fault_init() {
  // Faults at priority 0, everything else lower: a fault inside an interrupt handler is
  // then reported as itself instead of escalating to HardFault.
  reg::at(reg::kScbShpr1) = 0;
  reg::at(reg::kScbShcsr) |=
      reg::kShcsrMemFaultEna | reg::kShcsrBusFaultEna | reg::kShcsrUsgFaultEna;
  // Integer division by zero traps (UsageFault DIVBYZERO) instead of yielding 0.
  reg::at(reg::kScbCcr) |= reg::kCcrDiv0Trp;
  __asm volatile("dsb\n\tisb" ::: "memory");
}

}  // namespace virhc::board

/**
 * @brief Common C++ fault path, entered from startup.S with the stacked frame
 *        (r0-r3, r12, lr, pc, xpsr) and the kind of exception; never returns.
 */
extern "C" [[noreturn]] void virhc_board_fault_dispatch(const std::uint32_t* frame,
                                                        std::uint32_t kind) {
  std::uint32_t lr = 0, pc = 0, xpsr = 0;
  if (virhc::board::frame_readable(frame)) {
    lr = frame[5];
    pc = frame[6];
    xpsr = frame[7];
  }
  virhc_board_report_fault(virhc::board::describe(kind), pc, lr, xpsr);
  for (;;) {
    __asm volatile("wfi");  // an override that returns ends here
  }
}
