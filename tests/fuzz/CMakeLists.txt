# libFuzzer targets over the parsers that read what a user or a file hands the program
# (scripts/fuzz.sh builds and runs them; corpus/<target>/ holds each one's committed seeds).
set(fuzz_targets config override archive mjcf)
foreach(target IN LISTS fuzz_targets)
  add_executable(fuzz_${target} fuzz_${target}.cpp)
  target_link_libraries(fuzz_${target} PRIVATE bcpo_core bcpo_warnings)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
endforeach()
target_link_libraries(fuzz_mjcf PRIVATE bcpo_envs)
list(TRANSFORM fuzz_targets PREPEND fuzz_)
add_custom_target(bcpo_fuzz_targets DEPENDS ${fuzz_targets})
