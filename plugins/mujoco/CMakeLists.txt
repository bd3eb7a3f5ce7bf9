# The MuJoCo env backend: the six tasks of bcpo_envs simulated by MuJoCo (2.2). The project's
# MJCF models (envs/mujoco/*.xml), which bcpo_envs embeds as text, are loaded through MuJoCo's
# virtual file system, so the installed plugin needs no data files.
set(mujoco_sources src/mujoco_env.cpp src/mujoco_world.cpp src/mujoco_model.cpp)

bcpo_add_plugin(mujoco SOURCES ${mujoco_sources} src/plugin.cpp
  LIBRARIES bcpo_envs mujoco::mujoco)
target_include_directories(bcpo_plugin_mujoco PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src")

if(BCPO_BUILD_TESTS)
  # Links the env classes directly (to reach the MuJoCo state) and also loads the built plugin
  # through the registry.
  bcpo_add_test(test_mujoco SOURCES tests/test_mujoco.cpp ${mujoco_sources}
    LIBRARIES bcpo_registry bcpo_envs mujoco::mujoco)
  target_include_directories(test_mujoco PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src")
  add_dependencies(test_mujoco bcpo_plugin_mujoco)
endif()
