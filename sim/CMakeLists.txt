# Minimal sim library (scene writer and procedural scenes); the simulator's own CMake supersedes this.
file(GLOB R2S2_SIM_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp")
add_library(r2s2_sim ${R2S2_SIM_SOURCES})
add_library(r2s2::sim ALIAS r2s2_sim)
set_target_properties(r2s2_sim PROPERTIES OUTPUT_NAME r2s2_sim EXPORT_NAME sim
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
target_include_directories(r2s2_sim PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(r2s2_sim PUBLIC r2s2::core PRIVATE nlohmann_json::nlohmann_json)
r2s2_warnings(r2s2_sim)
install(TARGETS r2s2_sim EXPORT r2s2Targets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
