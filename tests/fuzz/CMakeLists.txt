# The fuzz harnesses (libFuzzer, clang): a standalone project over the runtime's own CMake files.
#
#   cmake -S tests/fuzz -B build-fuzz -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
#         -DCMAKE_PREFIX_PATH=<eigen prefix>          (tools/fuzz.sh does this)
#
# VIRHC_FUZZ_COVERAGE=ON builds the same harnesses with -fprofile-instr-generate
# -fcoverage-mapping instead of ASan/UBSan (tools/fuzz-coverage.sh).
cmake_minimum_required(VERSION 3.16)
project(virhc_fuzz LANGUAGES C CXX)

option(VIRHC_FUZZ_COVERAGE "Source-based coverage instead of ASan + UBSan" OFF)
option(VIRHC_FUZZ_WERROR "Keep the runtime's -Werror under clang" ON)
option(VIRHC_FUZZ_SANITIZE_GENERATED "ASan/UBSan also in the generated C (slower)" ON)

if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "the fuzz build needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang")
endif()
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

get_filename_component(VIRHC_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/../.. ABSOLUTE)

# The same global settings as the top CMakeLists.txt (it cannot be included as a
# subproject: runtime/protocol's unit test is located through CMAKE_SOURCE_DIR).
add_compile_options(-ffp-contract=off)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(VIRHC_FUZZ_WERROR)
  set(VIRHC_CXX_WARNINGS -Wall -Wextra -Werror)
else()
  set(VIRHC_CXX_WARNINGS -Wall -Wextra)
endif()

# Instrument the runtime too: libFuzzer's coverage and the sanitizers in the libraries,
# the fuzzer's main only where a harness is linked.
if(VIRHC_FUZZ_COVERAGE)
  # Counter relocation: with LLVM_PROFILE_FILE=...%c the counters live in the profile file
  # itself (continuous mode), so inputs that abort or time out still count.
  set(fuzz_instrument -fsanitize=fuzzer-no-link -fprofile-instr-generate -fcoverage-mapping
      -mllvm -runtime-counter-relocation)
  set(fuzz_link -fsanitize=fuzzer -fprofile-instr-generate -fcoverage-mapping)
else()
  set(fuzz_instrument -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
      -fno-omit-frame-pointer)
  set(fuzz_link -fsanitize=fuzzer,address,undefined)
endif()


# --- generated C (as in the top CMakeLists.txt; only the crane model is needed) ---------
add_library(virhc_generated STATIC ${VIRHC_ROOT}/generated_c/crane_vi.c)
add_library(virhc::generated ALIAS virhc_generated)  # the name runtime/ links it by
target_include_directories(virhc_generated PUBLIC ${VIRHC_ROOT}/generated_c)
include(${VIRHC_ROOT}/cmake/select_model.cmake)
virhc_select_model(virhc_generated ${VIRHC_ROOT}/generated_c)
set_target_properties(virhc_generated PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(virhc_generated PRIVATE -Wall -Wextra -Wno-unused-parameter -pedantic)
target_link_libraries(virhc_generated PUBLIC m)
if(VIRHC_FUZZ_SANITIZE_GENERATED OR VIRHC_FUZZ_COVERAGE)
  target_compile_options(virhc_generated PRIVATE ${fuzz_instrument})
else()
  # CasADi's straight-line code on fixed-size arrays: coverage feedback only (~10% faster).
  target_compile_options(virhc_generated PRIVATE -fsanitize=fuzzer-no-link)
endif()

# Every target from here on (the runtime and the harnesses) is instrumented.
add_compile_options(${fuzz_instrument})

# --- the runtime's own library definitions ----------------------------------------------
# runtime/protocol also defines its unit test through CMAKE_SOURCE_DIR; it is skipped (as
# for the board) by seeing CMAKE_CROSSCOMPILING in this function's scope only.
function(virhc_fuzz_add_runtime)
  set(CMAKE_CROSSCOMPILING TRUE)
  add_subdirectory(${VIRHC_ROOT}/runtime/protocol ${CMAKE_BINARY_DIR}/runtime/protocol)
endfunction()
virhc_fuzz_add_runtime()
include(${VIRHC_ROOT}/cmake/find_eigen.cmake)
add_subdirectory(${VIRHC_ROOT}/runtime/core ${CMAKE_BINARY_DIR}/runtime/core)
add_subdirectory(${VIRHC_ROOT}/runtime/firmware ${CMAKE_BINARY_DIR}/runtime/firmware)

# --- harnesses ---------------------------------------------------------------------------
function(virhc_fuzzer name)
  add_executable(${name} ${ARGN})
  target_compile_options(${name} PRIVATE -Wall -Wextra)
  target_link_options(${name} PRIVATE ${fuzz_link})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
endfunction()

virhc_fuzzer(fuzz_decoders fuzz_decoders.cpp)
target_link_libraries(fuzz_decoders PRIVATE virhc_protocol)

# firmware::init() puts every global of the loop back into its power-up state: each input
# starts from there.
virhc_fuzzer(fuzz_firmware fuzz_firmware.cpp fake_hal.cpp)
target_include_directories(fuzz_firmware PRIVATE ${VIRHC_ROOT}/runtime ${VIRHC_ROOT}/runtime/firmware)
target_link_libraries(fuzz_firmware PRIVATE virhc_firmware)
