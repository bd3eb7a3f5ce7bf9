# Contrastive-information-bottleneck context encoder (InfoNCE plus KL to N(0, I)).
bcpo_add_plugin(infonce SOURCES src/infonce.cpp src/plugin.cpp)
if(BCPO_BUILD_TESTS)
  bcpo_add_test(test_infonce SOURCES tests/test_infonce.cpp src/infonce.cpp LIBRARIES bcpo_registry HAS_SLOW)
  target_include_directories(test_infonce PRIVATE src)
  add_dependencies(test_infonce bcpo_plugin_infonce)
endif()
