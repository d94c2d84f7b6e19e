# The discrete map the firmware's model steps with: -DVIRHC_DISCRETIZATION=vi (default, the
# checked-in generated_c/) or vi-left, euler, rk4 (docs/discretizations.md). Another map than
# the VI is generated at configure time by `python -m virhc codegen` into <build>/generated_<map>/,
# which then stands in for VIRHC_GENERATED_DIR: the same runtime compiles against it unchanged.
# (A model of your own: generate it with --discretization yourself and give VIRHC_GENERATED_DIR;
# `python -m virhc run --discretization` does that.)
set(VIRHC_DISCRETIZATION vi CACHE STRING "the discrete map of the model: vi, vi-left, euler or rk4")
set_property(CACHE VIRHC_DISCRETIZATION PROPERTY STRINGS vi vi-left euler rk4)
set(VIRHC_REPOSITORY_DIR ${CMAKE_CURRENT_LIST_DIR}/..)  # (inside the function it is the caller's)

function(virhc_generate_discretization out_var)
  if(VIRHC_DISCRETIZATION STREQUAL "vi")
    return()
  endif()
  if(NOT VIRHC_DISCRETIZATION MATCHES "^(vi-left|euler|rk4)$")
    message(FATAL_ERROR "VIRHC_DISCRETIZATION=${VIRHC_DISCRETIZATION}: choose vi, vi-left, euler or rk4")
  endif()
  set(venv_python ${VIRHC_REPOSITORY_DIR}/.venv/bin/python)
  if(EXISTS ${venv_python})
    set(python ${venv_python})
  else()
    find_package(Python3 REQUIRED COMPONENTS Interpreter)
    set(python ${Python3_EXECUTABLE})
  endif()
  set(out ${CMAKE_BINARY_DIR}/generated_${VIRHC_DISCRETIZATION})
  execute_process(
    COMMAND ${python} -m virhc codegen --model ${VIRHC_MODEL} --discretization ${VIRHC_DISCRETIZATION} --out ${out}
    WORKING_DIRECTORY ${VIRHC_REPOSITORY_DIR}
    RESULT_VARIABLE rc OUTPUT_VARIABLE log ERROR_VARIABLE log)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "generating ${VIRHC_MODEL} with ${VIRHC_DISCRETIZATION} failed:\n${log}")
  endif()
  # A changed code generator configures (and so generates) again.
  file(GLOB_RECURSE codegen_sources ${VIRHC_REPOSITORY_DIR}/codegen/*.py)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${codegen_sources})
  message(STATUS "virhc: ${VIRHC_MODEL} stepped by ${VIRHC_DISCRETIZATION}, generated into ${out}")
  set(${out_var} ${out} PARENT_SCOPE)
endfunction()
