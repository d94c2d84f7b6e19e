# What `pip install .` (scikit-build-core, SKBUILD defined) puts into the wheel beside the
# Python package virhc/:
#   virhc/_bin/<model>_fw   the host firmware of the default model, so that `virhc run` works
#                           without a compiler;
#   virhc/_source/          the CMake project (CMakeLists.txt, cmake/, runtime/, generated_c/,
#                           tools/, examples/, pyproject.toml for the version), from which `virhc build
#                           --model FILE` builds any model's firmware under $VIRHC_HOME.
#   virhc/_core/virhc_core_<model>  the core's Python binding (runtime/python): the in-process target.
# An editable install (`make setup`) stops at the top of CMakeLists.txt: a checkout runs build/'s binaries.
install(TARGETS ${VIRHC_MODEL}_fw RUNTIME DESTINATION virhc/_bin)
if(TARGET virhc_core_${VIRHC_MODEL})  # the in-process target (virhc/host/core_binding.py)
  install(TARGETS virhc_core_${VIRHC_MODEL} LIBRARY DESTINATION virhc/_core)
endif()
install(FILES CMakeLists.txt pyproject.toml CMakePresets.json DESTINATION virhc/_source)
install(DIRECTORY cmake runtime tools examples DESTINATION virhc/_source USE_SOURCE_PERMISSIONS
        PATTERN "__pycache__" EXCLUDE)
install(DIRECTORY ${VIRHC_GENERATED_DIR}/ DESTINATION virhc/_source/generated_c)
