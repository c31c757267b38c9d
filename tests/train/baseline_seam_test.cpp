// The train seam's baselines: the eval list and the radar's TDM slots reaching the TDM-aware baselines.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <vector>

#include "../core/test_util.h"
#include "core_seam.h"
#include "r2s2/core/error.h"
#include "r2s2/core/radar_config.h"

namespace r2s2::train {
namespace {

TEST(BaselineSeam, EvalListsEveryCoreBaseline) {
  const auto& names = detail::baseline_names();
  EXPECT_EQ(names, (std::vector<std::string>{"zero_fill", "linear", "cubic", "burg", "plane_wave"}));
}

// paper-16ch: Tx 0 feeds ULA channels 0..7 and Tx 1 channels 8..15, so an odd Doppler alias leaves a pi step
// between the halves. One cell holds such a stepped plane wave; the rest of the cube is empty (noise estimate
// 0, the cell passes the gate). Given the radar, plane_wave finds the step and fills the cell to float
// rounding (1e-5 covers the LS rounding bound, ~10 eps, at amplitude 1); without it the step is missed.
TEST(BaselineSeam, RadarTdmSlotsReachPlaneWave) {
  const RadarConfig radar = load_radar_config(test::preset("paper-16ch"));
  const int n = 16;
  Array3<cfloat> cube(n, 3, 4, cfloat(0, 0));
  std::vector<cfloat> truth(n);
  for (int c = 0; c < n; ++c) {
    const std::complex<double> v = std::polar(1.0, 0.7 * c + (c >= 8 ? 3.14159265358979323846 : 0.0));
    truth[static_cast<std::size_t>(c)] = cfloat(static_cast<float>(v.real()), static_cast<float>(v.imag()));
  }
  std::vector<bool> known(n, false);
  for (int c = 6; c <= 9; ++c) known[static_cast<std::size_t>(c)] = true;
  for (int c = 6; c <= 9; ++c) cube(c, 1, 2) = truth[static_cast<std::size_t>(c)];
  Array3<cfloat> blind = cube;
  detail::reconstruct_baseline(cube, known, "plane_wave", 1, radar);
  detail::reconstruct_baseline(blind, known, "plane_wave", 1);
  constexpr double kRoundingTolerance = 1e-5;
  double blind_worst = 0;
  for (int c = 0; c < n; ++c) {
    EXPECT_LE(std::abs(cube(c, 1, 2) - truth[static_cast<std::size_t>(c)]), kRoundingTolerance) << "channel " << c;
    const double blind_error = std::abs(blind(c, 1, 2) - truth[static_cast<std::size_t>(c)]);
    blind_worst = std::max(blind_worst, blind_error);
  }
  EXPECT_GT(blind_worst, 0.5);
  Array3<cfloat> wrong(8, 3, 4, cfloat(0, 0));
  EXPECT_THROW(detail::reconstruct_baseline(wrong, std::vector<bool>(8, true), "burg", 1, radar), Error);
}

}  // namespace
}  // namespace r2s2::train
