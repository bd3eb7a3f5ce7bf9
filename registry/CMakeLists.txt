# libbcpo_registry: finds, loads and instantiates plugins (Boost.DLL).
add_library(bcpo_registry SHARED src/registry.cpp)
add_library(bcpo::registry ALIAS bcpo_registry)
set_target_properties(bcpo_registry PROPERTIES EXPORT_NAME registry OUTPUT_NAME bcpo_registry
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
target_include_directories(bcpo_registry PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(bcpo_registry PUBLIC bcpo_core PRIVATE Boost::filesystem ${CMAKE_DL_LIBS}
  bcpo_warnings)
target_compile_definitions(bcpo_registry PRIVATE
  BCPO_BUILD_PLUGIN_DIR="${BCPO_BUILD_PLUGIN_DIR}"
  BCPO_INSTALL_PLUGIN_DIR="${BCPO_INSTALL_PLUGIN_DIR}")

install(TARGETS bcpo_registry EXPORT bcpoTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY include/bcpo DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
