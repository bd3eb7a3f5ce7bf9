# The Bullet env backend: the six tasks of bcpo_envs as Bullet 3 btMultiBody worlds, built from
# the engine-neutral models that bcpo_envs reads from the project's MJCF files. It uses Debian's
# double-precision build of Bullet (the -float64 libraries, BT_USE_DOUBLE_PRECISION), so its
# state has MuJoCo's precision.
set(bullet_prefix "${BULLET_ROOT_DIR}")
if(NOT bullet_prefix)
  set(bullet_prefix "/usr")
endif()
set(bullet_libraries "")
foreach(lib BulletDynamics BulletCollision LinearMath)
  find_library(BCPO_BULLET_${lib} NAMES ${lib}-float64 HINTS "${bullet_prefix}/${CMAKE_INSTALL_LIBDIR}"
    REQUIRED)
  list(APPEND bullet_libraries "${BCPO_BULLET_${lib}}")
endforeach()
find_path(BCPO_BULLET_INCLUDE_DIR btBulletDynamicsCommon.h
  HINTS "${bullet_prefix}/include/bullet" PATH_SUFFIXES bullet REQUIRED)
add_library(bcpo_bullet_float64 INTERFACE)
target_include_directories(bcpo_bullet_float64 SYSTEM INTERFACE "${BCPO_BULLET_INCLUDE_DIR}")
target_compile_definitions(bcpo_bullet_float64 INTERFACE BT_USE_DOUBLE_PRECISION)
target_link_libraries(bcpo_bullet_float64 INTERFACE ${bullet_libraries})

set(bullet_sources src/bullet_env.cpp src/bullet_world.cpp)

bcpo_add_plugin(bullet SOURCES ${bullet_sources} src/plugin.cpp
  LIBRARIES bcpo_envs bcpo_bullet_float64)
target_include_directories(bcpo_plugin_bullet PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src")

if(BCPO_BUILD_TESTS)
  # Links the env classes directly (to reach the Bullet state), compares with MuJoCo's compiled
  # models where MuJoCo is built, and loads the built plugin through the registry.
  set(bullet_test_libraries bcpo_registry bcpo_envs bcpo_bullet_float64)
  if(BCPO_WITH_MUJOCO)
    list(APPEND bullet_test_libraries mujoco::mujoco)
  endif()
  bcpo_add_test(test_bullet SOURCES tests/test_bullet.cpp ${bullet_sources}
    LIBRARIES ${bullet_test_libraries} HAS_SLOW)
  target_include_directories(test_bullet PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/src")
  if(BCPO_WITH_MUJOCO)
    target_compile_definitions(test_bullet PRIVATE BCPO_TEST_WITH_MUJOCO=1)
  endif()
  add_dependencies(test_bullet bcpo_plugin_bullet)
endif()
