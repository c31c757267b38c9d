# Simulator benchmark (bench/sim/run.sh runs it and records the figures).
if(TARGET r2s2::sim)
  add_executable(r2s2_bench_sim bench_sim.cpp)
  target_link_libraries(r2s2_bench_sim PRIVATE r2s2::sim r2s2::core Eigen3::Eigen nlohmann_json::nlohmann_json)
  target_include_directories(r2s2_bench_sim PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_compile_definitions(r2s2_bench_sim PRIVATE R2S2_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  if(R2S2_SIM_NATIVE AND R2S2_HAVE_MARCH_NATIVE)
    # Same flags as the synthesis kernels, so the reference GEMM is a fair arithmetic limit.
    target_compile_options(r2s2_bench_sim PRIVATE -march=native -Wno-maybe-uninitialized -Wno-uninitialized)
  endif()
  r2s2_warnings(r2s2_bench_sim)
endif()
