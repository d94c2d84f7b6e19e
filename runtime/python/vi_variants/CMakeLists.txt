# virhc_vi_<...> modules of generated C outside generated_c/ (another discretization, a
# model under test): the binding of vi_binding.cpp around each, without the rest of the
# project. tests/test_discretizations.py builds its variants with it:
#   cmake -S runtime/python/vi_variants -B DIR -DPython_EXECUTABLE=... \
#         -DVIRHC_VI_VARIANTS="<module>=<model>=<dir with <model>_vi.c>;..."
cmake_minimum_required(VERSION 3.16)
project(virhc_vi_variants LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 17)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
add_compile_options(-ffp-contract=off)  # as the project: no FMA contraction
find_package(Python 3.8 COMPONENTS Interpreter Development.Module REQUIRED)
execute_process(COMMAND ${Python_EXECUTABLE} -m nanobind --cmake_dir OUTPUT_VARIABLE nanobind_dir
                OUTPUT_STRIP_TRAILING_WHITESPACE COMMAND_ERROR_IS_FATAL ANY)
find_package(nanobind CONFIG REQUIRED PATHS ${nanobind_dir} NO_DEFAULT_PATH)
set(binding_dir ${CMAKE_CURRENT_SOURCE_DIR}/..)
foreach(variant ${VIRHC_VI_VARIANTS})
  string(REPLACE "=" ";" parts ${variant})
  list(GET parts 0 module)
  list(GET parts 1 model)
  list(GET parts 2 dir)
  string(TOUPPER ${model} model_upper)
  nanobind_add_module(${module} NB_STATIC ${binding_dir}/vi_module.cpp ${binding_dir}/vi_binding.cpp
                      ${dir}/${model}_vi.c)
  target_include_directories(${module} PRIVATE ${dir} ${binding_dir})
  target_compile_definitions(${module} PRIVATE VI_MODEL=${model} VI_UP=${model_upper}
    VI_HEADER_H="${model}_vi.h" VI_DIMS_H="${model}_dims.h" VIRHC_PY_MODULE=${module})
  # -O1 for the generated C: an RK4 Hessian is large, and -O2 gains nothing for a correctness check.
  set_source_files_properties(${dir}/${model}_vi.c TARGET_DIRECTORY ${module} PROPERTIES COMPILE_OPTIONS -O1)
  set_target_properties(${module} PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)
endforeach()
