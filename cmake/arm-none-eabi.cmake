# Toolchain file for the board: bare-metal Cortex-M7 with a double-precision FPU
# (QEMU mps2-an500, see docs/board.md). Use with
#   cmake -S . -B build-board -G Ninja -DCMAKE_TOOLCHAIN_FILE=cmake/arm-none-eabi.cmake \
#         -DCMAKE_PREFIX_PATH=<cmeel prefix with Eigen>
# or `cmake --preset board`. tools/build-board.sh does the former.
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)

set(CMAKE_C_COMPILER arm-none-eabi-gcc)
set(CMAKE_CXX_COMPILER arm-none-eabi-g++)
set(CMAKE_ASM_COMPILER arm-none-eabi-gcc)
# Compiler checks must not link: without the board's startup code and linker script
# (added per firmware by virhc_board_firmware) a test executable cannot be linked.
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

# Cortex-M7 with FPv5-D16: doubles run in hardware. The Cortex-M4 boards would emulate
# them in software at about 20x the instruction count.
set(VIRHC_BOARD_CPU_FLAGS "-mcpu=cortex-m7 -mthumb -mfpu=fpv5-d16 -mfloat-abi=hard")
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
