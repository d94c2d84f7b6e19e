cmake_minimum_required(VERSION 3.16)
# One version for the Python packages and the CMake package: pyproject.toml's.
file(STRINGS ${CMAKE_CURRENT_SOURCE_DIR}/pyproject.toml virhc_version_line REGEX "^version = \"[0-9.]+\"")
string(REGEX REPLACE "^version = \"([0-9.]+)\".*" "\\1" virhc_version "${virhc_version_line}")
project(virhc VERSION ${virhc_version} LANGUAGES C CXX)
if(SKBUILD_STATE STREQUAL "editable")
  # `make setup`'s editable install: the checkout's Python runs the binaries of build/
  # (`make build`), so the wheel's build has nothing to make (cmake/python_package.cmake).
  return()
endif()
include(GNUInstallDirs)  # CMAKE_INSTALL_INCLUDEDIR / LIBDIR, used by the targets' install interfaces

# One build for the host (POSIX) and, with cmake/arm-none-eabi.cmake, the board.
option(VIRHC_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Host and board must not differ by FMA contraction (see docs/board.md).
add_compile_options(-ffp-contract=off)
# The floating-point type of the core and the generated code: double, or float for a
# microcontroller with a single-precision FPU (the Cortex-M4F board; docs/board.md).
set(VIRHC_REAL double CACHE STRING "Floating-point type of the control core and the generated model: double or float")
set_property(CACHE VIRHC_REAL PROPERTY STRINGS double float)
if(NOT VIRHC_REAL MATCHES "^(double|float)$")
  message(FATAL_ERROR "VIRHC_REAL=${VIRHC_REAL}: expected double or float")
endif()
if(VIRHC_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

# --- generated C: the model's VI, never edited by hand ------------------------
# Every model generated into the directory (python -m virhc codegen [--model FILE.py --out DIR]).
set(VIRHC_GENERATED_DIR ${CMAKE_CURRENT_SOURCE_DIR}/generated_c CACHE PATH
    "directory of the generated model code (default: the shipped models' generated_c/)")
include(cmake/select_model.cmake)
include(cmake/discretization.cmake)
virhc_generate_discretization(VIRHC_GENERATED_DIR)  # another map than the VI: its own generated C
file(GLOB model_dims RELATIVE ${VIRHC_GENERATED_DIR} CONFIGURE_DEPENDS ${VIRHC_GENERATED_DIR}/*_dims.h)
set(VIRHC_MODELS "")
foreach(dims ${model_dims})
  string(REGEX REPLACE "_dims\\.h$" "" model ${dims})
  list(APPEND VIRHC_MODELS ${model})
endforeach()
set(generated_sources "")
foreach(model ${VIRHC_MODELS})
  list(APPEND generated_sources ${VIRHC_GENERATED_DIR}/${model}_vi.c)
endforeach()
add_library(virhc_generated STATIC ${generated_sources})
add_library(virhc::generated ALIAS virhc_generated)
set_target_properties(virhc_generated PROPERTIES EXPORT_NAME generated)
target_include_directories(virhc_generated PUBLIC
  $<BUILD_INTERFACE:${VIRHC_GENERATED_DIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/virhc/generated>)
virhc_select_model(virhc_generated ${VIRHC_GENERATED_DIR})
# virhc_select_model adds <build>/generated (virhc_model.h) as a plain path; an exported
# target may name build-tree paths only inside $<BUILD_INTERFACE:>, so wrap what is there.
get_target_property(virhc_generated_includes virhc_generated INTERFACE_INCLUDE_DIRECTORIES)
list(TRANSFORM virhc_generated_includes REPLACE "^(/.*)$" "$<BUILD_INTERFACE:\\1>")
set_property(TARGET virhc_generated PROPERTY INTERFACE_INCLUDE_DIRECTORIES ${virhc_generated_includes})
set_target_properties(virhc_generated PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
# CasADi's calling convention passes work pointers the SX code never uses.
target_compile_options(virhc_generated PRIVATE -Wall -Wextra -Wno-unused-parameter -pedantic -Werror)
if(VIRHC_REAL STREQUAL "float")
  # casadi_real is the generated code's type (its headers default it to double). Unsuffixed
  # constants are float too, and cmake/generated_float_math.h makes sin, sqrt, ... the float functions: no
  # software double on a single-precision FPU.
  target_compile_definitions(virhc_generated PUBLIC casadi_real=float)
  target_compile_options(virhc_generated PRIVATE -fsingle-precision-constant
                         -include ${CMAKE_CURRENT_SOURCE_DIR}/cmake/generated_float_math.h)
endif()
option(VIRHC_OWN_POW "The generated C's pow is runtime/math/own_pow.c's, not the C library's (7.6 KB less on a board)"
       OFF)
if(VIRHC_OWN_POW)
  if(NOT VIRHC_REAL STREQUAL "double")
    message(FATAL_ERROR "VIRHC_OWN_POW is a double pow; VIRHC_REAL=${VIRHC_REAL} uses the C library's powf")
  endif()
  target_sources(virhc_generated PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/runtime/math/own_pow.c)
  target_compile_options(virhc_generated PRIVATE -include ${CMAKE_CURRENT_SOURCE_DIR}/runtime/math/own_pow.h)
endif()
if(NOT CMAKE_CROSSCOMPILING)
  target_link_libraries(virhc_generated PUBLIC m)
endif()

# --- hand-written runtime (C++17, Eigen) ---------------------------------------
include(cmake/find_eigen.cmake)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(VIRHC_CXX_WARNINGS -Wall -Wextra -Werror)
enable_testing()
add_subdirectory(runtime)
# The C++ unit tests exercise the crane (the protocol vectors and the core's tests use its
# sizes and names); a build for another model builds its firmware and the VI drivers.
# A wheel's build (SKBUILD) and the sources it ships (virhc/_source) have no tests.
if(NOT CMAKE_CROSSCOMPILING AND VIRHC_MODEL STREQUAL "crane" AND VIRHC_REAL STREQUAL "double" AND NOT SKBUILD
   AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/tests/cpp)
  add_subdirectory(tests/cpp)
endif()

# --- Python binding of the core (nanobind), one module per model: runtime/python ------
# nanobind is found through the Python interpreter that has it (the venv's: pass
# -DPython_EXECUTABLE=.venv/bin/python when it is not the first python3 on the PATH;
# Python3_EXECUTABLE is taken too).
if(NOT CMAKE_CROSSCOMPILING AND VIRHC_REAL STREQUAL "double")
  if(NOT DEFINED Python_EXECUTABLE AND DEFINED Python3_EXECUTABLE)
    set(Python_EXECUTABLE ${Python3_EXECUTABLE})
  elseif(NOT DEFINED Python_EXECUTABLE AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/.venv/bin/python)
    set(Python_EXECUTABLE ${CMAKE_CURRENT_SOURCE_DIR}/.venv/bin/python)
  endif()
  # nanobind's CMake wants FindPython's names (Python_*).
  find_package(Python 3.8 COMPONENTS Interpreter Development.Module QUIET)
  set(virhc_nanobind_dir "")
  if(Python_FOUND)
    execute_process(COMMAND ${Python_EXECUTABLE} -m nanobind --cmake_dir
                    OUTPUT_VARIABLE virhc_nanobind_dir OUTPUT_STRIP_TRAILING_WHITESPACE
                    RESULT_VARIABLE virhc_nanobind_rc ERROR_QUIET)
    if(NOT virhc_nanobind_rc EQUAL 0)
      set(virhc_nanobind_dir "")
    endif()
  endif()
  # Not in a sanitized build: its modules would need the sanitizer runtime preloaded into Python.
  if(virhc_nanobind_dir AND NOT VIRHC_SANITIZE)
    set(virhc_python_default ON)
  else()
    set(virhc_python_default OFF)
  endif()
  option(VIRHC_PYTHON "Build the Python modules of the core (needs nanobind in Python_EXECUTABLE's environment)"
         ${virhc_python_default})
  if(VIRHC_PYTHON)
    if(NOT virhc_nanobind_dir)
      message(FATAL_ERROR "VIRHC_PYTHON=ON but '${Python_EXECUTABLE}' -m nanobind --cmake_dir failed: "
                          "pip install 'nanobind>=2.4' into that Python, or set Python_EXECUTABLE")
    endif()
    find_package(nanobind CONFIG REQUIRED PATHS ${virhc_nanobind_dir} NO_DEFAULT_PATH)
    message(STATUS "virhc: Python modules (nanobind ${nanobind_VERSION}, ${Python_EXECUTABLE}) into ${CMAKE_BINARY_DIR}/python")
    add_subdirectory(runtime/python)
  else()
    message(STATUS "virhc: no Python modules (VIRHC_PYTHON=OFF or nanobind not found with "
                   "'${Python_EXECUTABLE}'): the tests and benchmarks that use virhc/host/core_binding.py need them")
  endif()
endif()

# --- install / export: find_package(virhc) and virhc::core for other CMake projects ----
# Host builds only: the board build links firmware images, not a package for others.
# The package is of this build's model and discretization (VIRHC_MODEL, VIRHC_DISCRETIZATION):
# virhc_model.h and the generated C are that model's.
if(SKBUILD)
  include(cmake/python_package.cmake)
elseif(NOT CMAKE_CROSSCOMPILING)
  include(CMakePackageConfigHelpers)
  set(virhc_cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/virhc)
  install(TARGETS virhc_generated virhc_protocol_enums virhc_protocol virhc_core virhc_firmware
          EXPORT virhcTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
  # Headers under include/virhc/ as they lie under runtime/, so that the same #include lines
  # resolve (the include directories above mirror these).
  set(virhc_include_dir ${CMAKE_INSTALL_INCLUDEDIR}/virhc)
  install(DIRECTORY runtime/core/ DESTINATION ${virhc_include_dir}/core FILES_MATCHING PATTERN "*.hpp")
  install(DIRECTORY runtime/protocol/ DESTINATION ${virhc_include_dir}/protocol FILES_MATCHING PATTERN "*.hpp"
          PATTERN "message_text.hpp" EXCLUDE)  # the text form is for the tests only
  install(FILES runtime/firmware/firmware.hpp DESTINATION ${virhc_include_dir}/firmware)
  install(FILES runtime/hal/hal.hpp DESTINATION ${virhc_include_dir}/hal)  # what a user's HAL implements
  file(GLOB virhc_generated_headers ${VIRHC_GENERATED_DIR}/*.h)
  install(FILES ${virhc_generated_headers} ${CMAKE_BINARY_DIR}/generated/virhc_model.h
          DESTINATION ${virhc_include_dir}/generated)
  install(EXPORT virhcTargets NAMESPACE virhc:: DESTINATION ${virhc_cmake_dir})
  configure_package_config_file(cmake/virhcConfig.cmake.in ${CMAKE_BINARY_DIR}/virhcConfig.cmake
                                INSTALL_DESTINATION ${virhc_cmake_dir})
  # 0.x: a minor version may break the interface.
  write_basic_package_version_file(${CMAKE_BINARY_DIR}/virhcConfigVersion.cmake
                                   COMPATIBILITY SameMinorVersion)
  install(FILES ${CMAKE_BINARY_DIR}/virhcConfig.cmake ${CMAKE_BINARY_DIR}/virhcConfigVersion.cmake
          DESTINATION ${virhc_cmake_dir})
endif()
