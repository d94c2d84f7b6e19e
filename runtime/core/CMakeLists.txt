# The portable control core: model wrapper, optimizer, estimator, controllers.
find_package(Eigen3 3.3 REQUIRED NO_MODULE)

add_library(virhc_core STATIC
  model.cpp
  riccati.cpp
  optimizer.cpp
  reference.cpp
  ekf.cpp
  rhc.cpp
  config.cpp
  config_message.cpp
  control_core.cpp
)
target_include_directories(virhc_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/..)
target_link_libraries(virhc_core PUBLIC virhc_generated virhc_protocol Eigen3::Eigen)
target_compile_options(virhc_core PRIVATE ${VIRHC_CXX_WARNINGS})
# Same arithmetic on host and board: no exceptions, Eigen's lazy products for every
# size used here (its cache-friendly path links a heap fallback), no vectorization
# differences in the reductions that feed branch decisions.
target_compile_options(virhc_core PUBLIC -fno-exceptions)
target_compile_definitions(virhc_core PUBLIC
  EIGEN_CACHEFRIENDLY_PRODUCT_THRESHOLD=64
  EIGEN_MPL2_ONLY)
if(DEFINED VIRHC_MAX_HORIZON)
  target_compile_definitions(virhc_core PUBLIC VIRHC_MAX_HORIZON=${VIRHC_MAX_HORIZON})
endif()
