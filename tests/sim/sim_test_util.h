#pragma once
// Helpers for the simulator tests: scratch directories, plain range-Doppler peak search and an
// azimuth FFT over the ULA channels (written here from the conventions, independent of sim/).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "core/test_util.h"
#include "r2s2/core/constants.h"
#include "r2s2/core/fft.h"
#include "r2s2/core/radar_config.h"
#include "r2s2/core/range_doppler.h"
#include "sim/gltf_builder.h"

namespace r2s2::test {


// A fresh directory under the system temp dir, removed at the end of the test.
class ScratchDir {
 public:
  explicit ScratchDir(const std::string& name) {
    path_ = (std::filesystem::temp_directory_path() /
             ("r2s2_sim_" + name + "_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "_" +
              std::to_string(reinterpret_cast<std::uintptr_t>(this))))
                .string();
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~ScratchDir() { std::filesystem::remove_all(path_); }
  const std::string& path() const { return path_; }
  std::string file(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

inline std::array<double, 3> direction(double az, double el) {
  return {std::sin(az) * std::cos(el), std::sin(el), -std::cos(az) * std::cos(el)};
}

struct Peak {
  int range_bin = 0, doppler_bin = 0;
  double power = 0;
};

// Range-Doppler power summed over channels.
inline Array2<float> rd_power(const RangeDopplerCube& rd) {
  Array2<float> p(rd.dim(1), rd.dim(2), 0.0f);
  for (std::size_t c = 0; c < rd.dim(0); ++c)
    for (std::size_t r = 0; r < rd.dim(1); ++r)
      for (std::size_t d = 0; d < rd.dim(2); ++d) p(r, d) += std::norm(rd(c, r, d));
  return p;
}

// Strongest cell with range bin in [r_min, r_max).
inline Peak find_peak(const Array2<float>& p, int r_min = 1, int r_max = -1) {
  Peak best;
  if (r_max < 0) r_max = static_cast<int>(p.rows());
  best.power = -1;
  for (int r = r_min; r < r_max; ++r)
    for (std::size_t d = 0; d < p.cols(); ++d)
      if (p(static_cast<std::size_t>(r), d) > best.power) {
        best.power = p(static_cast<std::size_t>(r), d);
        best.range_bin = r;
        best.doppler_bin = static_cast<int>(d);
      }
  return best;
}

// Energy in a (2 h + 1)^2 neighbourhood of a cell (insensitive to where the peak falls between bins).
inline double peak_energy(const Array2<float>& p, const Peak& pk, int h = 3) {
  double e = 0;
  for (int r = pk.range_bin - h; r <= pk.range_bin + h; ++r)
    for (int d = pk.doppler_bin - h; d <= pk.doppler_bin + h; ++d)
      if (r >= 0 && r < static_cast<int>(p.rows()))
        e += p(static_cast<std::size_t>(r), static_cast<std::size_t>((d + static_cast<int>(p.cols())) % static_cast<int>(p.cols())));
  return e;
}

// Azimuth (rad) of the strongest direction in one range-Doppler cell, from a zero-padded FFT over the ULA:
// centred bin k maps to sin(az) = -(k - M/2) lambda / (M d) (docs/conventions.md).
inline double ula_azimuth(const RangeDopplerCube& rd, const RadarConfig& cfg, int range_bin, int doppler_bin, int m = 1024) {
  const UniformLine ula = cfg.azimuth_ula();
  std::vector<cfloat> x(static_cast<std::size_t>(m), cfloat(0, 0)), y(static_cast<std::size_t>(m));
  for (std::size_t i = 0; i < ula.channels.size(); ++i)
    x[i] = rd(static_cast<std::size_t>(ula.channels[i]), static_cast<std::size_t>(range_bin), static_cast<std::size_t>(doppler_bin));
  FftLayout lay;
  lay.n = m;
  lay.howmany = 1;
  lay.in_dist = m;
  lay.out_dist = m;
  fft_c2c(x.data(), y.data(), lay);
  int best = 0;
  for (int k = 0; k < m; ++k)
    if (std::norm(y[static_cast<std::size_t>(k)]) > std::norm(y[static_cast<std::size_t>(best)])) best = k;
  const int centred = (best + m / 2) % m;  // fftshift
  const double s = -(centred - m / 2) * cfg.wavelength_m() / (m * ula.spacing_m);
  return std::asin(std::max(-1.0, std::min(1.0, s)));
}

}  // namespace r2s2::test
