file(GLOB R2S2_CORE_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp")
add_library(r2s2_core ${R2S2_CORE_SOURCES})
add_library(r2s2::core ALIAS r2s2_core)
set_target_properties(r2s2_core PROPERTIES OUTPUT_NAME r2s2_core EXPORT_NAME core
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
target_include_directories(r2s2_core PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_definitions(r2s2_core PRIVATE R2S2_VERSION="${PROJECT_VERSION}")
# Third-party libraries stay private: public headers use only the standard library.
target_link_libraries(r2s2_core
  PUBLIC Threads::Threads
  PRIVATE PkgConfig::FFTW3F PkgConfig::FFTW3 Eigen3::Eigen nlohmann_json::nlohmann_json
          PNG::PNG OpenEXR::OpenEXR)
r2s2_warnings(r2s2_core)

# r2s2::core_detail: core's internal interface for the other r2s2 libraries (include/r2s2/core/detail/, the
# strict JSON reader). Its headers expose nlohmann_json, so it brings that along; build tree only, never
# installed, which keeps the installed headers standard-library only.
add_library(r2s2_core_detail INTERFACE)
add_library(r2s2::core_detail ALIAS r2s2_core_detail)
target_link_libraries(r2s2_core_detail INTERFACE r2s2::core nlohmann_json::nlohmann_json)

install(TARGETS r2s2_core EXPORT r2s2Targets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} PATTERN detail EXCLUDE)
