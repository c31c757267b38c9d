# The Python module `r2s2` (pybind11): core's chain on NumPy arrays, datasets and radar descriptions
# (docs/python.md). Optional: on by default when pybind11 and a Python 3 with its headers are found.
# The package is assembled in BUILD/python/r2s2 (PYTHONPATH=BUILD/python imports it from the build tree).
set(R2S2_PYTHON_PACKAGE_DIR "${PROJECT_BINARY_DIR}/python/r2s2")
pybind11_add_module(r2s2_python MODULE src/module.cpp)
set_target_properties(r2s2_python PROPERTIES OUTPUT_NAME _r2s2
  LIBRARY_OUTPUT_DIRECTORY "${R2S2_PYTHON_PACKAGE_DIR}"
  INSTALL_RPATH "${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_LIBDIR}")
target_link_libraries(r2s2_python PRIVATE r2s2::core r2s2::scenes r2s2::sim r2s2::pipeline r2s2::train
  nlohmann_json::nlohmann_json)
target_compile_definitions(r2s2_python PRIVATE R2S2_VERSION="${PROJECT_VERSION}"
  R2S2_CONFIG_DIRS="${PROJECT_SOURCE_DIR}/configs:${CMAKE_INSTALL_FULL_DATADIR}/r2s2/configs")
r2s2_warnings(r2s2_python)

file(GLOB R2S2_PYTHON_FILES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/r2s2/*.py" "${CMAKE_CURRENT_SOURCE_DIR}/r2s2/*.pyi"
  "${CMAKE_CURRENT_SOURCE_DIR}/r2s2/py.typed")
foreach(f ${R2S2_PYTHON_FILES})
  get_filename_component(name "${f}" NAME)
  configure_file("${f}" "${R2S2_PYTHON_PACKAGE_DIR}/${name}" COPYONLY)
endforeach()

# Debian's python3 imports from /usr/lib/python3/dist-packages (prefix /usr) and
# /usr/local/lib/python3.X/dist-packages (prefix /usr/local).
if(CMAKE_INSTALL_PREFIX STREQUAL "/usr")
  set(R2S2_PYTHON_DEFAULT_DIR "lib/python3/dist-packages")
else()
  set(R2S2_PYTHON_DEFAULT_DIR "lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages")
endif()
set(R2S2_PYTHON_INSTALL_DIR "${R2S2_PYTHON_DEFAULT_DIR}" CACHE STRING "Where cmake --install puts the r2s2 package (relative to the prefix)")
install(TARGETS r2s2_python LIBRARY DESTINATION "${R2S2_PYTHON_INSTALL_DIR}/r2s2")
install(FILES ${R2S2_PYTHON_FILES} DESTINATION "${R2S2_PYTHON_INSTALL_DIR}/r2s2")

# The pytest suite (tests/python), run by ctest with the module imported from the build tree.
if(R2S2_BUILD_TESTS)
  add_test(NAME python_pytest
    COMMAND ${CMAKE_COMMAND} -E env "PYTHONPATH=${PROJECT_BINARY_DIR}/python" "R2S2_TOOL=$<TARGET_FILE:r2s2>"
            ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider "${PROJECT_SOURCE_DIR}/tests/python")
  set_tests_properties(python_pytest PROPERTIES TIMEOUT 600)
endif()
