# The Box2D env backend: the planar tasks of bcpo_envs (cartpole, hopper, walker2d, halfcheetah)
# in Box2D 2.4's x-y plane, built from the engine-neutral models that bcpo_envs reads from the
# project's MJCF files.
set(box2d_sources src/box2d_env.cpp src/box2d_world.cpp)

bcpo_add_plugin(box2d SOURCES ${box2d_sources} src/plugin.cpp LIBRARIES bcpo_envs box2d::box2d)
target_include_directories(bcpo_plugin_box2d PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src")

if(BCPO_BUILD_TESTS)
  # Links the env classes directly (to reach the Box2D state), compares with MuJoCo's compiled
  # models where MuJoCo is built, and loads the built plugin through the registry.
  set(box2d_test_libraries bcpo_registry bcpo_envs box2d::box2d)
  if(BCPO_WITH_MUJOCO)
    list(APPEND box2d_test_libraries mujoco::mujoco)
  endif()
  bcpo_add_test(test_box2d SOURCES tests/test_box2d.cpp ${box2d_sources}
    LIBRARIES ${box2d_test_libraries})
  target_include_directories(test_box2d PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src")
  if(BCPO_WITH_MUJOCO)
    target_compile_definitions(test_box2d PRIVATE BCPO_TEST_WITH_MUJOCO=1)
  endif()
  add_dependencies(test_box2d bcpo_plugin_box2d)
endif()
