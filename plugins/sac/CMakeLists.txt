# Soft Actor-Critic agent.
bcpo_add_plugin(sac SOURCES src/sac.cpp src/plugin.cpp)
if(BCPO_BUILD_TESTS)
  bcpo_add_test(test_sac SOURCES tests/test_sac.cpp src/sac.cpp LIBRARIES bcpo_registry)
  target_include_directories(test_sac PRIVATE src)
  add_dependencies(test_sac bcpo_plugin_sac)
endif()
