# The host <-> firmware protocol codec (runtime/protocol.md). Freestanding C++17: no heap,
# no exceptions, no RTTI, so the same sources build for the board.
add_library(virhc_protocol STATIC
  crc16.cpp
  cobs.cpp
  frame.cpp
  messages.cpp
  names.cpp)
# Users include "protocol/messages.hpp"; the sources include their siblings directly.
target_include_directories(virhc_protocol PUBLIC
  ${CMAKE_CURRENT_SOURCE_DIR}/..
  ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(virhc_protocol PUBLIC virhc_generated)
target_compile_options(virhc_protocol PRIVATE ${VIRHC_CXX_WARNINGS} -fno-exceptions -fno-rtti)

if(NOT CMAKE_CROSSCOMPILING)
  # Reads runtime/protocol/protocol_vectors.txt relative to the source root.
  add_executable(test_protocol ${CMAKE_SOURCE_DIR}/tests/cpp/test_protocol.cpp)
  target_include_directories(test_protocol PRIVATE ${CMAKE_SOURCE_DIR}/tests/cpp)
  target_link_libraries(test_protocol PRIVATE virhc_protocol)
  target_compile_options(test_protocol PRIVATE ${VIRHC_CXX_WARNINGS} -fno-exceptions -fno-rtti)
  set_target_properties(test_protocol PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  add_test(NAME test_protocol COMMAND test_protocol WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
endif()
