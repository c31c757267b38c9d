# Scene generator and glTF writer tests, plus the Khronos glTF-Validator check of generated scenes.
file(GLOB R2S2_SCENES_TESTS CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp")
add_executable(r2s2_scenes_tests ${R2S2_SCENES_TESTS})
target_link_libraries(r2s2_scenes_tests PRIVATE r2s2::scenes r2s2::core GTest::gtest_main nlohmann_json::nlohmann_json)
target_compile_definitions(r2s2_scenes_tests PRIVATE R2S2_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
r2s2_warnings(r2s2_scenes_tests)
gtest_discover_tests(r2s2_scenes_tests DISCOVERY_TIMEOUT 60
  PROPERTIES ENVIRONMENT "R2S2_SOURCE_DIR=${PROJECT_SOURCE_DIR}" LABELS scenes)

# Generates urban and highway scenes (.glb and .gltf) with the r2s2 tool and validates them; skips (77)
# only when node is absent.
add_test(NAME scenes_gltf_validator
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run_gltf_validator.sh $<TARGET_FILE:r2s2> ${PROJECT_SOURCE_DIR}
          ${CMAKE_CURRENT_BINARY_DIR}/validator)
set_tests_properties(scenes_gltf_validator PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
