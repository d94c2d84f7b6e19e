# What `pip install .` (scikit-build-core, SKBUILD defined) puts into the wheel beside the
# Python package virhc/:
#   virhc/_bin/<model>_fw   the host firmware of the default model, so that `virhc run` works
#                           without a compiler;
#   virhc/_source/          the CMake project (CMakeLists.txt, cmake/, runtime/, generated_c/,
#                           tools/, examples/, pyproject.toml for the version), from which `virhc build
#                           --model FILE` builds any model's firmware under $VIRHC_HOME.
# The Python binding of the core (runtime/python) installs itself into virhc/ when it is built.
# An editable install (`make setup`) stops at the top of CMakeLists.txt: a checkout runs build/'s binaries.
install(TARGETS ${VIRHC_MODEL}_fw RUNTIME DESTINATION virhc/_bin)
install(FILES CMakeLists.txt pyproject.toml CMakePresets.json DESTINATION virhc/_source)
install(DIRECTORY cmake runtime tools examples DESTINATION virhc/_source USE_SOURCE_PERMISSIONS
        PATTERN "__pycache__" EXCLUDE)
install(DIRECTORY ${VIRHC_GENERATED_DIR}/ DESTINATION virhc/_source/generated_c)
