# bcpo_add_plugin(NAME SOURCES src... [LIBRARIES lib...] [OUTPUT_DIRECTORY dir] [NO_INSTALL])
#
# Builds the plugin library bcpo_<NAME>.so, the file name the registry scans for. Works in the
# bcpo tree and, through find_package(bcpo), in a third-party project against the installed SDK.
# The library links bcpo::core, hides every symbol but the two BCPO_PLUGIN entry points, and is
# installed into lib/bcpo/plugins of the install prefix.
function(bcpo_add_plugin name)
  cmake_parse_arguments(PARSE_ARGV 1 arg "NO_INSTALL" "OUTPUT_DIRECTORY" "SOURCES;LIBRARIES")
  if(NOT arg_SOURCES)
    message(FATAL_ERROR "bcpo_add_plugin(${name}): no SOURCES given")
  endif()
  if(NOT name MATCHES "^[a-z0-9_-]+$")
    message(FATAL_ERROR "bcpo_add_plugin(${name}): use lower-case letters, digits, '_' and '-'")
  endif()
  set(target bcpo_plugin_${name})
  add_library(${target} MODULE ${arg_SOURCES})
  if(TARGET bcpo::core)
    target_link_libraries(${target} PRIVATE bcpo::core ${arg_LIBRARIES})
  else()
    target_link_libraries(${target} PRIVATE bcpo_core ${arg_LIBRARIES})
  endif()
  if(TARGET bcpo_warnings)
    target_link_libraries(${target} PRIVATE bcpo_warnings)
  endif()
  if(arg_OUTPUT_DIRECTORY)
    set(out_dir "${arg_OUTPUT_DIRECTORY}")
  elseif(DEFINED BCPO_BUILD_PLUGIN_DIR)
    set(out_dir "${BCPO_BUILD_PLUGIN_DIR}")
  else()
    set(out_dir "${CMAKE_CURRENT_BINARY_DIR}/plugins")
  endif()
  set_target_properties(${target} PROPERTIES
    OUTPUT_NAME "bcpo_${name}"
    PREFIX ""
    CXX_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON
    LIBRARY_OUTPUT_DIRECTORY "${out_dir}"
    INSTALL_RPATH "$ORIGIN/../..")
  if(NOT arg_NO_INSTALL)
    if(NOT DEFINED BCPO_INSTALL_PLUGIN_DIR)
      include(GNUInstallDirs)
      set(BCPO_INSTALL_PLUGIN_DIR "${CMAKE_INSTALL_LIBDIR}/bcpo/plugins")
    endif()
    install(TARGETS ${target} LIBRARY DESTINATION "${BCPO_INSTALL_PLUGIN_DIR}")
  endif()
endfunction()
