# The Python package `bcpo`: the extension module _bcpo (pybind11, Debian's pybind11-dev) and the
# package's .py files, laid out as build/python/bcpo/ (PYTHONPATH=build/python) and installed
# into <prefix>/lib/python3.X/dist-packages/bcpo (on Debian's python3 path for /usr/local).
# Debian's own interpreter is the one found first: a pyenv or virtualenv python3 earlier on PATH
# has neither Debian's numpy nor its ABI guarantees (-DPython_EXECUTABLE=... picks another).
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python 3.8 COMPONENTS Interpreter Development.Module)
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.6 CONFIG QUIET)
if(NOT Python_FOUND OR NOT pybind11_FOUND)
  message(WARNING "python3-dev or pybind11-dev not found: building without the Python package "
    "(scripts/install-deps.sh installs both)")
  set(BCPO_PYTHON_BUILT OFF PARENT_SCOPE)
  return()
endif()
set(BCPO_PYTHON_BUILT ON PARENT_SCOPE)
set(BCPO_PYTHON_EXECUTABLE "${Python_EXECUTABLE}" PARENT_SCOPE)

set(package_dir "${PROJECT_BINARY_DIR}/python/bcpo")
# NO_EXTRAS: no link-time optimisation (GCC 12 warns falsely inside std::string under LTO)
pybind11_add_module(_bcpo MODULE NO_EXTRAS bcpo_module.cpp)
target_link_libraries(_bcpo PRIVATE bcpo_algorithms bcpo_core bcpo_registry
  bcpo_warnings)
set_target_properties(_bcpo PROPERTIES LIBRARY_OUTPUT_DIRECTORY "${package_dir}"
  # Finds libbcpo_core beside the package when installed, in the build tree otherwise.
  INSTALL_RPATH "$ORIGIN/../../..")

file(GLOB package_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/bcpo/*.py")
set(copied "")
foreach(source IN LISTS package_sources)
  get_filename_component(name "${source}" NAME)
  add_custom_command(OUTPUT "${package_dir}/${name}"
    COMMAND ${CMAKE_COMMAND} -E copy_if_different "${source}" "${package_dir}/${name}"
    DEPENDS "${source}" VERBATIM)
  list(APPEND copied "${package_dir}/${name}")
endforeach()
add_custom_target(bcpo_python_package ALL DEPENDS ${copied})
add_dependencies(_bcpo bcpo_python_package)

set(BCPO_INSTALL_PYTHON_DIR
  "${CMAKE_INSTALL_LIBDIR}/python3.${Python_VERSION_MINOR}/dist-packages/bcpo"
  CACHE STRING "Where the bcpo Python package is installed, relative to the prefix")
install(TARGETS _bcpo LIBRARY DESTINATION "${BCPO_INSTALL_PYTHON_DIR}")
install(FILES ${package_sources} DESTINATION "${BCPO_INSTALL_PYTHON_DIR}")
