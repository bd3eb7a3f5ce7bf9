cmake_minimum_required(VERSION 3.25)
project(bcpo VERSION 0.1.0 DESCRIPTION "Bottlenecked Contextual Policy Optimization" LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(BCPO_NATIVE "Compile for this machine's CPU (-march=native)" ON)
option(BCPO_WITH_MUJOCO "Build the MuJoCo physics backend" ON)
option(BCPO_WITH_BULLET "Build the Bullet physics backend" ON)
option(BCPO_WITH_BOX2D "Build the Box2D physics backend" ON)
option(BCPO_WITH_TENSORBOARD "Write TensorBoard event files (needs libprotobuf-dev, protobuf-compiler)" ON)
option(BCPO_BUILD_TESTS "Build the Catch2 tests" ON)
option(BCPO_FUZZ "Build the libFuzzer targets of tests/fuzz/ (clang; scripts/fuzz.sh)" OFF)
option(BCPO_SANITIZE "Build everything with AddressSanitizer and UBSan (scripts/sanitize.sh)" OFF)

include(GNUInstallDirs)
set(BCPO_INSTALL_PLUGIN_DIR "${CMAKE_INSTALL_LIBDIR}/bcpo/plugins")
set(BCPO_INSTALL_CMAKE_DIR "${CMAKE_INSTALL_LIBDIR}/cmake/bcpo")
# Plugins of the build tree land in one folder, which the uninstalled bcpo searches last.
set(BCPO_BUILD_PLUGIN_DIR "${PROJECT_BINARY_DIR}/plugins")

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp 0.7 REQUIRED)
find_package(Boost 1.74 REQUIRED COMPONENTS filesystem)
find_package(CLI11 2 REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(ZLIB REQUIRED)  # PNG frames of bcpo render
find_package(PkgConfig QUIET)  # libavcodec for .mp4 (algorithms/CMakeLists.txt)
if(BCPO_WITH_MUJOCO)
  find_package(mujoco 2.2 REQUIRED)
  # Debian's MuJoCo 2.2.2 package exports mujoco::mujoco with /usr/include/libqhull_r/ among its
  # include directories, a folder only libqhull-dev provides and that MuJoCo's public headers do
  # not need; CMake refuses to generate with a missing imported include folder. Keep only the
  # folders that exist.
  get_target_property(mujoco_includes mujoco::mujoco INTERFACE_INCLUDE_DIRECTORIES)
  set(mujoco_existing_includes "")
  foreach(dir IN LISTS mujoco_includes)
    if(EXISTS "${dir}")
      list(APPEND mujoco_existing_includes "${dir}")
    else()
      message(STATUS "mujoco::mujoco lists the missing include folder ${dir}: ignored")
    endif()
  endforeach()
  set_property(TARGET mujoco::mujoco PROPERTY INTERFACE_INCLUDE_DIRECTORIES
    "${mujoco_existing_includes}")
endif()
if(BCPO_WITH_BULLET)
  find_package(Bullet 3.24 REQUIRED)
endif()
if(BCPO_WITH_BOX2D)
  find_package(box2d 2.4 REQUIRED)
endif()
# TensorBoard event files need libprotobuf and protoc; without them the build goes on and
# train.tensorboard: true is a config error saying so.
if(BCPO_WITH_TENSORBOARD)
  find_package(Protobuf)
  if(NOT Protobuf_FOUND OR NOT Protobuf_PROTOC_EXECUTABLE)
    message(WARNING "libprotobuf-dev or protobuf-compiler not found: building without "
      "TensorBoard event files (scripts/install-deps.sh installs both)")
    set(BCPO_WITH_TENSORBOARD OFF)
  endif()
endif()

# Warnings for the project's own targets.
add_library(bcpo_warnings INTERFACE)
target_compile_options(bcpo_warnings INTERFACE -Wall -Wextra)
# GCC 12 warns inside its own AVX-512 intrinsics as Eigen uses them (GCC bug 105593, fixed in
# 13): a false positive in a system header that no code of ours can silence otherwise.
if(BCPO_NATIVE AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  target_compile_options(bcpo_warnings INTERFACE -Wno-maybe-uninitialized)
  # The sanitizer build inlines differently and the same bug shows as -Wuninitialized (Eigen's
  # pmin/pexp and unpack intrinsics, /usr/lib/gcc/.../avx512fintrin.h).
  if(BCPO_SANITIZE)
    target_compile_options(bcpo_warnings INTERFACE -Wno-uninitialized)
  endif()
endif()

# Sanitizers apply to every target, so that the libraries a fuzz target or a test calls are
# checked too. UBSan findings abort (no recovery): a report is a failure, not a log line.
if(BCPO_FUZZ OR BCPO_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
endif()
if(BCPO_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "BCPO_FUZZ=ON needs clang (libFuzzer): configure with CXX=clang++")
  endif()
  # Coverage feedback for libFuzzer in the libraries; the targets link the fuzzer's main.
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

# Installed executables and libraries find libbcpo_core next to them.
set(CMAKE_INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")

include(cmake/BcpoPlugin.cmake)

if(BCPO_BUILD_TESTS)
  enable_testing()
  find_package(Catch2 2.13 REQUIRED)
  include(Catch)
  include(cmake/BcpoTesting.cmake)
endif()

add_subdirectory(core)
add_subdirectory(registry)
add_subdirectory(envs)
add_subdirectory(plugins)
add_subdirectory(bench)
add_subdirectory(algorithms)
if(BCPO_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(BCPO_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

# The SDK: headers, libraries, and a package config with namespaced targets and bcpo_add_plugin.
include(CMakePackageConfigHelpers)
install(EXPORT bcpoTargets NAMESPACE bcpo:: DESTINATION "${BCPO_INSTALL_CMAKE_DIR}")
# The third-party plugin example travels with the SDK: copy it out of share/bcpo/examples and
# build it against the prefix (tests/install_sdk_test.sh builds the installed copy).
install(DIRECTORY examples/third_party_plugin DESTINATION "${CMAKE_INSTALL_DATADIR}/bcpo/examples")
# The plugin author's guide and the config reference travel with the SDK too.
install(FILES docs/plugins.md docs/configs.md DESTINATION "${CMAKE_INSTALL_DATADIR}/bcpo/doc")
configure_package_config_file(cmake/bcpoConfig.cmake.in "${PROJECT_BINARY_DIR}/bcpoConfig.cmake"
  INSTALL_DESTINATION "${BCPO_INSTALL_CMAKE_DIR}")
write_basic_package_version_file("${PROJECT_BINARY_DIR}/bcpoConfigVersion.cmake"
  COMPATIBILITY SameMinorVersion)
install(FILES "${PROJECT_BINARY_DIR}/bcpoConfig.cmake" "${PROJECT_BINARY_DIR}/bcpoConfigVersion.cmake"
  cmake/BcpoPlugin.cmake DESTINATION "${BCPO_INSTALL_CMAKE_DIR}")
