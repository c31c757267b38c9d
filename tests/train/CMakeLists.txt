find_package(GTest REQUIRED)
include(GoogleTest)
file(GLOB R2S2_TRAIN_TESTS CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp")
add_executable(r2s2_train_tests ${R2S2_TRAIN_TESTS})
# Tests reach the trainer's internals (model, loss, checkpoint I/O) through train/src.
target_include_directories(r2s2_train_tests PRIVATE "${PROJECT_SOURCE_DIR}/train/src")
target_link_libraries(r2s2_train_tests PRIVATE r2s2::train r2s2::core torch GTest::gtest_main
  nlohmann_json::nlohmann_json)
target_compile_definitions(r2s2_train_tests PRIVATE R2S2_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  R2S2_DDP_WORKER="$<TARGET_FILE:r2s2_train_ddp_worker>" R2S2_PYTHON="/usr/bin/python3")
target_precompile_headers(r2s2_train_tests PRIVATE <torch/torch.h>)
r2s2_warnings(r2s2_train_tests)

# One rank of the data-parallel test: trains a tiny run with the environment's rendezvous.
add_executable(r2s2_train_ddp_worker ddp_worker.cpp)
target_link_libraries(r2s2_train_ddp_worker PRIVATE r2s2::train r2s2::core)
target_compile_definitions(r2s2_train_ddp_worker PRIVATE R2S2_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
r2s2_warnings(r2s2_train_ddp_worker)
add_dependencies(r2s2_train_tests r2s2_train_ddp_worker)

gtest_discover_tests(r2s2_train_tests DISCOVERY_TIMEOUT 120
  PROPERTIES ENVIRONMENT "R2S2_SOURCE_DIR=${PROJECT_SOURCE_DIR}" LABELS train)
