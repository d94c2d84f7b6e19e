# The firmware loop shared by every target: protocol + control core behind the HAL.
add_library(virhc_firmware STATIC firmware.cpp)
target_include_directories(virhc_firmware PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(virhc_firmware PUBLIC virhc_core virhc_protocol)
target_compile_options(virhc_firmware PRIVATE ${VIRHC_CXX_WARNINGS})
