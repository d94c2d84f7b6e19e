# The runtime: protocol codec, control core, the firmware loop, and one firmware per target.
add_subdirectory(protocol)
add_subdirectory(core)
add_subdirectory(firmware)
# Small flash: the serial link (the protocol codec, the firmware loop) for size. It handles
# frames, not the optimizer's stages, so -Os there costs few instructions; the control core
# keeps -O2 (-Os made its Eigen code 3.8 times as many instructions, docs/board.md).
option(VIRHC_LINK_FOR_SIZE "Compile the protocol codec and the firmware loop with -Os" OFF)
if(VIRHC_LINK_FOR_SIZE)
  target_compile_options(virhc_protocol PRIVATE -Os)
  target_compile_options(virhc_firmware PRIVATE -Os)
  # The servo model's chain rule runs only when CONFIGURE asks for servos; its Eigen code is
  # the core's largest that a run without them never executes.
  set_source_files_properties(core/servo_lag.cpp TARGET_DIRECTORY virhc_core PROPERTIES COMPILE_OPTIONS -Os)
endif()
if(CMAKE_CROSSCOMPILING)
  add_subdirectory(hal/board)
else()
  add_subdirectory(hal/posix)
endif()
