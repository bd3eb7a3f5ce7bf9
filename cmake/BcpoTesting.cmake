# bcpo_add_test(NAME SOURCES src... [LIBRARIES lib...] [LABELS label] [PROPERTIES prop value...]
#               [HAS_SLOW])
#
# A Catch2 test executable whose test cases ctest lists one by one. Test cases tagged [slow] get
# the ctest label `slow` (run them with `ctest -L slow`; pass HAS_SLOW when the executable has
# any); the others get `unit`, or the one label LABELS names (e.g. slurm).
add_library(bcpo_catch_main OBJECT "${CMAKE_CURRENT_LIST_DIR}/../tests/catch_main.cpp")
target_link_libraries(bcpo_catch_main PUBLIC Catch2::Catch2)

function(bcpo_add_test name)
  cmake_parse_arguments(PARSE_ARGV 1 arg "HAS_SLOW" "" "SOURCES;LIBRARIES;LABELS;PROPERTIES")
  # ctest names come from the test-case names, and CMake splits lists at ';': such a name
  # would register fragments that run nothing.
  foreach(source IN LISTS arg_SOURCES)
    file(STRINGS "${source}" split_names REGEX "TEST_CASE\\(\"[^\"]*[;]")
    if(split_names)
      message(FATAL_ERROR "${source}: a test-case name contains ';', which ctest would split: "
        "${split_names}")
    endif()
  endforeach()
  add_executable(${name} ${arg_SOURCES} $<TARGET_OBJECTS:bcpo_catch_main>)
  target_link_libraries(${name} PRIVATE Catch2::Catch2 bcpo_core bcpo_warnings ${arg_LIBRARIES})
  target_include_directories(${name} PRIVATE "${PROJECT_SOURCE_DIR}/tests/support")
  target_compile_definitions(${name} PRIVATE
    BCPO_TEST_PLUGIN_DIR="${BCPO_BUILD_PLUGIN_DIR}"
    BCPO_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data"
    BCPO_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  # One label: catch_discover_tests passes its properties through a command line that would
  # split a list of labels into property names.
  set(labels unit)
  if(arg_LABELS)
    set(labels ${arg_LABELS})
  endif()
  # --warn NoTests: a test whose name does not reach Catch intact (a ';' splits it) fails
  # instead of passing with no test run.
  catch_discover_tests(${name} TEST_SPEC "~[slow]" TEST_PREFIX "${name}: "
    EXTRA_ARGS --warn NoTests PROPERTIES LABELS "${labels}" ${arg_PROPERTIES})
  if(arg_HAS_SLOW)
    catch_discover_tests(${name} TEST_SPEC "[slow]" TEST_PREFIX "${name}: "
      EXTRA_ARGS --warn NoTests PROPERTIES LABELS "slow")
  endif()
endfunction()
