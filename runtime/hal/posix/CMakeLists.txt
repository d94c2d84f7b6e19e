# crane_fw for a POSIX host.
add_executable(crane_fw main.cpp hal_posix.cpp)
target_link_libraries(crane_fw PRIVATE virhc_firmware)
target_compile_options(crane_fw PRIVATE ${VIRHC_CXX_WARNINGS})
set_target_properties(crane_fw PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
add_custom_command(TARGET crane_fw POST_BUILD
  COMMAND ${CMAKE_COMMAND} -E echo "crane_fw: $<TARGET_FILE:crane_fw>")
