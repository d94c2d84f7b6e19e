# The portable control core: model wrapper, optimizer, estimator, controllers.
# Eigen3::Eigen comes from the project (cmake/find_eigen.cmake).

add_library(virhc_core STATIC
  model.cpp
  model_facts.cpp
  servo_lag.cpp
  riccati.cpp
  optimizer.cpp
  path_barrier.cpp
  output_cost.cpp
  reference.cpp
  ekf.cpp
  rhc.cpp
  solve.cpp
  config.cpp
  config_message.cpp
  control_core.cpp
)
# virhc::core for users in this tree and, exported under that name, for find_package(virhc).
add_library(virhc::core ALIAS virhc_core)
set_target_properties(virhc_core PROPERTIES EXPORT_NAME core)
# --- build options: what a small board leaves out (docs/board.md, "Small builds") ---
set(VIRHC_CONTROLLERS all CACHE STRING
    "Controllers built in: all, or rhc (ik, lqr, rhc; no full-horizon plan in RAM)")
set_property(CACHE VIRHC_CONTROLLERS PROPERTY STRINGS all rhc)
if(VIRHC_CONTROLLERS STREQUAL "all")
  target_sources(virhc_core PRIVATE full_horizon.cpp)
elseif(VIRHC_CONTROLLERS STREQUAL "rhc")
  target_compile_definitions(virhc_core PUBLIC VIRHC_FULL_HORIZON=0)
else()
  message(FATAL_ERROR "VIRHC_CONTROLLERS=${VIRHC_CONTROLLERS}: expected all or rhc")
endif()
# The most VI substeps per control interval (CONFIGURE substeps, INFO max_substeps). Every
# stored step solution holds this many, so it costs RAM per step of horizon: the host allows 8,
# a board what its RAM budget leaves beside the crane's 320-step capacity and 64 kept
# linearizations (capacity.hpp): 4 on the M7's 512 KiB, 2 on the M4F's 256 KiB.
if(CMAKE_CROSSCOMPILING AND VIRHC_BOARD STREQUAL "m4f")
  set(virhc_max_substeps_default 2)
elseif(CMAKE_CROSSCOMPILING)
  set(virhc_max_substeps_default 4)
else()
  set(virhc_max_substeps_default 8)
endif()
set(VIRHC_MAX_SUBSTEPS ${virhc_max_substeps_default} CACHE STRING
    "Most VI substeps per control interval (CONFIGURE substeps): RAM per step of horizon grows with it")
target_compile_definitions(virhc_core PUBLIC VIRHC_MAX_SUBSTEPS=${VIRHC_MAX_SUBSTEPS})
set(VIRHC_STORE_LINEARIZATION AUTO CACHE STRING
    "Keep each stage's A, B during an iteration: ON, OFF (recompute them: same bits, less RAM, more instructions), \
or AUTO (the first stages, as many as the RAM budget leaves room for; all of them without a budget; capacity.hpp)")
set_property(CACHE VIRHC_STORE_LINEARIZATION PROPERTY STRINGS AUTO ON OFF)
if(VIRHC_STORE_LINEARIZATION STREQUAL "AUTO")
elseif(VIRHC_STORE_LINEARIZATION)
  target_compile_definitions(virhc_core PUBLIC VIRHC_STORE_LINEARIZATION=1)
else()
  target_compile_definitions(virhc_core PUBLIC VIRHC_STORE_LINEARIZATION=0)
endif()
if(VIRHC_REAL STREQUAL "float")
  target_compile_definitions(virhc_core PUBLIC VIRHC_REAL=float)
  # Unsuffixed constants (0.5 * x) in float: otherwise each promotes its expression to double.
  # Not for the model's facts, which INFO reports exactly as the description gives them.
  target_compile_options(virhc_core PUBLIC -fsingle-precision-constant)
  set_source_files_properties(model_facts.cpp PROPERTIES COMPILE_OPTIONS -fno-single-precision-constant)
endif()
option(VIRHC_ACTUATOR_MODEL
       "Servo lag and measurement latency in the prediction (OFF: CONFIGURE servo_tau, latency_s must be 0)" ON)
if(NOT VIRHC_ACTUATOR_MODEL)
  target_compile_definitions(virhc_core PUBLIC VIRHC_ACTUATOR_MODEL=0)
endif()
option(VIRHC_OUTPUT_COST
       "The output cost 1/2 |y(x, u) - y_ref|_W^2 (OFF: CONFIGURE y_weight, y_weight_terminal must be 0)" ON)
if(NOT VIRHC_OUTPUT_COST)
  target_compile_definitions(virhc_core PUBLIC VIRHC_OUTPUT_COST=0)
endif()
option(VIRHC_RICCATI_UNROLL
       "Riccati steps as straight-line code (OFF: loops, same bits, 13 KB less text, more instructions)" ON)
if(NOT VIRHC_RICCATI_UNROLL)
  set_source_files_properties(riccati.cpp PROPERTIES COMPILE_DEFINITIONS VIRHC_RICCATI_UNROLL=0)
endif()
option(VIRHC_INPUT_BARRIERS
       "RHC keeps the inputs' limits and path constraints by log barriers (OFF: the final clamp alone)" OFF)
if(VIRHC_INPUT_BARRIERS)
  target_compile_definitions(virhc_core PUBLIC VIRHC_INPUT_BARRIERS=1)
endif()
# Source-tree paths for the build, the mirrored include/virhc/ layout once installed.
target_include_directories(virhc_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/..>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/virhc/core>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/virhc>)
target_compile_features(virhc_core PUBLIC cxx_std_17)  # carried to users of the installed package
# Eigen is public (the core's headers use it): virhcConfig.cmake finds it for its users.
target_link_libraries(virhc_core PUBLIC virhc::generated virhc::protocol Eigen3::Eigen)
target_compile_options(virhc_core PRIVATE ${VIRHC_CXX_WARNINGS})
# Same arithmetic on host and board: no exceptions, Eigen's lazy products for every
# size used here (its cache-friendly path links a heap fallback), no vectorization
# differences in the reductions that feed branch decisions.
target_compile_options(virhc_core PUBLIC -fno-exceptions)
target_compile_definitions(virhc_core PUBLIC
  EIGEN_CACHEFRIENDLY_PRODUCT_THRESHOLD=64
  EIGEN_MPL2_ONLY)
# Capacities (steps of the optimizer's window, streamed reference points); unset: the window
# from the RAM budget (capacity.hpp: VIRHC_HORIZON_TARGET steps where they fit) and
# reference.hpp's 1024 points.
if(DEFINED VIRHC_MAX_HORIZON AND NOT VIRHC_MAX_HORIZON STREQUAL "")
  target_compile_definitions(virhc_core PUBLIC VIRHC_MAX_HORIZON=${VIRHC_MAX_HORIZON})
endif()
if(DEFINED VIRHC_HORIZON_TARGET)
  target_compile_definitions(virhc_core PUBLIC VIRHC_HORIZON_TARGET=${VIRHC_HORIZON_TARGET})
endif()
if(DEFINED VIRHC_MAX_REFERENCE_POINTS)
  target_compile_definitions(virhc_core PUBLIC VIRHC_MAX_REFERENCE_POINTS=${VIRHC_MAX_REFERENCE_POINTS})
endif()
