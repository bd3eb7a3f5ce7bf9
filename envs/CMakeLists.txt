# libbcpo_envs: what the six benchmark tasks are, independent of any physics engine (names,
# spaces, observation layouts, rewards, health rules, reset noise, context features, config
# keys), and the project's MJCF models in mujoco/. Every physics backend links it, so the tasks
# have the same names, layouts and context features whichever engine simulates them.
add_library(bcpo_envs STATIC src/task_spec.cpp src/task_config.cpp)
target_include_directories(bcpo_envs PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/include")
target_link_libraries(bcpo_envs PUBLIC bcpo_core PRIVATE bcpo_warnings)
# Linked into plugin modules (shared objects).
set_target_properties(bcpo_envs PROPERTIES POSITION_INDEPENDENT_CODE ON)

# The MJCF models, for backends that embed them (plugins/mujoco).
set(BCPO_MJCF_DIR "${CMAKE_CURRENT_SOURCE_DIR}/mujoco" CACHE INTERNAL "the project's MJCF models")
