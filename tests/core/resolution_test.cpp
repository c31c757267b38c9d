#include "r2s2/core/resolution.h"

#include <gtest/gtest.h>

#include <cmath>

#include <nlohmann/json.hpp>

#include "r2s2/core/error.h"
#include "test_util.h"

namespace r2s2 {
namespace {

// Rayleigh limit of an N-element lambda/2 ULA near broadside: delta sin = 2/N, about 7.2 deg for N = 16.
// Coherent pairs with random relative phase need more than that to be resolved in 90% of trials (in-phase
// pairs merge), so the full-array figure must fall in [1, 2] Rayleigh widths.
constexpr double kCoherentPairMin = 1.0, kCoherentPairMax = 2.0;  // in Rayleigh widths
// Aperture scaling: 4 of 16 channels is a 4x shorter aperture. With 1-deg steps and 12 trials per point the
// measured ratio scatters by roughly +-20%.
constexpr double kApertureRatioTol = 0.25;  // relative

ResolutionOptions quick_options() {
  ResolutionOptions o;
  o.snr_db = {30};
  o.trials = 12;
  o.min_separation_deg = 1.0;
  o.max_separation_deg = 60.0;
  o.step_deg = 1.0;
  o.seed = 5;
  return o;
}

TEST(Resolution, FullArrayResolvesNearRayleighAndInputArrayAboutFourTimesWorse) {
  RadarConfig cfg = load_radar_config(test::preset("paper-16ch"));
  ResolutionSummary s = measure_angular_resolution(cfg, quick_options());
  ASSERT_EQ(s.methods.size(), 4u);
  const double rayleigh16 = std::asin(2.0 / 16) * 180 / 3.14159265358979323846;
  const double full = s.min_separation_deg[1], input = s.min_separation_deg[0];
  EXPECT_GE(full / rayleigh16, kCoherentPairMin) << full;
  EXPECT_LE(full / rayleigh16, kCoherentPairMax) << full;
  ASSERT_GT(input, 0);
  EXPECT_NEAR(input / full, 4.0, 4.0 * kApertureRatioTol) << input << " vs " << full;
  // MUSIC at 30 dB on the 4 input channels beats the 4-channel FFT.
  EXPECT_GT(s.min_separation_deg[3], 0);
  EXPECT_LT(s.min_separation_deg[3], input);
  nlohmann::json j = nlohmann::json::parse(s.to_json());
  EXPECT_TRUE(j["methods"].contains("burg"));
  EXPECT_TRUE(j["improvement_factor"].is_null());  // no model given
}

TEST(Resolution, ModelHookSeesOnlyInputChannels) {
  RadarConfig cfg = load_radar_config(test::preset("paper-16ch"));
  ResolutionOptions o = quick_options();
  o.min_separation_deg = 4;
  o.max_separation_deg = 14;
  // A "model" that cannot see the label must only get zeros in the channels it fills.
  bool saw_label = false;
  ChannelCompleter zero_check = [&](std::vector<Array3<cfloat>>& cubes, const std::vector<bool>& known) {
    for (const auto& rd : cubes)
      for (std::size_t c = 0; c < rd.dim(0); ++c)
        if (!known[c])
          for (std::size_t i = 0; i < rd.dim(1) * rd.dim(2); ++i)
            if (rd.plane(c)[i] != cfloat(0, 0)) saw_label = true;
  };
  ResolutionSummary s = measure_angular_resolution(cfg, o, zero_check, "zeros");
  EXPECT_FALSE(saw_label);
  EXPECT_EQ(s.methods.back(), "zeros");
  // Zero-filled channels give the input array's resolution, so nothing in 4..14 deg resolves.
  EXPECT_LT(s.min_separation_deg[4], 0);
}

TEST(Resolution, BadOptionsAreErrors) {
  RadarConfig cfg = load_radar_config(test::preset("paper-16ch"));
  ResolutionOptions o = quick_options();
  o.input_channels = {1, 3};
  EXPECT_THROW(measure_angular_resolution(cfg, o), Error);
  o = quick_options();
  o.input_channels = {20};
  EXPECT_THROW(measure_angular_resolution(cfg, o), Error);
  o = quick_options();
  o.step_deg = 0;
  EXPECT_THROW(measure_angular_resolution(cfg, o), Error);
  o = quick_options();
  o.reference_snr_db = 17;
  EXPECT_THROW(measure_angular_resolution(cfg, o), Error);
}

}  // namespace
}  // namespace r2s2
