# Initial cache (cmake -C) of the small build on the Cortex-M4F board in single precision:
# the small build (small.cmake) with every real a float, the FPU's own type on this core.
#   BOARD_BUILD=build-board-m4f-small BOARD_CACHE=runtime/hal/board/small_m4f.cmake tools/build-board.sh crane_fw
# docs/board.md ("Small builds") has the footprint this gives.
include(${CMAKE_CURRENT_LIST_DIR}/small.cmake)
set(VIRHC_BOARD m4f CACHE STRING "")
set(VIRHC_REAL float CACHE STRING "")
# The float build's pow is powf (generated_float_math.h); own_pow.c is a double pow.
set(VIRHC_OWN_POW OFF CACHE BOOL "" FORCE)
# The M4F's FPU has no double conversions: libgcc's routine it is.
set(VIRHC_BOARD_FPU_UL2D OFF CACHE BOOL "" FORCE)
# Stack reserve: the painted high-water marks of this build (nominal runs, 10 s at 10 Hz:
# rhc N = 15 4,188 B, lqr 4,404 B, ik 3,296 B; floats halve the Eigen temporaries) plus 50 %,
# rounded up to whole KiB.
set(VIRHC_BOARD_STACK_SIZE 7168 CACHE STRING "" FORCE)
# A 32 KiB part; the crane's rest in float takes 8.7 KB.
set(VIRHC_RAM_BUDGET 32768 CACHE STRING "" FORCE)
set(VIRHC_RAM_RESERVE 9216 CACHE STRING "" FORCE)
