# r2s2::pipeline - what joins scenes and sim: whole synthetic datasets (`r2s2 dataset`), procedural scenes
# written as .glb and simulated into one r2s2 dataset. Neither scenes nor sim includes the other.
file(GLOB R2S2_PIPELINE_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp")
add_library(r2s2_pipeline ${R2S2_PIPELINE_SOURCES})
add_library(r2s2::pipeline ALIAS r2s2_pipeline)
set_target_properties(r2s2_pipeline PROPERTIES OUTPUT_NAME r2s2_pipeline EXPORT_NAME pipeline
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
target_include_directories(r2s2_pipeline
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(r2s2_pipeline PUBLIC r2s2::core r2s2::scenes r2s2::sim PRIVATE nlohmann_json::nlohmann_json)
r2s2_warnings(r2s2_pipeline)
install(TARGETS r2s2_pipeline EXPORT r2s2Targets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
