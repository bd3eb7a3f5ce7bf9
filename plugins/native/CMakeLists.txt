# The native env backend: analytic tasks (Gymnasium's Pendulum and CartPole), no physics engine.
set(native_task_sources src/native_env.cpp src/pendulum.cpp src/cartpole.cpp)

bcpo_add_plugin(native SOURCES ${native_task_sources} src/plugin.cpp)

if(BCPO_BUILD_TESTS)
  # The test links the task classes directly (to reach their state) and also loads the built
  # plugin through the registry, so it needs the library built first.
  bcpo_add_test(test_native SOURCES tests/test_native.cpp ${native_task_sources}
    LIBRARIES bcpo_registry)
  target_include_directories(test_native PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src")
  add_dependencies(test_native bcpo_plugin_native)
endif()
