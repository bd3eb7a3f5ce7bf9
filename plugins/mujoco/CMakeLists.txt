# The MuJoCo env backend: the six tasks of bcpo_envs simulated by MuJoCo (2.2). The project's
# MJCF models (envs/mujoco/*.xml), which bcpo_envs embeds as text, are loaded through MuJoCo's
# virtual file system, so the installed plugin needs no data files.
set(mujoco_sources src/mujoco_env.cpp src/mujoco_world.cpp src/mujoco_model.cpp)

# The `mujoco` renderer (bcpo render, Env.render() in Python) draws with OSMesa, software OpenGL
# without a display. It needs OSMesa's header to build (Debian's libosmesa6-dev) and loads the
# library itself when the first renderer is made, so the plugin simulates without it.
find_path(BCPO_OSMESA_INCLUDE_DIR GL/osmesa.h)
if(BCPO_OSMESA_INCLUDE_DIR)
  set(BCPO_WITH_RENDERER ON CACHE INTERNAL "the mujoco renderer is built")
  set(renderer_sources src/mujoco_renderer.cpp)
  set(renderer_libraries ${CMAKE_DL_LIBS})
else()
  set(BCPO_WITH_RENDERER OFF CACHE INTERNAL "the mujoco renderer is built")
  message(STATUS "GL/osmesa.h not found (libosmesa6-dev): the mujoco renderer is not built")
endif()

bcpo_add_plugin(mujoco SOURCES ${mujoco_sources} ${renderer_sources} src/plugin.cpp
  LIBRARIES bcpo_envs mujoco::mujoco ${renderer_libraries})
target_include_directories(bcpo_plugin_mujoco PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src")
if(BCPO_WITH_RENDERER)
  target_compile_definitions(bcpo_plugin_mujoco PRIVATE BCPO_MUJOCO_RENDERER)
  target_include_directories(bcpo_plugin_mujoco PRIVATE "${BCPO_OSMESA_INCLUDE_DIR}")
endif()

if(BCPO_BUILD_TESTS)
  # Links the env classes directly (to reach the MuJoCo state) and also loads the built plugin
  # through the registry.
  bcpo_add_test(test_mujoco SOURCES tests/test_mujoco.cpp ${mujoco_sources}
    LIBRARIES bcpo_registry bcpo_envs mujoco::mujoco)
  target_include_directories(test_mujoco PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src")
  add_dependencies(test_mujoco bcpo_plugin_mujoco)
  if(BCPO_WITH_RENDERER)
    bcpo_add_test(test_mujoco_renderer SOURCES tests/test_mujoco_renderer.cpp ${mujoco_sources}
      ${renderer_sources} LIBRARIES bcpo_registry bcpo_envs mujoco::mujoco ${renderer_libraries})
    target_include_directories(test_mujoco_renderer PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src"
      "${BCPO_OSMESA_INCLUDE_DIR}")
    add_dependencies(test_mujoco_renderer bcpo_plugin_mujoco bcpo_plugin_bullet bcpo_plugin_box2d)
  endif()
endif()
