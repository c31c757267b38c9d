file(GLOB R2S2_SIM_TESTS CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp")
add_executable(r2s2_sim_tests ${R2S2_SIM_TESTS})
target_link_libraries(r2s2_sim_tests PRIVATE r2s2::sim r2s2::core GTest::gtest_main nlohmann_json::nlohmann_json)
target_include_directories(r2s2_sim_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_compile_definitions(r2s2_sim_tests PRIVATE R2S2_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
r2s2_warnings(r2s2_sim_tests)
gtest_discover_tests(r2s2_sim_tests DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "R2S2_SOURCE_DIR=${PROJECT_SOURCE_DIR}" LABELS sim)
