# Toolchain file for the boards: bare-metal Cortex-M, one of (VIRHC_BOARD, see docs/board.md)
#   m7   Cortex-M7 with a double-precision FPU (QEMU mps2-an500), the default
#   m4f  Cortex-M4F with a single-precision FPU (QEMU mps2-an386)
# Use with
#   cmake -S . -B build-board -G Ninja -DCMAKE_TOOLCHAIN_FILE=cmake/arm-none-eabi.cmake \
#         -DCMAKE_PREFIX_PATH=<cmeel prefix with Eigen> [-DVIRHC_BOARD=m4f]
# or `cmake --preset board`. tools/build-board.sh does the former.
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)

set(CMAKE_C_COMPILER arm-none-eabi-gcc)
set(CMAKE_CXX_COMPILER arm-none-eabi-g++)
set(CMAKE_ASM_COMPILER arm-none-eabi-gcc)
# Compiler checks must not link: without the board's startup code and linker script
# (added per firmware by virhc_board_firmware) a test executable cannot be linked.
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

# The board is chosen here, not in runtime/hal/board: the CPU flags must be known before
# project() checks the compiler. A tree is configured for one board (its own build directory).
set(VIRHC_BOARD m7 CACHE STRING "Board the firmware is built for: m7 (mps2-an500) or m4f (mps2-an386)")
set_property(CACHE VIRHC_BOARD PROPERTY STRINGS m7 m4f)
# try_compile projects read this file again; they must see the same board.
list(APPEND CMAKE_TRY_COMPILE_PLATFORM_VARIABLES VIRHC_BOARD)
if(VIRHC_BOARD STREQUAL "m7")
  # Cortex-M7 with FPv5-D16: doubles run in hardware.
  set(VIRHC_BOARD_CPU_FLAGS "-mcpu=cortex-m7 -mthumb -mfpu=fpv5-d16 -mfloat-abi=hard")
  set(VIRHC_BOARD_MACHINE mps2-an500)
  set(VIRHC_BOARD_DOUBLE_FPU ON)
elseif(VIRHC_BOARD STREQUAL "m4f")
  # Cortex-M4 with FPv4-SP-D16: floats in hardware, doubles in libgcc's software routines
  # (23 to 25 times the M7's instructions per optimizer iteration, docs/board.md). The
  # hard-float ABI still passes floats and doubles in FPU registers.
  set(VIRHC_BOARD_CPU_FLAGS "-mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard")
  set(VIRHC_BOARD_MACHINE mps2-an386)
  set(VIRHC_BOARD_DOUBLE_FPU OFF)
else()
  message(FATAL_ERROR "VIRHC_BOARD=${VIRHC_BOARD}: expected m7 or m4f")
endif()
set(CMAKE_C_FLAGS_INIT "${VIRHC_BOARD_CPU_FLAGS} -ffunction-sections -fdata-sections")
# No exceptions, RTTI, guard variables or __cxa_atexit: each would pull in runtime
# support (and with it malloc) that the firmware must not contain.
set(CMAKE_CXX_FLAGS_INIT "${VIRHC_BOARD_CPU_FLAGS} -ffunction-sections -fdata-sections -fno-exceptions -fno-rtti -fno-threadsafe-statics -fno-use-cxa-atexit")
set(CMAKE_ASM_FLAGS_INIT "${VIRHC_BOARD_CPU_FLAGS}")
# -O2, not CMake's default -O3 for Release (-Os cost 3.8x the instructions on Eigen
# code). As cache entries: CMake appends its own -O3 to the *_INIT variables.
foreach(lang C CXX ASM)
  set(CMAKE_${lang}_FLAGS_RELEASE "-O2 -DNDEBUG" CACHE STRING "Release flags for the board")
  set(CMAKE_${lang}_FLAGS_RELWITHDEBINFO "-O2 -g -DNDEBUG" CACHE STRING "RelWithDebInfo flags for the board")
endforeach()
# The linker script itself is added per executable by virhc_board_firmware().
set(CMAKE_EXE_LINKER_FLAGS_INIT "${VIRHC_BOARD_CPU_FLAGS} -nostartfiles -specs=nano.specs -specs=nosys.specs -Wl,--gc-sections")

# Programs (python, ninja) come from the host; libraries only from the target's sysroot.
# Headers and CMake packages may come from either: Eigen is header-only, and its
# Eigen3Config.cmake lives in the host's cmeel prefix (passed as CMAKE_PREFIX_PATH).
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE BOTH)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE BOTH)
