# The host <-> firmware protocol codec (runtime/protocol.md). Freestanding C++17: no heap,
# no exceptions, no RTTI, so the same sources build for the board. generated/ is written by
# `python -m codegen` from codegen/protocol/catalog.py; COBS, CRC and framing are by hand.

# The codes alone (modes, statuses, flags, field ids): the control core uses them too.
add_library(virhc_protocol_enums INTERFACE)
target_include_directories(virhc_protocol_enums INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/generated)

add_library(virhc_protocol STATIC
  crc16.cpp
  cobs.cpp
  frame.cpp
  generated/messages.cpp)
# Users include "protocol/messages.hpp" or "messages.hpp"; the sources include their siblings.
target_include_directories(virhc_protocol PUBLIC
  ${CMAKE_CURRENT_SOURCE_DIR}/..
  ${CMAKE_CURRENT_SOURCE_DIR}
  ${CMAKE_CURRENT_SOURCE_DIR}/generated)
target_link_libraries(virhc_protocol PUBLIC virhc_generated virhc_protocol_enums)
target_compile_options(virhc_protocol PRIVATE ${VIRHC_CXX_WARNINGS} -fno-exceptions -fno-rtti)
