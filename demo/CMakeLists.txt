# r2s2::demo - the README's main job (`r2s2 demo`): orchestration only, above pipeline and train.
file(GLOB R2S2_DEMO_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp")
add_library(r2s2_demo ${R2S2_DEMO_SOURCES})
add_library(r2s2::demo ALIAS r2s2_demo)
set_target_properties(r2s2_demo PROPERTIES OUTPUT_NAME r2s2_demo EXPORT_NAME demo
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
target_include_directories(r2s2_demo
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(r2s2_demo PUBLIC r2s2::core PRIVATE r2s2::pipeline r2s2::train)
r2s2_warnings(r2s2_demo)
install(TARGETS r2s2_demo EXPORT r2s2Targets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
