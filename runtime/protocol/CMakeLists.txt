# The host <-> firmware protocol codec (runtime/protocol.md). Freestanding C++17: no heap,
# no exceptions, no RTTI, so the same sources build for the board. generated/ is written by
# `python -m virhc codegen` from virhc.codegen/protocol/catalog.py; COBS, CRC and framing are by hand.

# The codes alone (modes, statuses, flags, field ids): the control core uses them too.
add_library(virhc_protocol_enums INTERFACE)
add_library(virhc::protocol_enums ALIAS virhc_protocol_enums)
set_target_properties(virhc_protocol_enums PROPERTIES EXPORT_NAME protocol_enums)
# Source-tree paths for the build, the mirrored include/virhc/ layout once installed.
target_include_directories(virhc_protocol_enums INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/generated>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/virhc/protocol/generated>)

add_library(virhc_protocol STATIC
  crc16.cpp
  cobs.cpp
  frame.cpp
  generated/messages.cpp)
# virhc::protocol for users in this tree and, exported under that name, for find_package(virhc).
add_library(virhc::protocol ALIAS virhc_protocol)
set_target_properties(virhc_protocol PROPERTIES EXPORT_NAME protocol)
# Users include "protocol/messages.hpp" or "messages.hpp"; the sources include their siblings.
target_include_directories(virhc_protocol PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/..>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/generated>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/virhc>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/virhc/protocol>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/virhc/protocol/generated>)
target_compile_features(virhc_protocol PUBLIC cxx_std_17)  # carried to users of the installed package
target_link_libraries(virhc_protocol PUBLIC virhc::generated virhc::protocol_enums)
target_compile_options(virhc_protocol PRIVATE ${VIRHC_CXX_WARNINGS} -fno-exceptions -fno-rtti)
