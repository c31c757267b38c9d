file(GLOB R2S2_TOOL_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cpp")
add_executable(r2s2 ${R2S2_TOOL_SOURCES})
target_link_libraries(r2s2 PRIVATE r2s2::core r2s2::scenes r2s2::sim r2s2::pipeline r2s2::train r2s2::demo CLI11::CLI11)
target_compile_definitions(r2s2 PRIVATE R2S2_VERSION="${PROJECT_VERSION}"
  R2S2_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
r2s2_warnings(r2s2)
install(TARGETS r2s2 RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
