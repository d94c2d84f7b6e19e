# <model>_fw for a POSIX host (VIRHC_MODEL picks the model).
add_executable(${VIRHC_MODEL}_fw main.cpp hal_posix.cpp monotonic_clock.cpp)
target_link_libraries(${VIRHC_MODEL}_fw PRIVATE virhc::firmware)
target_compile_options(${VIRHC_MODEL}_fw PRIVATE ${VIRHC_CXX_WARNINGS})
set_target_properties(${VIRHC_MODEL}_fw PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
add_custom_command(TARGET ${VIRHC_MODEL}_fw POST_BUILD
  COMMAND ${CMAKE_COMMAND} -E echo "${VIRHC_MODEL}_fw: $<TARGET_FILE:${VIRHC_MODEL}_fw>")
