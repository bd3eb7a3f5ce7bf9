# Oracle baseline encoder: z is the true context, normalized over its train range.
bcpo_add_plugin(oracle SOURCES src/oracle_encoder.cpp src/plugin.cpp)
target_include_directories(bcpo_plugin_oracle PRIVATE src)
if(BCPO_BUILD_TESTS)
  bcpo_add_test(test_oracle SOURCES tests/test_oracle.cpp src/oracle_encoder.cpp
                LIBRARIES bcpo_registry)
  target_include_directories(test_oracle PRIVATE src)
  add_dependencies(test_oracle bcpo_plugin_oracle)
endif()
