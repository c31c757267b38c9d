// The one place that talks to FFTW.
#include "r2s2/core/fft.h"

#include <fftw3.h>

#include <algorithm>
#include <cstdint>
#include <map>
#include <mutex>
#include <tuple>

#include "r2s2/core/error.h"

namespace r2s2 {

namespace {

// kind, layout..., in-place, and the byte offsets of in and out from a 64-byte boundary.
using PlanKey = std::tuple<int, int, int, int, int, int, int, int, int, int>;

struct PlanCache {
  std::mutex mutex;  // FFTW's planner is not thread-safe; execution is.
  std::map<PlanKey, fftwf_plan> plans;
  ~PlanCache() {
    for (auto& kv : plans) fftwf_destroy_plan(kv.second);
  }
};

PlanCache& cache() {
  static PlanCache c;
  return c;
}

// FFTW picks its SIMD codelets for the alignment of the arrays it plans with, and new-array execution needs
// arrays aligned as those were. Plans are therefore made per (in, out) offset from a 64-byte boundary, on
// buffers with the same offsets: an array NumPy allocated (16-byte aligned) gets the codelets its alignment
// allows instead of FFTW_UNALIGNED's scalar-safe ones.
int offset64(const void* p) { return static_cast<int>(reinterpret_cast<std::uintptr_t>(p) % 64); }

std::size_t span(const FftLayout& l, int n, int stride, int dist) {
  return static_cast<std::size_t>(n - 1) * stride + static_cast<std::size_t>(l.howmany - 1) * dist + 1;
}

void check(const FftLayout& l) {
  if (l.n <= 0 || l.howmany <= 0 || l.in_stride <= 0 || l.out_stride <= 0 || l.in_dist < 0 || l.out_dist < 0)
    throw Error("fft: invalid layout (n=" + std::to_string(l.n) + ", howmany=" + std::to_string(l.howmany) + ")");
}

// kind 0 = c2c forward, 1 = c2c inverse, 2 = r2c.
fftwf_plan get_plan(int kind, const FftLayout& l, bool in_place, int in_offset, int out_offset) {
  PlanKey key{kind, l.n, l.howmany, l.in_stride, l.in_dist, l.out_stride, l.out_dist, in_place ? 1 : 0, in_offset, out_offset};
  PlanCache& c = cache();
  std::lock_guard<std::mutex> lock(c.mutex);
  auto it = c.plans.find(key);
  if (it != c.plans.end()) return it->second;
  // ESTIMATE keeps plans (and so results) identical from run to run; MEASURE would not.
  const unsigned flags = FFTW_ESTIMATE;
  const int out_n = kind == 2 ? l.n / 2 + 1 : l.n;
  const std::size_t in_bytes = span(l, l.n, l.in_stride, l.in_dist) * (kind == 2 ? sizeof(float) : sizeof(fftwf_complex));
  const std::size_t out_bytes = span(l, out_n, l.out_stride, l.out_dist) * sizeof(fftwf_complex);
  // Planning buffers 64-byte aligned plus the arrays' own offsets (up to 63 + 63 bytes past the
  // allocation; an in-place transform has one array).
  char* in_buf = static_cast<char*>(fftwf_malloc(std::max(in_bytes, in_place ? out_bytes : 0) + 128));
  char* out_buf = in_place ? nullptr : static_cast<char*>(fftwf_malloc(out_bytes + 128));
  if (!in_buf || (!in_place && !out_buf)) throw Error("fft: out of memory planning a transform of length " + std::to_string(l.n));
  char* in = in_buf + (64 - offset64(in_buf)) % 64 + in_offset;
  char* out = in_place ? in : out_buf + (64 - offset64(out_buf)) % 64 + out_offset;
  fftwf_plan plan = nullptr;
  int n = l.n;
  if (kind == 2)
    plan = fftwf_plan_many_dft_r2c(1, &n, l.howmany, reinterpret_cast<float*>(in), nullptr, l.in_stride, l.in_dist,
                                   reinterpret_cast<fftwf_complex*>(out), nullptr, l.out_stride, l.out_dist, flags);
  else
    plan = fftwf_plan_many_dft(1, &n, l.howmany, reinterpret_cast<fftwf_complex*>(in), nullptr, l.in_stride, l.in_dist,
                               reinterpret_cast<fftwf_complex*>(out), nullptr, l.out_stride, l.out_dist,
                               kind == 1 ? FFTW_BACKWARD : FFTW_FORWARD, flags);
  if (out_buf) fftwf_free(out_buf);
  fftwf_free(in_buf);
  if (!plan) throw Error("fft: FFTW could not plan a transform of length " + std::to_string(l.n));
  c.plans.emplace(key, plan);
  return plan;
}

}  // namespace

void fft_c2c(const cfloat* in, cfloat* out, const FftLayout& l, bool inverse) {
  check(l);
  const bool in_place = static_cast<const void*>(in) == static_cast<const void*>(out);
  fftwf_plan p = get_plan(inverse ? 1 : 0, l, in_place, offset64(in), offset64(out));
  // New-array execution: FFTW reads `in` only (it is not modified for out-of-place c2c with the default flags).
  fftwf_execute_dft(p, reinterpret_cast<fftwf_complex*>(const_cast<cfloat*>(in)), reinterpret_cast<fftwf_complex*>(out));
}

void fft_r2c(const float* in, cfloat* out, const FftLayout& l) {
  check(l);
  const bool in_place = static_cast<const void*>(in) == static_cast<const void*>(out);
  fftwf_plan p = get_plan(2, l, in_place, offset64(in), offset64(out));
  fftwf_execute_dft_r2c(p, const_cast<float*>(in), reinterpret_cast<fftwf_complex*>(out));
}

std::size_t fft_plan_cache_size() {
  std::lock_guard<std::mutex> lock(cache().mutex);
  return cache().plans.size();
}

}  // namespace r2s2
