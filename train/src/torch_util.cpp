#include "torch_util.h"

#include <cstdlib>
#include <mutex>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "r2s2/core/parallel.h"

namespace r2s2::train::detail {

namespace {
// Training allocates and frees the same multi-megabyte activation buffers every step. With glibc's defaults
// many are mmap'ed and unmapped each time, so a third of the run went to page faults: keep them in the
// heap instead (32 MiB is glibc's largest mmap threshold), grow the heap in large steps (untouched padding
// costs address space, not memory) and do not hand the heap top back to the kernel. Environment settings
// (MALLOC_MMAP_THRESHOLD_, MALLOC_TRIM_THRESHOLD_, MALLOC_TOP_PAD_) win over these.
void keep_activation_memory() {
#if defined(__GLIBC__)
  constexpr int kMmapThresholdBytes = 32 << 20;
  constexpr int kTrimThresholdBytes = 1 << 30;
  constexpr int kTopPadBytes = 256 << 20;
  if (!std::getenv("MALLOC_TOP_PAD_")) mallopt(M_TOP_PAD, kTopPadBytes);
  if (!std::getenv("MALLOC_MMAP_THRESHOLD_")) mallopt(M_MMAP_THRESHOLD, kMmapThresholdBytes);
  if (!std::getenv("MALLOC_TRIM_THRESHOLD_")) mallopt(M_TRIM_THRESHOLD, kTrimThresholdBytes);
#endif
}
}  // namespace

int configure_threads(int threads) {
  static std::once_flag allocator_once;
  std::call_once(allocator_once, keep_activation_memory);
  const int n = threads > 0 ? threads : default_thread_count();
  static std::once_flag interop_once;
  // Inter-op threads can be set once, before any inter-op work; later runs in the same process keep it.
  std::call_once(interop_once, [n] { at::set_num_interop_threads(n); });
  at::set_num_threads(n);
  return n;
}

torch::Tensor batch_data(Batch& b) {
  return torch::from_blob(b.data.data(), {b.size, b.channels, 2, b.range_bins, b.doppler_bins}, torch::kFloat32);
}

torch::Tensor batch_known(Batch& b) { return torch::from_blob(b.known.data(), {b.size, b.channels}, torch::kFloat32); }

torch::Tensor model_input(const torch::Tensor& data, const torch::Tensor& known, const torch::Tensor& input_index) {
  auto k = known.index_select(1, input_index).unsqueeze(2).unsqueeze(3).unsqueeze(4);
  return data.index_select(1, input_index) * k;
}

torch::Tensor index_tensor(const std::vector<int>& positions) {
  std::vector<std::int64_t> v(positions.begin(), positions.end());
  return torch::tensor(v, torch::kLong);
}

torch::Tensor mask_tensor(const std::vector<bool>& mask) {
  std::vector<float> v;
  for (bool b : mask) v.push_back(b ? 1.0f : 0.0f);
  return torch::tensor(v, torch::kFloat32);
}

}  // namespace r2s2::train::detail
