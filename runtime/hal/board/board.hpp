/**
 * @file board.hpp
 * @brief Board-specific extras beyond hal.hpp that a firmware may use.
 */
#pragma once

#include <cstdint>

/**
 * @brief Called once from the fault handlers (HardFault, MemManage, BusFault, UsageFault,
 *        NMI, unexpected interrupts) with the faulting context; must not return.
 *
 * @p what names the exception and, from CFSR/HFSR, its cause (e.g. "UsageFault:
 * DIVBYZERO"); @p pc, @p lr and @p xpsr are the values stacked on exception entry (0 when
 * the stack frame itself was unreadable). A weak default writes one text line
 * "FAULT <what> pc=0x... lr=0x... xpsr=0x..." to UART0 and sleeps forever; a firmware
 * overrides it by defining this function (e.g. to send a protocol LOG frame).
 * It runs in handler mode: only polled I/O (hal::write) is usable, interrupts do not run.
 */
extern "C" void virhc_board_report_fault(const char* what, std::uint32_t pc, std::uint32_t lr,
                                         std::uint32_t xpsr);

/**
 * Places a large zero-initialised static object in the 16 MiB PSRAM (0x60000000 on the
 * AN500, 0x21000000 on the AN386) instead of the 4 MiB RAM (zeroed at reset like .bss), e.g.
 * `VIRHC_BOARD_PSRAM_BSS static double big[100000];`.
 */
#define VIRHC_BOARD_PSRAM_BSS __attribute__((section(".psram_bss")))
