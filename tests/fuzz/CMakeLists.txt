# libFuzzer targets over the parsers that read what a user or a file hands the program
# (scripts/fuzz.sh builds and runs them; corpus/<target>/ holds each one's committed seeds).
set(fuzz_targets config override archive mjcf plugin)
foreach(target IN LISTS fuzz_targets)
  add_executable(fuzz_${target} fuzz_${target}.cpp)
  target_link_libraries(fuzz_${target} PRIVATE bcpo_core bcpo_warnings)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
endforeach()
target_link_libraries(fuzz_mjcf PRIVATE bcpo_envs)
target_link_libraries(fuzz_plugin PRIVATE bcpo_registry)
# fuzz_plugin's seed: a small stripped library with the entry symbol.
add_library(fuzz_plugin_seed SHARED plugin_seed.cpp)
target_link_options(fuzz_plugin_seed PRIVATE -s)
add_dependencies(fuzz_plugin fuzz_plugin_seed)
list(TRANSFORM fuzz_targets PREPEND fuzz_)
add_custom_target(bcpo_fuzz_targets DEPENDS ${fuzz_targets})
