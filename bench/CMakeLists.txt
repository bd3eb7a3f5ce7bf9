# Benchmarks: a library behind `bcpo bench ...`, and stand-alone measurements.
add_library(bcpo_bench STATIC bench.cpp agent_bench.cpp cores_bench.cpp)
target_include_directories(bcpo_bench PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(bcpo_bench PUBLIC bcpo_core bcpo_registry PRIVATE bcpo_warnings)

# Deliberately without bcpo_core's Eigen settings: it measures Eigen's default behaviour.
add_executable(bcpo_gemm_pitfall gemm_pitfall.cpp)
target_link_libraries(bcpo_gemm_pitfall PRIVATE Eigen3::Eigen bcpo_warnings)
if(BCPO_NATIVE)
  target_compile_options(bcpo_gemm_pitfall PRIVATE -march=native)
endif()
set_target_properties(bcpo_gemm_pitfall PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/bin")

# An encoder config's z on windows it never trained on (bench/encoder_readout.cpp's header).
add_executable(bcpo_encoder_readout encoder_readout.cpp)
target_link_libraries(bcpo_encoder_readout PRIVATE bcpo_algorithms bcpo_core bcpo_registry bcpo_warnings)
set_target_properties(bcpo_encoder_readout PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/bin")
