# bench/train: C++ training step and inference latency (bench_train), compared by run.sh with the same model
# and step in PyTorch Python (bench_train.py).
add_executable(bench_train bench_train.cpp)
target_include_directories(bench_train PRIVATE "${PROJECT_SOURCE_DIR}/train/src")
target_link_libraries(bench_train PRIVATE r2s2::train torch)
r2s2_warnings(bench_train)
