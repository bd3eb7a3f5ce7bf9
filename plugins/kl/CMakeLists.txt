# Variational-information-bottleneck context encoder (KL to N(0, I) plus a decoder NLL).
bcpo_add_plugin(kl SOURCES src/kl.cpp src/window_standardizer.cpp src/plugin.cpp)
if(BCPO_BUILD_TESTS)
  bcpo_add_test(test_kl SOURCES tests/test_kl.cpp src/kl.cpp src/window_standardizer.cpp LIBRARIES bcpo_registry HAS_SLOW)
  target_include_directories(test_kl PRIVATE src)
  add_dependencies(test_kl bcpo_plugin_kl)
endif()
