# libbcpo_core: the SDK. The four interfaces, configs, schemas, spaces, contexts and the RNG.
# It knows no physics engine and no plugin.
add_library(bcpo_core SHARED
  src/config_compose.cpp
  src/config_emit.cpp
  src/config_node.cpp
  src/config_override.cpp
  src/config_parse.cpp
  src/config_scalars.cpp
  src/config_schema.cpp
  src/config_section.cpp
  src/config_suggest.cpp
  src/config_validate.cpp
  src/context.cpp
  src/context_config.cpp
  src/env.cpp
  src/error.cpp
  src/float_mode.cpp
  src/io.cpp
  src/nn/distributions.cpp
  src/nn/gemm.cpp
  src/nn/tensor.cpp
  src/nn/layers.cpp
  src/nn/mlp.cpp
  src/nn/optim.cpp
  src/nn/serialize.cpp
  src/nn/losses.cpp
  src/parallel.cpp
  src/plugin.cpp
  src/replay.cpp
  src/rng.cpp
  src/spaces.cpp)
add_library(bcpo::core ALIAS bcpo_core)
set_target_properties(bcpo_core PROPERTIES EXPORT_NAME core OUTPUT_NAME bcpo_core
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
target_include_directories(bcpo_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
find_package(Threads REQUIRED)
target_link_libraries(bcpo_core PUBLIC Eigen3::Eigen PRIVATE yaml-cpp Threads::Threads bcpo_warnings)
target_compile_features(bcpo_core PUBLIC cxx_std_20)
# Eigen's alignment of heap blocks depends on the instruction set: everything that shares Eigen
# objects with the core (plugins included) must be compiled for the same one, so the flag is
# part of the core's public interface and is exported to third-party plugins.
if(BCPO_NATIVE)
  target_compile_options(bcpo_core PUBLIC -march=native)
endif()
# Eigen heap-allocates its GEMM packing buffers above this size on every product, and glibc
# then returns the pages to the kernel and faults them in again: 256^3 float GEMMs ran at
# 37 GFLOP/s instead of 150 (docs/performance.md). 1 MiB keeps them on the stack. Public, so
# that every translation unit sharing Eigen code with the core agrees on it (ODR).
target_compile_definitions(bcpo_core PUBLIC EIGEN_STACK_ALLOCATION_LIMIT=1048576)

install(TARGETS bcpo_core EXPORT bcpoTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY include/bcpo DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
