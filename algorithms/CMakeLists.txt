# libbcpo_algorithms: the loops written against the interfaces (run configs, the trainer and its
# parts, evaluation, grids and reports), and the `bcpo` program.
set(BCPO_DEFAULT_CONFIG "${PROJECT_SOURCE_DIR}/configs/default.yaml")
file(READ "${BCPO_DEFAULT_CONFIG}" BCPO_DEFAULT_CONFIG_TEXT)
configure_file(src/embedded_config.cpp.in "${CMAKE_CURRENT_BINARY_DIR}/embedded_config.cpp" @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${BCPO_DEFAULT_CONFIG}")

add_library(bcpo_algorithms STATIC
  src/checkpoint_io.cpp
  src/context_bins.cpp
  src/contextual_policy.cpp
  src/embedding_stats.cpp
  src/encoder_schedule.cpp
  src/engine_transfer.cpp
  src/episode_video.cpp
  src/evaluation.cpp
  src/grid.cpp
  src/latent_cache.cpp
  src/metrics_log.cpp
  src/process.cpp
  src/report.cpp
  src/run_config.cpp
  src/run_folder.cpp
  src/run_model.cpp
  src/slurm.cpp
  src/sufficiency_estimate.cpp
  src/tensorboard_log.cpp
  src/tfrecord.cpp
  src/train_options.cpp
  src/train_progress.cpp
  src/train_session.cpp
  src/trainer.cpp
  src/trainer_checkpoint.cpp
  src/video.cpp
  src/window_plan.cpp
  "${CMAKE_CURRENT_BINARY_DIR}/embedded_config.cpp")
target_include_directories(bcpo_algorithms PUBLIC include)
target_link_libraries(bcpo_algorithms PUBLIC bcpo_core bcpo_registry PRIVATE fmt::fmt bcpo_warnings)

# TensorBoard event files (train.tensorboard) through Debian's libprotobuf: the messages are
# compiled from proto/ at build time. Without protobuf the same interface refuses with what to
# install (src/tensorboard_unavailable.cpp). The top-level CMakeLists.txt looks for protobuf.
if(BCPO_WITH_TENSORBOARD)
  set(proto_out "${CMAKE_CURRENT_BINARY_DIR}/proto")
  file(MAKE_DIRECTORY "${proto_out}")
  set(proto_sources "")
  foreach(name tensorboard_event tensorboard_hparams)
    set(proto_file "${CMAKE_CURRENT_SOURCE_DIR}/proto/${name}.proto")
    add_custom_command(
      OUTPUT "${proto_out}/${name}.pb.cc" "${proto_out}/${name}.pb.h"
      COMMAND protobuf::protoc --cpp_out "${proto_out}" -I "${CMAKE_CURRENT_SOURCE_DIR}/proto"
        "${proto_file}"
      DEPENDS "${proto_file}" protobuf::protoc
      COMMENT "protoc ${name}.proto" VERBATIM)
    list(APPEND proto_sources "${proto_out}/${name}.pb.cc")
  endforeach()
  add_library(bcpo_tensorboard_proto STATIC ${proto_sources})
  target_include_directories(bcpo_tensorboard_proto SYSTEM PUBLIC "${proto_out}")
  target_link_libraries(bcpo_tensorboard_proto PUBLIC protobuf::libprotobuf)
  set_target_properties(bcpo_tensorboard_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)
  target_sources(bcpo_algorithms PRIVATE src/tensorboard_events.cpp)
  target_link_libraries(bcpo_algorithms PRIVATE bcpo_tensorboard_proto)
  # The generated code is not ours: no -Wall -Wextra on it, and its headers stay private here.
else()
  target_sources(bcpo_algorithms PRIVATE src/tensorboard_unavailable.cpp)
endif()

# Videos (bcpo render): GIF and PNG need only zlib; .mp4 needs Debian's libavcodec, libavformat
# and libswscale (found through pkg-config), else it is refused with what to install.
target_link_libraries(bcpo_algorithms PRIVATE ZLIB::ZLIB)
if(PkgConfig_FOUND)
  pkg_check_modules(BCPO_LIBAV IMPORTED_TARGET libavcodec libavformat libswscale libavutil)
endif()
if(BCPO_LIBAV_FOUND)
  target_sources(bcpo_algorithms PRIVATE src/video_mp4.cpp)
  target_link_libraries(bcpo_algorithms PRIVATE PkgConfig::BCPO_LIBAV)
else()
  message(STATUS "libavcodec/libavformat/libswscale not found: bcpo render writes no .mp4")
  target_sources(bcpo_algorithms PRIVATE src/video_mp4_unavailable.cpp)
endif()
set_target_properties(bcpo_algorithms PROPERTIES POSITION_INDEPENDENT_CODE ON)

# One file per subcommand: a new subcommand is a new cli/cmd_<name>.cpp.
file(GLOB BCPO_CLI_COMMANDS CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/cli/cmd_*.cpp"
  "${CMAKE_CURRENT_SOURCE_DIR}/cli/bench_*.cpp")
add_executable(bcpo cli/main.cpp cli/output.cpp cli/grid_slurm.cpp cli/render_video.cpp
  ${BCPO_CLI_COMMANDS})
target_link_libraries(bcpo PRIVATE bcpo_algorithms bcpo_bench CLI11::CLI11 fmt::fmt bcpo_warnings)
target_include_directories(bcpo PRIVATE cli)
set_target_properties(bcpo PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${PROJECT_BINARY_DIR}/bin")
install(TARGETS bcpo RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# `bcpo plot` runs scripts/bcpo_plot.py: installed beside the program, else from this source tree.
target_compile_definitions(bcpo PRIVATE BCPO_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  BCPO_INSTALL_BINDIR="${CMAKE_INSTALL_BINDIR}" BCPO_INSTALL_DATADIR="${CMAKE_INSTALL_DATADIR}")
install(FILES "${PROJECT_SOURCE_DIR}/scripts/bcpo_plot.py" DESTINATION "${CMAKE_INSTALL_DATADIR}/bcpo")

# The Python package (algorithms/python): built when python3-dev and pybind11-dev are found.
option(BCPO_WITH_PYTHON "Build the bcpo Python package (needs python3-dev, pybind11-dev)" ON)
set(BCPO_PYTHON_BUILT OFF)
if(BCPO_WITH_PYTHON)
  add_subdirectory(python)
endif()
set(BCPO_PYTHON_BUILT ${BCPO_PYTHON_BUILT} PARENT_SCOPE)
set(BCPO_PYTHON_EXECUTABLE "${BCPO_PYTHON_EXECUTABLE}" PARENT_SCOPE)
