# libFuzzer targets for r2s2's file readers (R2S2_FUZZ=ON; tests/fuzz/README.md). scripts/fuzz.sh configures
# this with clang, builds the targets, makes their seed corpus and runs them.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "R2S2_FUZZ needs clang++ for libFuzzer: configure with CC=clang CXX=clang++ (scripts/fuzz.sh does)")
endif()

# The libraries are instrumented through CMAKE_CXX_FLAGS (-fsanitize=fuzzer-no-link,address,undefined, set by
# scripts/fuzz.sh); the targets themselves also link libFuzzer's driver and main().
set(R2S2_FUZZ_FLAGS "-fsanitize=fuzzer,address,undefined" CACHE STRING "Compile and link flags of the fuzz targets")
separate_arguments(r2s2_fuzz_flags UNIX_COMMAND "${R2S2_FUZZ_FLAGS}")

set(R2S2_FUZZ_TARGET_NAMES "")
function(r2s2_add_fuzz_target name)
  add_executable(${name} ${name}.cpp)
  target_compile_options(${name} PRIVATE ${r2s2_fuzz_flags})
  target_link_options(${name} PRIVATE ${r2s2_fuzz_flags})
  target_compile_definitions(${name} PRIVATE R2S2_FUZZ_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_link_libraries(${name} PRIVATE ${ARGN})
  r2s2_warnings(${name})
  # Every saved finding replays as a test, so a fixed crash stays fixed (regressions/README.md).
  add_test(NAME fuzz_regressions_${name}
    COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/replay.sh $<TARGET_FILE:${name}> ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name})
  set_tests_properties(fuzz_regressions_${name} PROPERTIES LABELS fuzz TIMEOUT 300)
  set(R2S2_FUZZ_TARGET_NAMES ${R2S2_FUZZ_TARGET_NAMES} ${name} PARENT_SCOPE)
endfunction()

r2s2_add_fuzz_target(fuzz_radar_config r2s2::core)
r2s2_add_fuzz_target(fuzz_capture_description r2s2::core)
r2s2_add_fuzz_target(fuzz_npy r2s2::core)
r2s2_add_fuzz_target(fuzz_dca1000 r2s2::core)
r2s2_add_fuzz_target(fuzz_dataset_manifest r2s2::core)
r2s2_add_fuzz_target(fuzz_gltf r2s2::sim)
r2s2_add_fuzz_target(fuzz_checkpoint_meta r2s2::train torch)

# `cmake --build build-fuzz --target r2s2_fuzz` builds every target and nothing else of the tree.
add_custom_target(r2s2_fuzz DEPENDS ${R2S2_FUZZ_TARGET_NAMES})
