# C++ unit tests: one binary per file, each registered with ctest.
function(virhc_cpp_test name)
  add_executable(${name} ${name}.cpp)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE ${ARGN})
  target_compile_options(${name} PRIVATE ${VIRHC_CXX_WARNINGS})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  add_test(NAME ${name} COMMAND ${name} WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
endfunction()

# The protocol against the shared vectors (runtime/protocol/protocol_vectors.txt, read
# relative to the source root), through the text form of every message (tests only).
add_library(virhc_protocol_text STATIC ${CMAKE_SOURCE_DIR}/runtime/protocol/generated/message_text.cpp)
target_link_libraries(virhc_protocol_text PUBLIC virhc_protocol)
target_compile_options(virhc_protocol_text PRIVATE ${VIRHC_CXX_WARNINGS})
virhc_cpp_test(test_protocol virhc_protocol_text)
target_compile_options(test_protocol PRIVATE -fno-exceptions -fno-rtti)

virhc_cpp_test(test_control_core virhc_core)
virhc_cpp_test(test_no_heap virhc_core)
virhc_cpp_test(test_core_safety virhc_core)
virhc_cpp_test(test_core_barriers virhc_core)

# The small board builds' pow (VIRHC_OWN_POW), on the host against the C library's.
virhc_cpp_test(test_own_pow)
target_sources(test_own_pow PRIVATE ${CMAKE_SOURCE_DIR}/runtime/math/own_pow.c)
target_include_directories(test_own_pow PRIVATE ${CMAKE_SOURCE_DIR}/runtime/math)
