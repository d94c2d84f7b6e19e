# Board HAL for the MPS2 boards: AN500 (Cortex-M7, QEMU -M mps2-an500, VIRHC_BOARD=m7) and
# AN386 (Cortex-M4F, -M mps2-an386, VIRHC_BOARD=m4f). Their peripherals (CMSDK UART, timers,
# FPGAIO counter, interrupt lines) are the same, so the same sources serve both; the board is
# the CPU flags (cmake/arm-none-eabi.cmake) and the linker script (firmware.cmake). Only
# added when cross-compiling (runtime/CMakeLists.txt); see docs/board.md for the facts.
enable_language(ASM)

# The HAL implementation (hal.hpp) plus startup code, vector table and fault handlers.
add_library(virhc_hal_board STATIC
  startup.S
  startup.cpp
  clock.cpp
  wait.cpp
  uart.cpp
  stack.cpp
  faults.cpp
  fault_report.cpp)
# Firmware code includes "hal.hpp" and "board/board.hpp".
target_include_directories(virhc_hal_board PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_compile_options(virhc_hal_board PRIVATE $<$<COMPILE_LANGUAGE:CXX>:${VIRHC_CXX_WARNINGS}>)
# The board's name and QEMU machine, for the identity line in the ELF (startup.cpp) and the
# selftest's `board` reply.
target_compile_definitions(virhc_hal_board PUBLIC
  VIRHC_BOARD_NAME="${VIRHC_BOARD}" VIRHC_BOARD_MACHINE="${VIRHC_BOARD_MACHINE}" VIRHC_REAL_NAME="${VIRHC_REAL}")

include(${CMAKE_CURRENT_SOURCE_DIR}/firmware.cmake)

# Bring-up firmware: ASCII requests over UART0 exercising the HAL, the FPU and Eigen.
add_executable(board_selftest selftest_main.cpp)
target_link_libraries(board_selftest PRIVATE Eigen3::Eigen)
target_compile_options(board_selftest PRIVATE ${VIRHC_CXX_WARNINGS})
virhc_board_firmware(board_selftest)

# The controller firmware: the portable firmware loop on this board's HAL.
if(TARGET virhc_firmware)
  add_executable(${VIRHC_MODEL}_fw board_main.cpp)
  target_link_libraries(${VIRHC_MODEL}_fw PRIVATE virhc::firmware)
  target_compile_options(${VIRHC_MODEL}_fw PRIVATE ${VIRHC_CXX_WARNINGS})
  virhc_board_firmware(${VIRHC_MODEL}_fw)
endif()
