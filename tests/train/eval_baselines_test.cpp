// The baselines as r2s2 eval runs them: core's, with the TDM slots of the dataset's radar (set_tdm_slots), which
// the TDM-aware baselines need on a TDM MIMO array.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <vector>

#include "../core/test_util.h"
#include "r2s2/core/baselines.h"
#include "r2s2/core/error.h"
#include "r2s2/core/radar_config.h"

namespace r2s2::train {
namespace {

// paper-16ch: Tx 0 feeds ULA channels 0..7 and Tx 1 channels 8..15, so an odd Doppler alias leaves a pi step
// between the halves. One cell holds such a stepped plane wave; the rest of the cube is empty (noise estimate
// 0, the cell passes the gate). Given the radar, plane_wave finds the step and fills the cell to float
// rounding (1e-5 covers the LS rounding bound, ~10 eps, at amplitude 1); without it the step is missed.
TEST(EvalBaselines, RadarTdmSlotsReachPlaneWave) {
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
  ReconstructionOptions with_radar, without_radar;
  with_radar.threads = without_radar.threads = 1;
  set_tdm_slots(with_radar, radar);
  reconstruct_channels(cube, known, ReconstructionMethod::PlaneWave, with_radar);
  reconstruct_channels(blind, known, ReconstructionMethod::PlaneWave, without_radar);
  constexpr double kRoundingTolerance = 1e-5;
  double blind_worst = 0;
  for (int c = 0; c < n; ++c) {
    EXPECT_LE(std::abs(cube(c, 1, 2) - truth[static_cast<std::size_t>(c)]), kRoundingTolerance) << "channel " << c;
    const double blind_error = std::abs(blind(c, 1, 2) - truth[static_cast<std::size_t>(c)]);
    blind_worst = std::max(blind_worst, blind_error);
  }
  EXPECT_GT(blind_worst, 0.5);
  // The radar's slots fit its own ULA only: on a cube of another channel count they are an error.
  Array3<cfloat> wrong(8, 3, 4, cfloat(0, 0));
  EXPECT_THROW(reconstruct_channels(wrong, std::vector<bool>(8, true), ReconstructionMethod::Burg, with_radar), Error);
}

}  // namespace
}  // namespace r2s2::train
