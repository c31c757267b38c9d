cmake_minimum_required(VERSION 3.20)
project(r2s2 VERSION 0.1.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
option(BUILD_SHARED_LIBS "Build r2s2 libraries as shared objects" ON)
option(R2S2_BUILD_TESTS "Build the GoogleTest suite" ON)

include(GNUInstallDirs)
set(CMAKE_INSTALL_RPATH "${CMAKE_INSTALL_FULL_LIBDIR}")
list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")
include(R2s2Warnings)

# All third-party packages come from Debian 12.
find_package(PkgConfig REQUIRED)
pkg_check_modules(FFTW3F REQUIRED IMPORTED_TARGET fftw3f)
pkg_check_modules(FFTW3 REQUIRED IMPORTED_TARGET fftw3)
find_package(Eigen3 3.4 REQUIRED CONFIG)
find_package(nlohmann_json 3.10 REQUIRED CONFIG)
find_package(CLI11 2.0 REQUIRED CONFIG)
find_package(PNG REQUIRED)
find_package(OpenEXR 3 REQUIRED CONFIG)
find_package(Threads REQUIRED)
find_package(embree 3 CONFIG)
find_package(TinyGLTF CONFIG)
find_package(Torch CONFIG REQUIRED)

add_subdirectory(core)
add_subdirectory(scenes)
add_subdirectory(sim)
add_subdirectory(pipeline)
add_subdirectory(train)
add_subdirectory(demo)
add_subdirectory(tools)

add_subdirectory(bench)

if(R2S2_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# libFuzzer targets for the file readers (tests/fuzz/README.md); scripts/fuzz.sh configures this with clang.
option(R2S2_FUZZ "Build the libFuzzer targets in tests/fuzz (clang only; see scripts/fuzz.sh)" OFF)
if(R2S2_FUZZ)
  enable_testing()
  add_subdirectory(tests/fuzz)
endif()

# The Python module: Debian's /usr/bin/python3 (not whichever python3 comes first on PATH), when present.
option(R2S2_PYTHON "Build the Python module r2s2 (pybind11)" ON)
if(R2S2_PYTHON)
  if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(Python3 COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG QUIET)
  if(Python3_FOUND AND pybind11_FOUND)
    add_subdirectory(python)
  else()
    message(STATUS "r2s2: Python module off (needs pybind11-dev and python3-dev)")
  endif()
endif()

# CMake package so other projects can find_package(r2s2) and link r2s2::core.
include(CMakePackageConfigHelpers)
set(R2S2_CMAKE_DIR "${CMAKE_INSTALL_LIBDIR}/cmake/r2s2")
install(EXPORT r2s2Targets NAMESPACE r2s2:: DESTINATION "${R2S2_CMAKE_DIR}")
configure_package_config_file(cmake/r2s2Config.cmake.in
  "${CMAKE_CURRENT_BINARY_DIR}/r2s2Config.cmake" INSTALL_DESTINATION "${R2S2_CMAKE_DIR}")
write_basic_package_version_file("${CMAKE_CURRENT_BINARY_DIR}/r2s2ConfigVersion.cmake"
  COMPATIBILITY SameMinorVersion)
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/r2s2Config.cmake"
  "${CMAKE_CURRENT_BINARY_DIR}/r2s2ConfigVersion.cmake" DESTINATION "${R2S2_CMAKE_DIR}")
install(DIRECTORY configs/ DESTINATION "${CMAKE_INSTALL_DATADIR}/r2s2/configs")
