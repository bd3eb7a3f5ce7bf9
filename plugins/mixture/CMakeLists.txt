# The mixture env backend: engine randomization over other backends, through the registry only.
bcpo_add_plugin(mixture SOURCES src/mixture_env.cpp src/plugin.cpp)
target_include_directories(bcpo_plugin_mixture PRIVATE src)
if(BCPO_BUILD_TESTS)
  # Two test-only point envs (probe_a, probe_b) in a folder of their own, never installed.
  set(probe_dir "${PROJECT_BINARY_DIR}/test_plugins/mixture_probe")
  bcpo_add_plugin(mixture_probe SOURCES tests/probe_env.cpp NO_INSTALL
    OUTPUT_DIRECTORY "${probe_dir}")
  bcpo_add_test(test_mixture SOURCES tests/test_mixture.cpp
    LIBRARIES bcpo_registry bcpo_algorithms)
  target_compile_definitions(test_mixture PRIVATE BCPO_PROBE_PLUGIN_DIR="${probe_dir}"
    BCPO_EXE="$<TARGET_FILE:bcpo>")
  add_dependencies(test_mixture bcpo bcpo_plugin_mixture bcpo_plugin_mixture_probe
    bcpo_plugin_uniform bcpo_plugin_oracle bcpo_plugin_sac bcpo_plugin_native)
  foreach(engine mujoco bullet box2d)
    if(TARGET bcpo_plugin_${engine})
      add_dependencies(test_mixture bcpo_plugin_${engine})
    endif()
  endforeach()
endif()
