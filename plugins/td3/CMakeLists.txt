# Twin Delayed DDPG agent.
bcpo_add_plugin(td3 SOURCES src/td3.cpp src/plugin.cpp)
if(BCPO_BUILD_TESTS)
  bcpo_add_test(test_td3 SOURCES tests/test_td3.cpp src/td3.cpp LIBRARIES bcpo_registry)
  target_include_directories(test_td3 PRIVATE src)
  add_dependencies(test_td3 bcpo_plugin_td3)
endif()
