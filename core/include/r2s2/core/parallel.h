#pragma once
// Thread-count policy and a static-partition parallel loop (deterministic: each index runs exactly once,
// and work never depends on which thread takes it).
#include <cstddef>
#include <functional>

namespace r2s2 {

// Threads used when a caller passes 0: all hardware threads (at least 1).
int default_thread_count();

// Calls body(begin, end) on disjoint chunks covering [0, n) with up to `threads` threads (0 = default).
void parallel_for(std::size_t n, int threads, const std::function<void(std::size_t, std::size_t)>& body);

}  // namespace r2s2
