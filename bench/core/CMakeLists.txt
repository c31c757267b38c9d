add_executable(bench_core bench_core.cpp)
target_link_libraries(bench_core PRIVATE r2s2::core nlohmann_json::nlohmann_json)
r2s2_warnings(bench_core)
