# cmake -DELF=<fw.elf> -DNM=<arm-none-eabi-nm> -DSIZE=<arm-none-eabi-size> [-DBOARD=m7|m4f] -P check_elf.cmake
#
# Run after every firmware link (virhc_board_firmware). Fails, and deletes the ELF so that
# nothing runs it by mistake, when the ELF defines any symbol of the heap, of C++
# exceptions or of operator new: the firmware must run with no allocation at all.
# Then prints text/data/bss, the use of each memory region and the stack size (the regions
# are 4 MiB of code, 4 MiB of RAM and 16 MiB of PSRAM on either board).
cmake_minimum_required(VERSION 3.16)
foreach(var ELF NM SIZE)
  if(NOT ${var})
    message(FATAL_ERROR "check_elf.cmake: -D${var}=... is required")
  endif()
endforeach()
get_filename_component(name ${ELF} NAME)

execute_process(COMMAND ${NM} ${ELF} OUTPUT_VARIABLE nm_out RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "${NM} ${ELF} failed (${rc})")
endif()
set(forbidden malloc _malloc_r calloc _calloc_r realloc _realloc_r free _free_r
              _sbrk _sbrk_r __cxa_throw __cxa_allocate_exception)
set(found "")
set(stack_bottom "")
set(stack_top "")
string(REPLACE "\n" ";" nm_lines "${nm_out}")
foreach(line IN LISTS nm_lines)
  if(NOT line MATCHES "^([0-9a-fA-F]*) +([A-Za-z]) (.+)$")
    continue()
  endif()
  set(addr ${CMAKE_MATCH_1})
  set(kind ${CMAKE_MATCH_2})
  set(sym ${CMAKE_MATCH_3})
  if(sym STREQUAL "__stack_bottom")
    set(stack_bottom ${addr})
  elseif(sym STREQUAL "__stack_top")
    set(stack_top ${addr})
  endif()
  # Only definitions count: a weak undefined reference ("w") links no code.
  if(kind MATCHES "^[Uwv]$")
    continue()
  endif()
  # _Znwj/_Znaj and their nothrow/aligned variants are operator new / new[].
  if(sym IN_LIST forbidden OR sym MATCHES "^_Zn[wa]")
    list(APPEND found ${sym})
  endif()
endforeach()
if(found)
  list(REMOVE_DUPLICATES found)
  string(REPLACE ";" " " found_text "${found}")
  file(REMOVE ${ELF})
  message(FATAL_ERROR
    "${name}: forbidden symbols in the firmware: ${found_text}\n"
    "Something allocates or throws (newlib printf, std::vector, Eigen GEMM/dynamic sizes, "
    "operator new...). See the link map beside the ELF for who pulled them in; "
    "${name} was deleted.")
endif()

# Size report. Berkeley format: text = code + read-only data, data = initialised RAM
# (its image also lives in CODE), bss = zeroed RAM, including the stack and .psram_bss.
execute_process(COMMAND ${SIZE} ${ELF} OUTPUT_VARIABLE berkeley RESULT_VARIABLE rc)
execute_process(COMMAND ${SIZE} -A -d ${ELF} OUTPUT_VARIABLE sysv)
if(NOT rc EQUAL 0 OR NOT berkeley MATCHES "\n *([0-9]+)[ \t]+([0-9]+)[ \t]+([0-9]+)")
  message(FATAL_ERROR "${SIZE} ${ELF} failed:\n${berkeley}")
endif()
set(text ${CMAKE_MATCH_1})
set(data ${CMAKE_MATCH_2})
set(bss ${CMAKE_MATCH_3})
set(psram 0)
if(sysv MATCHES "\n\\.psram_bss +([0-9]+)")
  set(psram ${CMAKE_MATCH_1})
endif()
if(stack_bottom STREQUAL "" OR stack_top STREQUAL "")
  message(FATAL_ERROR "${name}: no __stack_bottom/__stack_top: not linked with mps2_an500.ld or mps2_an386.ld?")
endif()
math(EXPR stack "0x${stack_top} - 0x${stack_bottom}")
math(EXPR code_used "${text} + ${data}")
math(EXPR ram_used "${data} + ${bss} - ${psram}")
math(EXPR code_pm "${code_used} * 1000 / 4194304")
math(EXPR ram_pm "${ram_used} * 1000 / 4194304")
message(STATUS "${name} (board ${BOARD}): text=${text} data=${data} bss=${bss} stack=${stack} "
               "(CODE ${code_used}/4194304 = ${code_pm} permille, "
               "RAM ${ram_used}/4194304 = ${ram_pm} permille incl. stack, "
               "PSRAM ${psram}/16777216)")
