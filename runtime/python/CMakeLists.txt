# The Python binding of the C++ core (nanobind), written into <build>/python/:
#   virhc_core_<VIRHC_MODEL>  the core of this build's model: optimizer, Riccati, barriers, the
#                             control core's closed loop (crane), the firmware in process, and
#                             the model's VI as the submodule vi;
#   virhc_vi_<model>          the generated VI alone, for every model this build compiles.
# virhc/host/core_binding.py finds and imports them. nanobind comes from the Python interpreter
# (python -m nanobind --cmake_dir); set Python3_EXECUTABLE to the venv's python.
set(virhc_python_dir ${CMAKE_BINARY_DIR}/python)
set(inproc_dir ${CMAKE_SOURCE_DIR}/runtime/hal/inproc)

# The core is built without exceptions; nanobind reports errors by them. Source-level options
# come after the target's (and after those virhc_core carries), so -fexceptions wins here.
function(virhc_python_exceptions)
  set_source_files_properties(${ARGN}
                              PROPERTIES COMPILE_OPTIONS "-fexceptions")
endfunction()

function(virhc_python_vi_sources target model)
  string(TOUPPER ${model} model_upper)
  target_compile_definitions(${target} PRIVATE VI_MODEL=${model} VI_UP=${model_upper}
    VI_HEADER_H="${model}_vi.h" VI_DIMS_H="${model}_dims.h" VIRHC_PY_MODULE=${target})
endfunction()

foreach(model ${VIRHC_MODELS})
  nanobind_add_module(virhc_vi_${model} NB_STATIC vi_module.cpp vi_binding.cpp)
  virhc_python_vi_sources(virhc_vi_${model} ${model})
  target_link_libraries(virhc_vi_${model} PRIVATE virhc::generated)
  target_compile_options(virhc_vi_${model} PRIVATE -Wall -Wextra)
  set_target_properties(virhc_vi_${model} PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${virhc_python_dir})
endforeach()

set(core_module virhc_core_${VIRHC_MODEL})
set(core_sources core_module.cpp vi_binding.cpp optimizer_binding.cpp firmware_binding.cpp
    ${inproc_dir}/hal_inproc.cpp ${CMAKE_SOURCE_DIR}/runtime/hal/posix/monotonic_clock.cpp)
nanobind_add_module(${core_module} NB_STATIC ${core_sources})
virhc_python_vi_sources(${core_module} ${VIRHC_MODEL})
target_link_libraries(${core_module} PRIVATE virhc::firmware virhc::core)
target_include_directories(${core_module} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_SOURCE_DIR}/runtime)
target_compile_options(${core_module} PRIVATE -Wall -Wextra)
set_target_properties(${core_module} PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${virhc_python_dir})
virhc_python_exceptions(vi_module.cpp vi_binding.cpp ${core_sources})
