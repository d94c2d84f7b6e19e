# The firmware loop shared by every target: protocol + control core behind the HAL.
# (A user of the installed package supplies the HAL, include/virhc/hal/hal.hpp.)
add_library(virhc_firmware STATIC firmware.cpp)
add_library(virhc::firmware ALIAS virhc_firmware)
set_target_properties(virhc_firmware PROPERTIES EXPORT_NAME firmware)
target_include_directories(virhc_firmware PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/virhc/firmware>)
target_link_libraries(virhc_firmware PUBLIC virhc::core virhc::protocol)
target_compile_options(virhc_firmware PRIVATE ${VIRHC_CXX_WARNINGS})
