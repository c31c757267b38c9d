add_executable(bench_tdm bench_tdm.cpp)
target_link_libraries(bench_tdm PRIVATE r2s2::core nlohmann_json::nlohmann_json)
r2s2_warnings(bench_tdm)
