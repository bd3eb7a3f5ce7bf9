# A plugin written outside the bcpo tree, against the installed SDK only:
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=<bcpo prefix> && cmake --build build
#   BCPO_PLUGIN_PATH=$PWD/build/plugins bcpo plugins
cmake_minimum_required(VERSION 3.25)
project(bcpo_stratified_sampler LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(bcpo 0.1 REQUIRED)

bcpo_add_plugin(stratified SOURCES src/stratified.cpp OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/plugins")
target_compile_options(bcpo_plugin_stratified PRIVATE -Wall -Wextra)

find_package(Catch2 2.13)
if(Catch2_FOUND)
  enable_testing()
  add_executable(test_stratified tests/test_stratified.cpp)
  target_link_libraries(test_stratified PRIVATE bcpo::core bcpo::registry Catch2::Catch2)
  target_compile_definitions(test_stratified PRIVATE
    PLUGIN_DIR="${PROJECT_BINARY_DIR}/plugins")
  add_dependencies(test_stratified bcpo_plugin_stratified)
  include(Catch)
  catch_discover_tests(test_stratified)
endif()
