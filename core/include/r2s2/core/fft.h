#pragma once
// Batched 1-D FFTs (single precision). Plans are made once per shape and stride pattern, cached, and shared
// by all threads; execution is thread-safe. Transforms are unnormalised (forward: sum x[n] e^{-j2pi kn/N}).
// The FFTW types stay inside fft.cpp.
#include <cstddef>

#include "r2s2/core/array.h"

namespace r2s2 {

struct FftLayout {
  int n = 0;          // transform length
  int howmany = 1;    // number of transforms
  int in_stride = 1;  // element step within one input transform
  int in_dist = 0;    // element step between input transforms
  int out_stride = 1;
  int out_dist = 0;
};

// Complex-to-complex. in == out is allowed when strides match (in place).
void fft_c2c(const cfloat* in, cfloat* out, const FftLayout& layout, bool inverse = false);
// Real-to-complex: n real inputs give n/2+1 complex outputs per transform.
void fft_r2c(const float* in, cfloat* out, const FftLayout& layout);
// Number of distinct plans in the cache (for tests of plan reuse).
std::size_t fft_plan_cache_size();

}  // namespace r2s2
