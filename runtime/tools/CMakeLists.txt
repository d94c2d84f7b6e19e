# Host-only tools: benchmarks of the solver alone.
add_executable(solver_bench solver_bench.cpp)
target_link_libraries(solver_bench PRIVATE virhc::core)
target_compile_options(solver_bench PRIVATE ${VIRHC_CXX_WARNINGS})
set_target_properties(solver_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
