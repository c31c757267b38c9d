# r2s2::scenes - scene authoring: the scene description, the procedural urban and highway builders and the
# .glb writer (docs/scenes.md). Depends on core only; the simulator reads what it writes through .glb files.
# The reference scenes and the material table are data, in reference/.
file(GLOB R2S2_SCENES_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp")
add_library(r2s2_scenes ${R2S2_SCENES_SOURCES})
add_library(r2s2::scenes ALIAS r2s2_scenes)
set_target_properties(r2s2_scenes PROPERTIES OUTPUT_NAME r2s2_scenes EXPORT_NAME scenes
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
target_include_directories(r2s2_scenes
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_compile_definitions(r2s2_scenes PRIVATE R2S2_VERSION="${PROJECT_VERSION}")
target_link_libraries(r2s2_scenes PUBLIC r2s2::core PRIVATE nlohmann_json::nlohmann_json)
r2s2_warnings(r2s2_scenes)
install(TARGETS r2s2_scenes EXPORT r2s2Targets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
