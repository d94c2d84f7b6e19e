# A project outside the tree that uses an installed virhc (tests/test_build_hygiene.py):
#   cmake -S tests/cmake_consumer -B <dir> -DCMAKE_PREFIX_PATH="<virhc prefix>;<Eigen prefix>"
cmake_minimum_required(VERSION 3.16)
project(virhc_consumer LANGUAGES C CXX)

# Finds Eigen itself (find_dependency in virhcConfig.cmake); C++17 comes with virhc::core.
find_package(virhc 0.1 REQUIRED)

add_executable(virhc_consumer main.cpp)
target_link_libraries(virhc_consumer PRIVATE virhc::core)
