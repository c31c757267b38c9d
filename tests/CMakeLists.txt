find_package(GTest REQUIRED)
include(GoogleTest)
file(GLOB R2S2_CORE_TESTS CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/core/*_test.cpp")
add_executable(r2s2_core_tests ${R2S2_CORE_TESTS})
target_link_libraries(r2s2_core_tests PRIVATE r2s2::core GTest::gtest_main nlohmann_json::nlohmann_json)
target_compile_definitions(r2s2_core_tests PRIVATE R2S2_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
r2s2_warnings(r2s2_core_tests)
gtest_discover_tests(r2s2_core_tests DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "R2S2_SOURCE_DIR=${PROJECT_SOURCE_DIR}" LABELS core)
foreach(module sim train import scenes pipeline cli)
  if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt")
    add_subdirectory(${module})
  endif()
endforeach()

add_test(NAME consumer_find_package
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(consumer_find_package PROPERTIES TIMEOUT 300)

add_test(NAME report_renders_in_chromium
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/report/check_report_in_chromium.sh $<TARGET_FILE:r2s2>)
set_tests_properties(report_renders_in_chromium PROPERTIES TIMEOUT 900 SKIP_RETURN_CODE 77)
