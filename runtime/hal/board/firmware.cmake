# virhc_board_firmware(<target> [STACK_SIZE <bytes>])
#
# Turns an executable target into board firmware <target>.elf: the linker script of the
# board (VIRHC_BOARD: mps2_an500.ld for m7, mps2_an386.ld for m4f), a stack of STACK_SIZE
# bytes (default VIRHC_BOARD_STACK_SIZE), a link map <target>.map beside it, and
# virhc_hal_board (startup, vector table, HAL; with VIRHC_BOARD_FPU_UL2D its uint64 ->
# double, int64_to_double.cpp). After every link, check_elf.cmake fails the build if the
# ELF contains malloc/free/_sbrk, exception or operator new symbols (and deletes it), and
# prints a size report.
# The stack: the deepest painted high water measured is 7.2 KB in double (lqr on the crane) and
# 4.4 KB in float; the M4F's smaller RAM keeps 32 KiB of it, several times that.
# The RAM of the chip a build is for, and what of it is not per step of the horizon (the
# reference ring, the estimator, the link's buffers, .data): the horizon capacity and whether
# A, B are stored follow from what is left after the stack (runtime/core/capacity.hpp). The
# defaults are common parts: 512 KiB of SRAM beside a Cortex-M7, 256 KiB beside a Cortex-M4F.
if(VIRHC_BOARD STREQUAL "m4f")
  set(virhc_stack_default 32768)
  set(virhc_ram_default 262144)
else()
  set(virhc_stack_default 65536)
  set(virhc_ram_default 524288)
endif()
set(VIRHC_BOARD_STACK_SIZE ${virhc_stack_default} CACHE STRING "Default stack size (bytes) of board firmware")
if(VIRHC_REAL STREQUAL "float")
  set(virhc_reserve_default 32768)
else()
  set(virhc_reserve_default 49152)
endif()
set(VIRHC_RAM_BUDGET ${virhc_ram_default} CACHE STRING "RAM (bytes) the board firmware must fit: data + bss + stack")
set(VIRHC_RAM_RESERVE ${virhc_reserve_default} CACHE STRING
    "RAM (bytes) kept for what is not per step of the horizon (reference ring, estimator, link buffers)")
math(EXPR virhc_stage_budget "${VIRHC_RAM_BUDGET} - ${VIRHC_BOARD_STACK_SIZE} - ${VIRHC_RAM_RESERVE}")
if(virhc_stage_budget LESS 1024)
  message(FATAL_ERROR "VIRHC_RAM_BUDGET=${VIRHC_RAM_BUDGET} leaves ${virhc_stage_budget} B for the horizon after "
                      "the stack (${VIRHC_BOARD_STACK_SIZE}) and the reserve (${VIRHC_RAM_RESERVE})")
endif()
target_compile_definitions(virhc_core PUBLIC VIRHC_STAGE_RAM_BUDGET=${virhc_stage_budget})
# Linked into each firmware as an object, not from the HAL's archive: the archive is searched
# before the core that needs the routine, and libgcc's would be taken instead.
option(VIRHC_BOARD_FPU_UL2D "uint64 -> double on the FPU instead of libgcc's (840 B less text, same bits)" OFF)
if(VIRHC_BOARD_FPU_UL2D AND NOT VIRHC_BOARD_DOUBLE_FPU)
  # Without a double-precision FPU the routine would itself call libgcc's software double
  # multiply and add: nothing saved.
  message(FATAL_ERROR "VIRHC_BOARD_FPU_UL2D needs a double-precision FPU; VIRHC_BOARD=${VIRHC_BOARD} has none")
endif()
set(VIRHC_BOARD_DIR ${CMAKE_CURRENT_LIST_DIR} CACHE INTERNAL "runtime/hal/board")
# The board's own MEMORY map; both include the shared sections (mps2_sections.ld).
if(VIRHC_BOARD STREQUAL "m4f")
  set(VIRHC_BOARD_LINKER_SCRIPT ${VIRHC_BOARD_DIR}/mps2_an386.ld)
else()
  set(VIRHC_BOARD_LINKER_SCRIPT ${VIRHC_BOARD_DIR}/mps2_an500.ld)
endif()
get_filename_component(_virhc_toolchain_bin ${CMAKE_CXX_COMPILER} DIRECTORY)
find_program(VIRHC_ARM_SIZE NAMES arm-none-eabi-size HINTS ${_virhc_toolchain_bin} REQUIRED)
if(NOT CMAKE_NM)
  message(FATAL_ERROR "CMAKE_NM not set: configure with cmake/arm-none-eabi.cmake")
endif()

function(virhc_board_firmware target)
  cmake_parse_arguments(PARSE_ARGV 1 arg "" "STACK_SIZE" "")
  if(arg_UNPARSED_ARGUMENTS)
    message(FATAL_ERROR "virhc_board_firmware(${target}): unknown arguments ${arg_UNPARSED_ARGUMENTS}")
  endif()
  get_target_property(type ${target} TYPE)
  if(NOT type STREQUAL "EXECUTABLE")
    message(FATAL_ERROR "virhc_board_firmware(${target}): not an executable target")
  endif()
  if(NOT arg_STACK_SIZE)
    set(arg_STACK_SIZE ${VIRHC_BOARD_STACK_SIZE})
  endif()
  math(EXPR misaligned "${arg_STACK_SIZE} % 8")
  if(NOT misaligned EQUAL 0)
    message(FATAL_ERROR "virhc_board_firmware(${target}): STACK_SIZE must be a multiple of 8")
  endif()

  set(ld ${VIRHC_BOARD_LINKER_SCRIPT})
  target_link_libraries(${target} PRIVATE virhc_hal_board)
  if(VIRHC_BOARD_FPU_UL2D)
    target_sources(${target} PRIVATE ${VIRHC_BOARD_DIR}/int64_to_double.cpp)
  endif()
  target_link_options(${target} PRIVATE
    "-L${VIRHC_BOARD_DIR}"  # where INCLUDE mps2_sections.ld is found
    "-T${ld}"
    "-Wl,--defsym=__stack_size=${arg_STACK_SIZE}"
    "-Wl,-Map=$<TARGET_FILE_DIR:${target}>/${target}.map")
  set_target_properties(${target} PROPERTIES SUFFIX ".elf"
                        LINK_DEPENDS "${ld};${VIRHC_BOARD_DIR}/mps2_sections.ld")
  add_custom_command(TARGET ${target} POST_BUILD
    COMMAND ${CMAKE_COMMAND} -DELF=$<TARGET_FILE:${target}> -DNM=${CMAKE_NM}
            -DSIZE=${VIRHC_ARM_SIZE} -DBOARD=${VIRHC_BOARD} -P ${VIRHC_BOARD_DIR}/check_elf.cmake
    COMMENT "Checking ${target}.elf for heap/exception symbols"
    VERBATIM)
endfunction()
