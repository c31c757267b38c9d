# r2s2::sim - Embree ray tracing of glTF scenes into FMCW MIMO ADC cubes (docs/sim.md).
if(NOT TARGET embree)
  message(FATAL_ERROR "r2s2 sim needs Embree 3 (Debian: libembree-dev); find_package(embree 3 CONFIG) found nothing")
endif()
if(NOT TARGET TinyGLTF::TinyGLTF)
  message(FATAL_ERROR "r2s2 sim needs tinygltf (Debian: libtinygltf-dev); find_package(TinyGLTF CONFIG) found nothing")
endif()

# The synthesis GEMMs run ~6x faster with AVX2/AVX-512 than with the x86-64 baseline (SSE2). Only the
# arithmetic-heavy sources get the native flags, and they see Eigen under a private namespace
# (src/eigen_native.h), so no Eigen symbol built for this CPU can collide with core's.
option(R2S2_SIM_NATIVE "Build the simulator's synthesis kernels for the build machine's CPU (-march=native)" ON)

# The material table ships as scenes/reference/materials.json and is compiled in as the default.
set(R2S2_MATERIALS_JSON "${PROJECT_SOURCE_DIR}/scenes/reference/materials.json")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${R2S2_MATERIALS_JSON}")
file(READ "${R2S2_MATERIALS_JSON}" R2S2_MATERIALS_TEXT)
configure_file(src/default_materials.cpp.in "${CMAKE_CURRENT_BINARY_DIR}/default_materials.cpp" @ONLY)

file(GLOB R2S2_SIM_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp")
add_library(r2s2_sim ${R2S2_SIM_SOURCES} "${CMAKE_CURRENT_BINARY_DIR}/default_materials.cpp")
add_library(r2s2::sim ALIAS r2s2_sim)
set_target_properties(r2s2_sim PROPERTIES OUTPUT_NAME r2s2_sim EXPORT_NAME sim
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
target_include_directories(r2s2_sim
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_definitions(r2s2_sim PRIVATE R2S2_VERSION="${PROJECT_VERSION}")
target_link_libraries(r2s2_sim
  PUBLIC r2s2::core
  PRIVATE embree TinyGLTF::TinyGLTF Eigen3::Eigen nlohmann_json::nlohmann_json
  # core_detail: the strict JSON reader of every config loader (build tree only, hence BUILD_INTERFACE).
          $<BUILD_INTERFACE:r2s2::core_detail>)
r2s2_warnings(r2s2_sim)

if(R2S2_SIM_NATIVE)
  include(CheckCXXCompilerFlag)
  check_cxx_compiler_flag(-march=native R2S2_HAVE_MARCH_NATIVE)
  if(R2S2_HAVE_MARCH_NATIVE)
    set_source_files_properties("${CMAKE_CURRENT_SOURCE_DIR}/src/synthesis.cpp"
      "${CMAKE_CURRENT_SOURCE_DIR}/src/hardware.cpp"
      # GCC 12 reports false (maybe-)uninitialized warnings for the `__m512i __Y = __Y;` idiom inside its own
      # AVX-512 intrinsics when Eigen inlines them.
      PROPERTIES COMPILE_OPTIONS "-march=native;-Wno-maybe-uninitialized;-Wno-uninitialized")
  endif()
endif()

install(TARGETS r2s2_sim EXPORT r2s2Targets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES "${R2S2_MATERIALS_JSON}" DESTINATION "${CMAKE_INSTALL_DATADIR}/r2s2/scenes")
