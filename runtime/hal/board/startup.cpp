/**
 * @file startup.cpp
 * @brief C++ half of the reset sequence (after startup.S enabled the FPU and painted the
 *        stack) and the board bring-up it runs before static constructors.
 */
#include <cerrno>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "board_internal.hpp"

extern "C" {
// Linker-script symbols (mps2_sections.ld).
extern std::uint32_t __data_load[], __data_start[], __data_end[];
extern std::uint32_t __bss_start[], __bss_end[];
extern std::uint32_t __psram_bss_start[], __psram_bss_end[];
using InitFn = void (*)();
extern InitFn __preinit_array_start[], __preinit_array_end[];
extern InitFn __init_array_start[], __init_array_end[];
}

// Which board this image is for, as one text line in the ELF file: a non-allocated
// section (mps2_sections.ld), so it costs no flash and nothing at run time. virhc/host/qemu.py
// reads it to start the matching QEMU machine and to refuse another board's firmware
// (a Cortex-M7 image would fault on the M4F's first double instruction), and the core's
// floating-point type (VIRHC_REAL), which the benchmark reports.
extern "C" __attribute__((section(".virhc_board"), used)) const char virhc_board_id[] =
    "virhc-board " VIRHC_BOARD_NAME " machine " VIRHC_BOARD_MACHINE " real " VIRHC_REAL_NAME "\n";

namespace {

std::size_t bytes_between(const std::uint32_t* begin, const std::uint32_t* end) {
  return static_cast<std::size_t>(end - begin) * sizeof(std::uint32_t);
}

}  // namespace

namespace virhc::board {

void init() {
  fault_init();  // first, so that a mistake in the rest is reported, not a lockup
  clock_init();
  wake_init();
  uart_init();
}

}  // namespace virhc::board

/**
 * @brief Called once by Reset_Handler: copy .data, zero .bss, bring up the board, run the
 *        static constructors. main() is called by Reset_Handler afterwards.
 */
extern "C" void virhc_board_start() {
  std::memcpy(__data_start, __data_load, bytes_between(__data_start, __data_end));
  std::memset(__bss_start, 0, bytes_between(__bss_start, __bss_end));
  std::memset(__psram_bss_start, 0, bytes_between(__psram_bss_start, __psram_bss_end));
  // The HAL works from here on, so constructors of static objects may already use it.
  virhc::board::init();
  for (InitFn* f = __preinit_array_start; f != __preinit_array_end; ++f) (*f)();
  for (InitFn* f = __init_array_start; f != __init_array_end; ++f) (*f)();
}

/**
 * @brief No heap: a _sbrk that never hands out memory.
 *
 * It lives here, in an object the reset path always links, so that it takes precedence
 * over libnosys' _sbrk (which would grow a heap into whatever follows `end`). With
 * --gc-sections it vanishes unless something pulls in malloc; then it is in the ELF, and
 * the symbol check of virhc_board_firmware() fails the build naming malloc/_sbrk, while
 * a firmware built without that check still gets malloc() == nullptr, not corruption.
 */
extern "C" void* _sbrk(std::ptrdiff_t /*increment*/) {
  errno = ENOMEM;
  return reinterpret_cast<void*>(-1);
}
