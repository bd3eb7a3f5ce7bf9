# Return-ordered curriculum context sampler over a growing grid of context bins.
bcpo_add_plugin(curriculum SOURCES src/curriculum_sampler.cpp src/plugin.cpp)
target_include_directories(bcpo_plugin_curriculum PRIVATE src)
if(BCPO_BUILD_TESTS)
  bcpo_add_test(test_curriculum SOURCES tests/test_curriculum.cpp src/curriculum_sampler.cpp
                LIBRARIES bcpo_registry)
  target_include_directories(test_curriculum PRIVATE src)
  add_dependencies(test_curriculum bcpo_plugin_curriculum)
endif()
