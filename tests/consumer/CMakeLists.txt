# A separate project that finds an installed r2s2 and links r2s2::core, as a user's project would.
cmake_minimum_required(VERSION 3.20)
project(r2s2_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(r2s2 REQUIRED CONFIG)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE r2s2::core)
