// Small LibTorch helpers (torch_util.h): thread settings, batch tensors without copies, CPU features.
#include "torch_util.h"

#include <cstdlib>
#include <mutex>
#if defined(__GLIBC__)
#include <malloc.h>
#endif
#if defined(__x86_64__) || defined(__i386__)
#include <cpuid.h>
#endif

#include "r2s2/core/parallel.h"

namespace r2s2::train::detail {

namespace {
// Training allocates and frees the same multi-megabyte activation buffers every step. With glibc's defaults
// many are mmap'ed and unmapped each time, so a third of the run went to page faults: keep them in the
// heap instead, grow the heap in large steps (untouched padding costs address space, not memory) and do not
// hand the heap top back to the kernel. The threshold is over glibc's 32 MiB dynamic maximum, which mallopt
// accepts: the missing task's 16-channel buffers reach 32-64 MiB, and at 32 MiB its analytic epochs spent
// half their time in page faults (a 2-epoch run: 1.5 M faults and 24 s, against 0.25 M and 15 s). Environment settings
// (MALLOC_MMAP_THRESHOLD_, MALLOC_TRIM_THRESHOLD_, MALLOC_TOP_PAD_) win over these.
void keep_activation_memory() {
#if defined(__GLIBC__)
  constexpr int kMmapThresholdBytes = 256 << 20;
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

bool cpu_has_avx512_bf16() {
#if defined(__x86_64__) || defined(__i386__)
  static const bool has = [] {
    unsigned a = 0, b = 0, c = 0, d = 0;
    if (!__get_cpuid(1, &a, &b, &c, &d)) return false;
    constexpr unsigned kOsxsave = 1u << 27;  // leaf 1 ECX: XGETBV usable
    if (!(c & kOsxsave)) return false;
    unsigned xcr0_lo = 0, xcr0_hi = 0;
    __asm__ volatile("xgetbv" : "=a"(xcr0_lo), "=d"(xcr0_hi) : "c"(0));
    constexpr unsigned kAvx512State = 0xe6;  // XCR0: SSE, AVX, opmask, ZMM0-15 upper halves, ZMM16-31
    if ((xcr0_lo & kAvx512State) != kAvx512State) return false;
    if (!__get_cpuid_count(7, 0, &a, &b, &c, &d)) return false;
    constexpr unsigned kAvx512f = 1u << 16;  // leaf 7.0 EBX
    if (!(b & kAvx512f) || a < 1) return false;  // a: highest subleaf of leaf 7
    __get_cpuid_count(7, 1, &a, &b, &c, &d);
    constexpr unsigned kAvx512Bf16 = 1u << 5;  // leaf 7.1 EAX
    return (a & kAvx512Bf16) != 0;
  }();
  return has;
#else
  return false;
#endif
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
