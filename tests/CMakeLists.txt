# Tests of core, registry and algorithms. Plugin tests live beside each plugin.

# Deliberately broken plugins, one folder per case, so each test loads exactly one problem.
set(BCPO_BROKEN_PLUGIN_DIR "${PROJECT_BINARY_DIR}/test_plugins")
function(bcpo_broken_plugin name case_dir source)
  bcpo_add_plugin(${name} SOURCES broken_plugins/${source} NO_INSTALL
    OUTPUT_DIRECTORY "${BCPO_BROKEN_PLUGIN_DIR}/${case_dir}")
  target_include_directories(bcpo_plugin_${name} PRIVATE broken_plugins)
  list(APPEND BCPO_BROKEN_PLUGIN_TARGETS bcpo_plugin_${name})
  set(BCPO_BROKEN_PLUGIN_TARGETS ${BCPO_BROKEN_PLUGIN_TARGETS} PARENT_SCOPE)
endfunction()
bcpo_broken_plugin(wrong_version wrong_version wrong_version.cpp)
bcpo_broken_plugin(wrong_layout wrong_layout wrong_layout.cpp)
bcpo_broken_plugin(no_entry no_entry no_entry.cpp)
bcpo_broken_plugin(twin_a duplicate duplicate_a.cpp)
bcpo_broken_plugin(twin_b duplicate duplicate_b.cpp)
bcpo_broken_plugin(duplicate_in_one duplicate_in_one duplicate_in_one.cpp)
bcpo_broken_plugin(explodes throwing_factory throwing_factory.cpp)
bcpo_broken_plugin(bad_manifest throwing_manifest throwing_manifest.cpp)
bcpo_broken_plugin(shadow_uniform shadow shadow_uniform.cpp)
bcpo_broken_plugin(bad_default bad_default bad_schema.cpp)
bcpo_broken_plugin(reserved_key reserved_key bad_schema.cpp)
target_compile_definitions(bcpo_plugin_reserved_key PRIVATE BCPO_BAD_SCHEMA_RESERVED)
bcpo_broken_plugin(stray stray stray_sampler.cpp)
# Not broken: an encoder that omits the optional I(C;Z) estimate (the trainer warns).
bcpo_broken_plugin(silent_encoder silent_encoder silent_encoder.cpp)

bcpo_add_test(test_core SOURCES test_config.cpp test_rng.cpp test_context.cpp test_replay.cpp
  test_parallel.cpp test_io.cpp test_sdk_testing.cpp)
target_link_libraries(test_core PRIVATE yaml-cpp)

bcpo_add_test(test_nn_math SOURCES nn/test_distributions.cpp nn/test_losses.cpp)
target_include_directories(test_nn_math PRIVATE nn)
bcpo_add_test(test_nn SOURCES nn/test_layers.cpp nn/test_gemm.cpp nn/test_optim.cpp nn/test_serialize.cpp
  nn/test_mlp_fit.cpp)
# The core's internal kernel header too (gemm_internal.hpp: the layers' masked product).
target_include_directories(test_nn PRIVATE nn ${PROJECT_SOURCE_DIR}/core/src/nn)
# Its own executable: it interposes malloc to count allocations, which cannot coexist with
# AddressSanitizer's allocator (the sanitizer build leaves it out; the plain build runs it).
if(NOT BCPO_SANITIZE)
  bcpo_add_test(test_nn_allocation SOURCES nn/test_no_allocation.cpp)
endif()

bcpo_add_test(test_registry SOURCES test_registry.cpp LIBRARIES bcpo_registry ${CMAKE_DL_LIBS})
target_compile_definitions(test_registry PRIVATE
  BCPO_BROKEN_PLUGIN_DIR="${BCPO_BROKEN_PLUGIN_DIR}")
add_dependencies(test_registry ${BCPO_BROKEN_PLUGIN_TARGETS} bcpo_plugin_uniform)

bcpo_add_test(test_cli SOURCES test_cli.cpp LIBRARIES bcpo_algorithms)
target_compile_definitions(test_cli PRIVATE BCPO_EXE="$<TARGET_FILE:bcpo>")
add_dependencies(test_cli bcpo bcpo_plugin_uniform bcpo_plugin_native bcpo_plugin_kl bcpo_plugin_sac
  bcpo_plugin_td3)
if(BCPO_WITH_MUJOCO)
  add_dependencies(test_cli bcpo_plugin_mujoco)  # the embedded default runs on it
endif()

bcpo_add_test(test_trainer_parts SOURCES test_trainer_parts.cpp LIBRARIES bcpo_algorithms)

bcpo_add_test(test_train SOURCES test_train.cpp)
target_compile_definitions(test_train PRIVATE BCPO_EXE="$<TARGET_FILE:bcpo>")
add_dependencies(test_train bcpo bcpo_plugin_sac bcpo_plugin_native bcpo_plugin_uniform
  bcpo_plugin_kl bcpo_plugin_infonce bcpo_plugin_dr bcpo_plugin_oracle bcpo_plugin_silent_encoder)
target_compile_definitions(test_train PRIVATE BCPO_BROKEN_PLUGIN_DIR="${BCPO_BROKEN_PLUGIN_DIR}")
if(BCPO_WITH_MUJOCO)
  add_dependencies(test_train bcpo_plugin_mujoco)
  target_compile_definitions(test_train PRIVATE BCPO_HAS_MUJOCO=1)
endif()

bcpo_add_test(test_learning SOURCES test_learning.cpp HAS_SLOW)
target_compile_definitions(test_learning PRIVATE BCPO_EXE="$<TARGET_FILE:bcpo>")
add_dependencies(test_learning bcpo bcpo_plugin_sac bcpo_plugin_td3 bcpo_plugin_native)
if(BCPO_WITH_MUJOCO)
  add_dependencies(test_learning bcpo_plugin_mujoco)
endif()
if(BCPO_WITH_BULLET)
  add_dependencies(test_learning bcpo_plugin_bullet)
endif()
if(BCPO_WITH_BOX2D)
  add_dependencies(test_learning bcpo_plugin_box2d)
endif()

# The SDK as a third party sees it: install into a temporary prefix, build the out-of-tree
# example plugin against it with find_package(bcpo), and load it by name.
add_test(NAME "install: third-party plugin builds against the installed SDK and loads by name"
  COMMAND bash "${PROJECT_SOURCE_DIR}/tests/install_sdk_test.sh" "${PROJECT_BINARY_DIR}"
    "${PROJECT_SOURCE_DIR}")
set_tests_properties("install: third-party plugin builds against the installed SDK and loads by name"
  PROPERTIES LABELS "unit;integration" TIMEOUT 600)

bcpo_add_test(test_eval SOURCES test_eval.cpp LIBRARIES bcpo_algorithms)
target_compile_definitions(test_eval PRIVATE BCPO_EXE="$<TARGET_FILE:bcpo>")
add_dependencies(test_eval bcpo bcpo_plugin_sac bcpo_plugin_native bcpo_plugin_uniform
  bcpo_plugin_oracle bcpo_plugin_kl bcpo_plugin_dr bcpo_plugin_mixture)
if(TARGET bcpo_plugin_mujoco)  # bcpo eval --backend mujoco of a native run
  add_dependencies(test_eval bcpo_plugin_mujoco)
endif()

# Videos: the writers decoded back, bcpo render and bcpo env --render (skipped without the
# mujoco renderer).
bcpo_add_test(test_render SOURCES test_render.cpp LIBRARIES bcpo_algorithms ZLIB::ZLIB)
target_compile_definitions(test_render PRIVATE BCPO_EXE="$<TARGET_FILE:bcpo>")
add_dependencies(test_render bcpo bcpo_plugin_sac bcpo_plugin_native bcpo_plugin_uniform
  bcpo_plugin_kl)
foreach(plugin mujoco bullet)
  if(TARGET bcpo_plugin_${plugin})
    add_dependencies(test_render bcpo_plugin_${plugin})
  endif()
endforeach()
# The .mp4 read back by libavformat, where the build has it.
if(PkgConfig_FOUND)
  pkg_check_modules(BCPO_TEST_LIBAV QUIET IMPORTED_TARGET libavformat libavcodec libavutil)
endif()
if(BCPO_TEST_LIBAV_FOUND)
  target_link_libraries(test_render PRIVATE PkgConfig::BCPO_TEST_LIBAV)
  target_compile_definitions(test_render PRIVATE BCPO_TEST_LIBAV)
endif()

# `bcpo plot` on fabricated run folders (needs python3-matplotlib, which install-deps.sh installs).
add_test(NAME "plot: bcpo plot writes every figure from fabricated runs and rejects a non-run folder"
  COMMAND bash "${PROJECT_SOURCE_DIR}/tests/test_plot.sh" "$<TARGET_FILE:bcpo>")
set_tests_properties("plot: bcpo plot writes every figure from fabricated runs and rejects a non-run folder"
  PROPERTIES LABELS "unit;integration" TIMEOUT 120)

# scripts/archive-runs.sh on a real grid of two tiny runs (a study's results kept without weights).
add_test(NAME "archive: archive-runs keeps a grid's results without weights, and the copy is done"
  COMMAND bash "${PROJECT_SOURCE_DIR}/tests/test_archive.sh" "$<TARGET_FILE:bcpo>"
    "${PROJECT_SOURCE_DIR}")
set_tests_properties("archive: archive-runs keeps a grid's results without weights, and the copy is done"
  PROPERTIES LABELS "unit;integration" TIMEOUT 120)

# The docs cannot go stale silently: every relative link and image of README.md, CHANGELOG.md and
# docs/ resolves (anchors to a heading), every configs/ path and backticked repository path they
# name exists, and the README stays under 120 lines with no paragraph over 80 words. Debian's
# python3, standard library only; it reads the source tree, so it needs nothing built.
add_test(NAME "docs: every link, image and repository path of the README and docs/ exists"
  COMMAND /usr/bin/python3 "${PROJECT_SOURCE_DIR}/tests/docs/check_docs.py" "${PROJECT_SOURCE_DIR}")
set_tests_properties("docs: every link, image and repository path of the README and docs/ exists"
  PROPERTIES LABELS "unit;docs" TIMEOUT 60)

# The bcpo commands the pages show: their subcommands and options exist (`bcpo SUB --help`).
add_test(NAME "docs: every bcpo command of the README and docs/ names a subcommand and options that exist"
  COMMAND /usr/bin/python3 "${PROJECT_SOURCE_DIR}/tests/docs/check_commands.py" "${PROJECT_SOURCE_DIR}"
    "$<TARGET_FILE:bcpo>")
set_tests_properties("docs: every bcpo command of the README and docs/ names a subcommand and options that exist"
  PROPERTIES LABELS "unit;docs" TIMEOUT 120)

# The tutorial's walk-through (its runs/tutorial/ blocks) runs as written, with a tiny budget.
add_test(NAME "docs: the tutorial's walk-through commands run and exit 0"
  COMMAND /usr/bin/python3 "${PROJECT_SOURCE_DIR}/tests/docs/run_tutorial.py"
    "${PROJECT_SOURCE_DIR}" "$<TARGET_FILE:bcpo>")
set_tests_properties("docs: the tutorial's walk-through commands run and exit 0"
  PROPERTIES LABELS "unit;docs" TIMEOUT 300)

# The README's results table: each row's bcpo report command run on docs/data gives its numbers.
add_test(NAME "docs: the README's results table equals what its bcpo report commands give"
  COMMAND /usr/bin/python3 "${PROJECT_SOURCE_DIR}/tests/docs/check_readme_numbers.py"
    "${PROJECT_SOURCE_DIR}" "$<TARGET_FILE:bcpo>")
set_tests_properties("docs: the README's results table equals what its bcpo report commands give"
  PROPERTIES LABELS "unit;docs" TIMEOUT 120)

bcpo_add_test(test_resume SOURCES test_resume.cpp LIBRARIES bcpo_algorithms)
target_compile_definitions(test_resume PRIVATE BCPO_EXE="$<TARGET_FILE:bcpo>")
add_dependencies(test_resume bcpo bcpo_plugin_sac bcpo_plugin_native bcpo_plugin_uniform
  bcpo_plugin_kl)

# Ablation grids: expansion, validation, the local launcher (kills and resumes real runs).
bcpo_add_test(test_grid SOURCES test_grid.cpp LIBRARIES bcpo_algorithms)
target_compile_definitions(test_grid PRIVATE BCPO_EXE="$<TARGET_FILE:bcpo>")
add_dependencies(test_grid bcpo bcpo_plugin_sac bcpo_plugin_native bcpo_plugin_uniform
  bcpo_plugin_kl bcpo_plugin_infonce bcpo_plugin_dr bcpo_plugin_oracle)
if(TARGET bcpo_plugin_mujoco)  # the shipped grids run on it
  add_dependencies(test_grid bcpo_plugin_mujoco)
endif()
bcpo_add_test(test_report SOURCES test_report.cpp LIBRARIES bcpo_algorithms)

# The slurm launcher on a real single-node Slurm (label `slurm`; CI runs it). The test starts and
# stops the cluster itself; the cleanup fixture stops it again should the test binary crash.
set(BCPO_SLURM_TEST_DIR "${PROJECT_BINARY_DIR}/slurm-test")
bcpo_add_test(test_slurm SOURCES test_slurm.cpp LIBRARIES bcpo_algorithms LABELS slurm
  PROPERTIES RUN_SERIAL TRUE TIMEOUT 900 FIXTURES_REQUIRED slurm_cluster
  SKIP_REGULAR_EXPRESSION "SKIPPED: ")
target_compile_definitions(test_slurm PRIVATE BCPO_EXE="$<TARGET_FILE:bcpo>"
  BCPO_SLURM_TEST_DIR="${BCPO_SLURM_TEST_DIR}")
add_dependencies(test_slurm bcpo bcpo_plugin_sac bcpo_plugin_native bcpo_plugin_uniform)
add_test(NAME slurm_cluster_stop
  COMMAND bash "${PROJECT_SOURCE_DIR}/scripts/slurm-local.sh" stop "${BCPO_SLURM_TEST_DIR}")
set_tests_properties(slurm_cluster_stop PROPERTIES FIXTURES_CLEANUP slurm_cluster LABELS slurm)

# TensorBoard event files: framing, writer, the trainer's log and `bcpo tb`.
bcpo_add_test(test_tensorboard SOURCES test_tensorboard.cpp LIBRARIES bcpo_algorithms)
target_compile_definitions(test_tensorboard PRIVATE BCPO_EXE="$<TARGET_FILE:bcpo>")
add_dependencies(test_tensorboard bcpo bcpo_plugin_sac bcpo_plugin_native bcpo_plugin_uniform
  bcpo_plugin_kl)
if(BCPO_WITH_TENSORBOARD)
  # A second reader of the event files, with the standard library alone (its own CRC-32C and
  # protobuf wire decoding), over a run stopped and resumed.
  add_test(NAME "tensorboard: a stopped and resumed run's log reads whole with a standard-library reader"
    COMMAND bash "${PROJECT_SOURCE_DIR}/tests/tensorboard/run_and_check.sh" "$<TARGET_FILE:bcpo>"
      "${PROJECT_SOURCE_DIR}")
  set_tests_properties("tensorboard: a stopped and resumed run's log reads whole with a standard-library reader"
    PROPERTIES LABELS "unit;integration" TIMEOUT 120)
endif()

# The Python package, with Debian's pytest (ctest label `python`).
if(BCPO_PYTHON_BUILT)
  add_test(NAME "python: pytest tests/python"
    COMMAND "${BCPO_PYTHON_EXECUTABLE}" -m pytest -q -p no:cacheprovider
      "${PROJECT_SOURCE_DIR}/tests/python")
  set_tests_properties("python: pytest tests/python" PROPERTIES LABELS "python" TIMEOUT 300
    ENVIRONMENT
    "PYTHONPATH=${PROJECT_BINARY_DIR}/python;BCPO_EXE=$<TARGET_FILE:bcpo>;BCPO_ENCODER_READOUT=$<TARGET_FILE:bcpo_encoder_readout>")
endif()
