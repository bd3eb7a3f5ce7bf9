# Domain-randomization baseline encoder: no latent at all.
bcpo_add_plugin(dr SOURCES src/dr_encoder.cpp src/plugin.cpp)
target_include_directories(bcpo_plugin_dr PRIVATE src)
if(BCPO_BUILD_TESTS)
  bcpo_add_test(test_dr SOURCES tests/test_dr.cpp src/dr_encoder.cpp LIBRARIES bcpo_registry)
  target_include_directories(test_dr PRIVATE src)
  add_dependencies(test_dr bcpo_plugin_dr)
endif()
