# Eigen, with one minimum version for every target of a project that includes this file:
# from CMAKE_PREFIX_PATH, a system install (Debian's libeigen3-dev), or else the cmeel-eigen
# wheel of the repository's venv (`make setup`), so that a plain `cmake -S . -B build` works
# after the Python setup without being told where Eigen is.
set(VIRHC_EIGEN_MIN_VERSION 3.4)
find_package(Eigen3 ${VIRHC_EIGEN_MIN_VERSION} QUIET NO_MODULE)
if(NOT Eigen3_FOUND)
  file(GLOB virhc_venv_eigen ${CMAKE_CURRENT_LIST_DIR}/../.venv/lib/python3*/site-packages/cmeel.prefix)
  find_package(Eigen3 ${VIRHC_EIGEN_MIN_VERSION} QUIET NO_MODULE PATHS ${virhc_venv_eigen}
               NO_CMAKE_FIND_ROOT_PATH)
endif()
set(virhc_python ${Python_EXECUTABLE})
if(NOT virhc_python)
  set(virhc_python ${Python3_EXECUTABLE})
endif()
if(NOT Eigen3_FOUND AND virhc_python)
  # A wheel's build (scikit-build-core names the interpreter): the cmeel-eigen wheel wherever that
  # interpreter imports from. pip's isolated build puts its build requirements in an overlay that
  # is on sys.path but is not the interpreter's own site-packages, so sys.path is what to search.
  execute_process(COMMAND ${virhc_python} -c
                  "import os, sys; print(*(os.path.join(p, 'cmeel.prefix') for p in sys.path if os.path.isdir(os.path.join(p, 'cmeel.prefix'))), sep=chr(10))"
                  OUTPUT_VARIABLE virhc_python_eigen OUTPUT_STRIP_TRAILING_WHITESPACE)
  string(REPLACE "\n" ";" virhc_python_eigen "${virhc_python_eigen}")
  find_package(Eigen3 ${VIRHC_EIGEN_MIN_VERSION} QUIET NO_MODULE PATHS ${virhc_python_eigen}
               NO_CMAKE_FIND_ROOT_PATH)
endif()
if(NOT Eigen3_FOUND)
  message(FATAL_ERROR "Eigen ${VIRHC_EIGEN_MIN_VERSION} or newer not found (searched: CMAKE_PREFIX_PATH, the system, "
                      ".venv, and the cmeel-eigen wheel on ${virhc_python}'s sys.path). Run `make setup` (installs the "
                      "cmeel-eigen wheel into .venv, found from there), install libeigen3-dev, or pass "
                      "-DCMAKE_PREFIX_PATH=<a prefix with share/eigen3/cmake>.")
endif()
