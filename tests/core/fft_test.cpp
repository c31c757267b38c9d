#include "r2s2/core/fft.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <complex>
#include <vector>

#include "r2s2/core/constants.h"

namespace r2s2 {
namespace {

// Float32 FFT against a double-precision DFT of inputs of order 1: the error grows like eps * log2(n) * sqrt(n)
// relative to the output scale sqrt(n); 2e-5 of the largest output is a margin of about 10x at n = 48.
constexpr double kFftRelTol = 2e-5;

// Arrays at every 8-byte offset from a 64-byte boundary (NumPy aligns to 16 bytes only): each gets its own
// plan, and each must compute the same transform.
template <class T>
T* at_offset(std::vector<char>& storage, int offset_bytes, std::size_t count) {
  storage = std::vector<char>(count * sizeof(T) + 128);
  char* p = storage.data();
  p += (64 - reinterpret_cast<std::uintptr_t>(p) % 64) % 64 + offset_bytes;
  return reinterpret_cast<T*>(p);
}

TEST(Fft, EveryArrayAlignmentGivesTheDft) {
  const int n = 48, howmany = 3;
  for (int in_off = 0; in_off < 64; in_off += 8)
    for (int out_off = 0; out_off < 64; out_off += 8) {
      std::vector<char> a, b, c;
      cfloat* in = at_offset<cfloat>(a, in_off, n * howmany);
      cfloat* out = at_offset<cfloat>(b, out_off, n * howmany);
      for (int i = 0; i < n * howmany; ++i) in[i] = cfloat(std::cos(0.37f * static_cast<float>(i)), std::sin(1.3f * static_cast<float>(i)) - 0.2f);
      FftLayout l;
      l.n = n;
      l.howmany = howmany;
      l.in_dist = l.out_dist = n;
      fft_c2c(in, out, l);
      // Real-input transform at the same offsets (floats may sit at any 4-byte offset; 8-byte steps here).
      float* rin = at_offset<float>(c, in_off, n * howmany);
      for (int i = 0; i < n * howmany; ++i) rin[i] = in[i].real();
      std::vector<char> d;
      cfloat* rout = at_offset<cfloat>(d, out_off, (n / 2 + 1) * howmany);
      FftLayout rl = l;
      rl.out_dist = n / 2 + 1;
      fft_r2c(rin, rout, rl);
      double worst = 0, worst_r = 0, scale = 0;
      for (int t = 0; t < howmany; ++t)
        for (int k = 0; k < n; ++k) {
          std::complex<double> want = 0, want_r = 0;
          for (int j = 0; j < n; ++j) {
            const std::complex<double> w = std::polar(1.0, -2.0 * kPi * j * k / n);
            want += std::complex<double>(in[t * n + j]) * w;
            want_r += static_cast<double>(rin[t * n + j]) * w;
          }
          scale = std::max(scale, std::abs(want));
          worst = std::max(worst, std::abs(std::complex<double>(out[t * n + k]) - want));
          if (k <= n / 2) worst_r = std::max(worst_r, std::abs(std::complex<double>(rout[t * (n / 2 + 1) + k]) - want_r));
        }
      EXPECT_LT(worst, kFftRelTol * scale) << "c2c offsets " << in_off << ", " << out_off;
      EXPECT_LT(worst_r, kFftRelTol * scale) << "r2c offsets " << in_off << ", " << out_off;
    }
}

}  // namespace
}  // namespace r2s2
