// The one place that talks to FFTW.
#include "r2s2/core/fft.h"

#include <fftw3.h>

#include <cstdint>
#include <map>
#include <mutex>
#include <tuple>

#include "r2s2/core/error.h"

namespace r2s2 {

namespace {

using PlanKey = std::tuple<int, int, int, int, int, int, int, int, bool>;  // kind, layout..., inverse, aligned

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

bool aligned64(const void* p) { return (reinterpret_cast<std::uintptr_t>(p) % 64) == 0; }

std::size_t span(const FftLayout& l, int n, int stride, int dist) {
  return static_cast<std::size_t>(n - 1) * stride + static_cast<std::size_t>(l.howmany - 1) * dist + 1;
}

void check(const FftLayout& l) {
  if (l.n <= 0 || l.howmany <= 0 || l.in_stride <= 0 || l.out_stride <= 0 || l.in_dist < 0 || l.out_dist < 0)
    throw Error("fft: invalid layout (n=" + std::to_string(l.n) + ", howmany=" + std::to_string(l.howmany) + ")");
}

// kind 0 = c2c forward, 1 = c2c inverse, 2 = r2c.
fftwf_plan get_plan(int kind, const FftLayout& l, bool in_place, bool aligned) {
  PlanKey key{kind, l.n, l.howmany, l.in_stride, l.in_dist, l.out_stride, l.out_dist, in_place ? 1 : 0, aligned};
  PlanCache& c = cache();
  std::lock_guard<std::mutex> lock(c.mutex);
  auto it = c.plans.find(key);
  if (it != c.plans.end()) return it->second;
  // ESTIMATE keeps plans (and so results) identical from run to run; MEASURE would not.
  unsigned flags = FFTW_ESTIMATE | (aligned ? 0u : FFTW_UNALIGNED);
  const int out_n = kind == 2 ? l.n / 2 + 1 : l.n;
  std::size_t in_elems = span(l, l.n, l.in_stride, l.in_dist);
  std::size_t out_elems = span(l, out_n, l.out_stride, l.out_dist);
  fftwf_plan plan = nullptr;
  int n = l.n;
  if (kind == 2) {
    float* in = fftwf_alloc_real(in_place ? 2 * out_elems : in_elems);
    fftwf_complex* out = in_place ? reinterpret_cast<fftwf_complex*>(in) : fftwf_alloc_complex(out_elems);
    plan = fftwf_plan_many_dft_r2c(1, &n, l.howmany, in, nullptr, l.in_stride, l.in_dist, out, nullptr,
                                   l.out_stride, l.out_dist, flags);
    if (!in_place) fftwf_free(out);
    fftwf_free(in);
  } else {
    fftwf_complex* in = fftwf_alloc_complex(std::max(in_elems, out_elems));
    fftwf_complex* out = in_place ? in : fftwf_alloc_complex(out_elems);
    plan = fftwf_plan_many_dft(1, &n, l.howmany, in, nullptr, l.in_stride, l.in_dist, out, nullptr, l.out_stride,
                               l.out_dist, kind == 1 ? FFTW_BACKWARD : FFTW_FORWARD, flags);
    if (!in_place) fftwf_free(out);
    fftwf_free(in);
  }
  if (!plan) throw Error("fft: FFTW could not plan a transform of length " + std::to_string(l.n));
  c.plans.emplace(key, plan);
  return plan;
}

}  // namespace

void fft_c2c(const cfloat* in, cfloat* out, const FftLayout& l, bool inverse) {
  check(l);
  const bool in_place = static_cast<const void*>(in) == static_cast<const void*>(out);
  fftwf_plan p = get_plan(inverse ? 1 : 0, l, in_place, aligned64(in) && aligned64(out));
  // New-array execution: FFTW reads `in` only (it is not modified for out-of-place c2c with the default flags).
  fftwf_execute_dft(p, reinterpret_cast<fftwf_complex*>(const_cast<cfloat*>(in)), reinterpret_cast<fftwf_complex*>(out));
}

void fft_r2c(const float* in, cfloat* out, const FftLayout& l) {
  check(l);
  const bool in_place = static_cast<const void*>(in) == static_cast<const void*>(out);
  fftwf_plan p = get_plan(2, l, in_place, aligned64(in) && aligned64(out));
  fftwf_execute_dft_r2c(p, const_cast<float*>(in), reinterpret_cast<fftwf_complex*>(out));
}

std::size_t fft_plan_cache_size() {
  std::lock_guard<std::mutex> lock(cache().mutex);
  return cache().plans.size();
}

}  // namespace r2s2
