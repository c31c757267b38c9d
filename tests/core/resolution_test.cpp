#include "r2s2/core/constants.h"
#include "r2s2/core/resolution.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>

#include <unistd.h>

#include <nlohmann/json.hpp>

#include "r2s2/core/error.h"
#include "test_util.h"

namespace r2s2 {
namespace {

constexpr double kZ95 = 1.959963984540054;  // two-sided 95 % normal quantile
// Wilson bounds are a few double operations from the closed form: rounding only.
constexpr double kWilsonTol = 1e-12;
// Rayleigh limit of an N-element lambda/2 ULA near broadside: delta sin = 2/N, about 7.2 deg for N = 16.
// Coherent pairs with random relative phase need more than that to be resolved in 90% of trials (in-phase
// pairs merge), so the full-array figure must fall in [1, 2] Rayleigh widths.
constexpr double kCoherentPairMin = 1.0, kCoherentPairMax = 2.0;  // in Rayleigh widths
// Aperture scaling: 4 of 16 channels is a 4x shorter aperture. With 40 trials the 90 % crossing of each
// curve moves by roughly +-10 %, so their ratio by up to about +-20 %.
constexpr double kApertureRatioTol = 0.25;  // relative

double rayleigh_deg(int n) { return std::asin(2.0 / n) * 180 / kPi; }

ResolutionOptions quick_options() {
  ResolutionOptions o;
  o.snr_db = {30};
  o.trials = 40;
  o.min_separation_deg = 1.0;
  o.max_separation_deg = 60.0;
  o.coarse_step_deg = 4.0;
  o.precision_deg = 0.5;
  o.training_like = false;
  o.seed = 5;
  return o;
}

TEST(Resolution, WilsonIntervalMatchesClosedForms) {
  // k = 0: [0, z^2 / (n + z^2)]; k = n: [n / (n + z^2), 1]; k = n / 2: 1/2 -+ z / (2 sqrt(n + z^2)).
  const double z2 = kZ95 * kZ95;
  for (int n : {1, 10, 100, 1000}) {
    auto [lo0, hi0] = wilson_interval(0, n);
    EXPECT_NEAR(lo0, 0.0, kWilsonTol);
    EXPECT_NEAR(hi0, z2 / (n + z2), kWilsonTol);
    auto [lon, hin] = wilson_interval(n, n);
    EXPECT_NEAR(lon, n / (n + z2), kWilsonTol);
    EXPECT_NEAR(hin, 1.0, kWilsonTol);
  }
  for (int n : {2, 10, 100}) {
    auto [lo, hi] = wilson_interval(n / 2, n);
    EXPECT_NEAR(lo, 0.5 - kZ95 / (2 * std::sqrt(n + z2)), kWilsonTol) << n;
    EXPECT_NEAR(hi, 0.5 + kZ95 / (2 * std::sqrt(n + z2)), kWilsonTol) << n;
  }
  // The general formula at 90 of 100: centre (p + z^2/2n) / (1 + z^2/n), half-width
  // z / (1 + z^2/n) sqrt(p (1 - p) / n + z^2 / 4n^2).
  const double n = 100, p = 0.9, d = 1 + z2 / n, c = (p + z2 / (2 * n)) / d;
  const double h = kZ95 / d * std::sqrt(p * (1 - p) / n + z2 / (4 * n * n));
  auto [lo, hi] = wilson_interval(90, 100);
  EXPECT_NEAR(lo, c - h, kWilsonTol);
  EXPECT_NEAR(hi, c + h, kWilsonTol);
  EXPECT_NEAR(lo, 0.8256, 1e-4);  // the textbook 90/100 interval [0.8256, 0.9448]
  EXPECT_NEAR(hi, 0.9448, 1e-4);
  EXPECT_THROW(wilson_interval(1, 0), Error);
  EXPECT_THROW(wilson_interval(5, 4), Error);
}

TEST(Resolution, ThresholdSearchFindsTheCrossingOfAMonotoneRate) {
  // Logistic rate 1 / (1 + exp(-(s - 20) / 2)): its 0.9 crossing is 20 + 2 ln 9.
  const double crossing = 20 + 2 * std::log(9.0);
  int calls = 0;
  std::vector<double> asked;
  auto rate = [&](double s) {
    ++calls;
    asked.push_back(s);
    return 1 / (1 + std::exp(-(s - 20) / 2));
  };
  const double precision = 0.25;
  auto [lo, hi] = search_threshold(rate, 0.5, 70, 5, precision, 0.9);
  EXPECT_LT(lo, crossing);
  EXPECT_GE(hi, crossing);
  EXPECT_LE(hi - lo, precision + 1e-9);
  // The grid walked down from 70 to the first failure: 70, 65.5, ..., 25.5 pass and 20.5 fails (11 points,
  // the 4 below it are not scored), then 5 halvings of the 5-deg bracket.
  EXPECT_EQ(calls, 11 + 5);
  std::sort(asked.begin(), asked.end());
  EXPECT_EQ(std::adjacent_find(asked.begin(), asked.end()), asked.end()) << "a separation was scored twice";
  // A step rate: the threshold lands within the precision above the step.
  auto [slo, shi] = search_threshold([](double s) { return s >= 33.3 ? 1.0 : 0.0; }, 0.5, 70, 5, 0.1, 0.9);
  EXPECT_LT(slo, 33.3);
  EXPECT_GE(shi, 33.3);
  EXPECT_LE(shi - slo, 0.1 + 1e-9);
  // Everything passes: the sweep start; nothing passes: none.
  auto all = search_threshold([](double) { return 1.0; }, 0.5, 70, 5, 0.25, 0.9);
  EXPECT_EQ(all.first, -1.0);
  EXPECT_EQ(all.second, 0.5);
  int none_calls = 0;
  auto none = search_threshold([&](double) { return ++none_calls, 0.0; }, 0.5, 70, 5, 0.25, 0.9);
  EXPECT_EQ(none.first, 70.0);
  EXPECT_EQ(none.second, -1.0);
  EXPECT_EQ(none_calls, 1) << "a method failing at the sweep end costs one score";
  // A failing grid point above a passing one wins: the bracket is the last failure.
  auto dip = search_threshold([](double s) { return (s > 10 && s < 31) ? 0.0 : 1.0; }, 0.5, 70, 5, 0.25, 0.9);
  EXPECT_GE(dip.second, 31.0);
  EXPECT_LE(dip.second, 31.0 + 0.25);
  EXPECT_THROW(search_threshold(rate, 0.5, 70, 0, 0.25, 0.9), Error);
}

TEST(Resolution, FullArrayResolvesNearRayleighAndInputArrayAboutFourTimesWorse) {
  RadarConfig cfg = load_radar_config(test::preset("paper-16ch"));
  ResolutionSummary s = measure_angular_resolution(cfg, quick_options());
  ASSERT_EQ(s.methods.size(), 4u);
  ASSERT_EQ(s.conditions.size(), 1u);
  const auto& ms = s.conditions[0].min_separation_deg;
  const double full = ms[1], input = ms[0];
  EXPECT_GE(full / rayleigh_deg(16), kCoherentPairMin) << full;
  EXPECT_LE(full / rayleigh_deg(16), kCoherentPairMax) << full;
  ASSERT_GT(input, 0);
  EXPECT_NEAR(input / full, 4.0, 4.0 * kApertureRatioTol) << input << " vs " << full;
  // MUSIC at 30 dB on the 4 input channels beats the 4-channel FFT.
  EXPECT_GT(ms[3], 0);
  EXPECT_LT(ms[3], input);
  // Every point carries its Wilson interval, and the threshold is the upper end of a bracket of the
  // search's precision whose lower end fails.
  for (const auto& c : s.curves) {
    ASSERT_FALSE(c.points.empty());
    for (const auto& p : c.points) {
      auto [lo, hi] = wilson_interval(p.resolved, c.trials);
      EXPECT_EQ(p.ci95_low, lo);
      EXPECT_EQ(p.ci95_high, hi);
      EXPECT_LE(p.ci95_low, p.probability);
      EXPECT_GE(p.ci95_high, p.probability);
    }
    if (c.min_separation_deg > 0 && c.bracket_low_deg > 0) {
      EXPECT_LE(c.min_separation_deg - c.bracket_low_deg, quick_options().precision_deg + 1e-9) << c.method;
    }
  }
}

TEST(Resolution, BothConditionsInJsonWithDeviceErrorsAndDeterministicOverThreads) {
  RadarConfig cfg = load_radar_config(test::preset("paper-16ch"));
  ResolutionOptions o = quick_options();
  o.trials = 20;
  o.coarse_step_deg = 8;
  o.precision_deg = 1;
  o.training_like = true;
  const int nv = cfg.num_virtual_channels();
  for (int c = 0; c < nv; ++c) {
    o.device.channel_gains_db.push_back(0.5 * std::sin(1.7 * c));
    o.device.channel_phases_deg.push_back(8.0 * std::cos(2.3 * c));
  }
  o.device.source = "test";
  o.threads = 1;
  ResolutionSummary one = measure_angular_resolution(cfg, o);
  o.threads = 2;
  ResolutionSummary two = measure_angular_resolution(cfg, o);
  nlohmann::json a = nlohmann::json::parse(one.to_json()), b = nlohmann::json::parse(two.to_json());
  a.erase("seconds");
  b.erase("seconds");
  EXPECT_EQ(a, b) << "results depend on the thread count";
  ASSERT_TRUE(a["conditions"].contains("ideal"));
  ASSERT_TRUE(a["conditions"].contains("training_like"));
  for (const char* cond : {"ideal", "training_like"}) {
    const auto& c = a["conditions"][cond];
    for (const char* m : {"input_fft", "full_fft", "burg", "music"}) {
      ASSERT_TRUE(c["methods"].contains(m)) << cond << " " << m;
      const auto& curve = c["methods"][m]["curves"]["30"];
      EXPECT_EQ(curve["trials"], 20);
      EXPECT_EQ(curve["resolved_ci95"].size(), curve["separation_deg"].size());
    }
    EXPECT_TRUE(c["improvement_factor"].is_null());  // no model given
  }
  const auto& tl = a["conditions"]["training_like"];
  EXPECT_EQ(tl["weaker_target_db"], 6.0);
  EXPECT_EQ(tl["device_errors"]["channel_gains_db"].size(), static_cast<std::size_t>(nv));
  EXPECT_EQ(tl["device_errors"]["source"], "test");
  // The conditions are different experiments: some curve differs.
  EXPECT_NE(a["conditions"]["ideal"]["methods"]["full_fft"]["curves"],
            a["conditions"]["training_like"]["methods"]["full_fft"]["curves"]);
}

TEST(Resolution, ModelHookGetsWindowsOfInputChannelsOnly) {
  RadarConfig cfg = load_radar_config(test::preset("paper-16ch"));
  ResolutionOptions o = quick_options();
  o.trials = 16;
  o.training_like = true;  // off-bin Doppler: the window must follow the targets' cell
  o.velocity_fraction = 0.8;  // keeps the cell off the map's Doppler edges, where the window would clamp
  // A "model" that cannot see the label must only get zeros in the channels it fills; it leaves them zero,
  // so its array is the zero-filled input, whose spectrum is the input FFT's.
  bool saw_label = false, wrong_shape = false, echo_outside = false;
  ChannelCompleter zero_check;
  zero_check.range_bins = 16;
  zero_check.doppler_bins = 16;
  zero_check.complete = [&](std::vector<Array3<cfloat>>& cubes, const std::vector<bool>& known) {
    for (const auto& rd : cubes) {
      if (rd.dim(1) != 16 || rd.dim(2) != 16) wrong_shape = true;
      for (std::size_t c = 0; c < rd.dim(0); ++c)
        if (!known[c])
          for (std::size_t i = 0; i < rd.dim(1) * rd.dim(2); ++i)
            if (rd.plane(c)[i] != cfloat(0, 0)) saw_label = true;
      // The echo's peak lies inside the window, not on its border.
      const std::size_t c = 7;
      std::size_t best = 0;
      for (std::size_t i = 0; i < rd.dim(1) * rd.dim(2); ++i)
        if (std::norm(rd.plane(c)[i]) > std::norm(rd.plane(c)[best])) best = i;
      const std::size_t r = best / rd.dim(2), d = best % rd.dim(2);
      if (r == 0 || d == 0 || r + 1 == rd.dim(1) || d + 1 == rd.dim(2)) echo_outside = true;
    }
  };
  ResolutionSummary s = measure_angular_resolution(cfg, o, zero_check, "zeros");
  EXPECT_FALSE(saw_label);
  EXPECT_FALSE(wrong_shape);
  EXPECT_FALSE(echo_outside);
  EXPECT_EQ(s.methods.back(), "zeros");
  EXPECT_EQ(s.model_range_bins, 16);
  for (const auto& cond : s.conditions) {
    const ResolutionCurve* zeros = s.curve(cond.name, "zeros", 30);
    const ResolutionCurve* input = s.curve(cond.name, "input_fft", 30);
    ASSERT_TRUE(zeros && input);
    EXPECT_EQ(zeros->min_separation_deg, input->min_separation_deg) << cond.name;
    // The model is scored only where its threshold walk needs (the baselines on the whole grid): every
    // separation it was scored at is one the input FFT was scored at too, with the same count.
    ASSERT_FALSE(zeros->points.empty());
    EXPECT_LE(zeros->points.size(), input->points.size());
    for (const auto& p : zeros->points) {
      const auto it = std::find_if(input->points.begin(), input->points.end(),
                                   [&](const ResolutionPoint& q) { return q.separation_deg == p.separation_deg; });
      ASSERT_NE(it, input->points.end()) << p.separation_deg;
      EXPECT_EQ(p.resolved, it->resolved) << p.separation_deg;
    }
  }
}

TEST(Resolution, TrainingLikeWithEqualPowersAndNoVelocityMatchesIdeal) {
  // With the training-like condition's differences switched off (equal powers, a velocity within 1e-6 v_max,
  // an error-free array) the full array must resolve as in the ideal condition. It did not while the study
  // ran the TDM disambiguation on its one-element slot responses: a floating-point tie flipped a slot in
  // about a fifth of the trials (full FFT 20.8 deg against 11.0 deg, input FFT never at 90 %).
  RadarConfig cfg = load_radar_config(test::preset("paper-16ch"));
  ResolutionOptions o = quick_options();
  o.training_like = true;
  o.weaker_target_db = 0.0;
  o.velocity_fraction = 1e-6;
  const ResolutionSummary s = measure_angular_resolution(cfg, o);
  ASSERT_EQ(s.conditions.size(), 2u);
  for (int m : {0, 1}) {  // input_fft, full_fft
    const double ideal = s.conditions[0].min_separation_deg[m], like = s.conditions[1].min_separation_deg[m];
    ASSERT_GT(ideal, 0);
    ASSERT_GT(like, 0) << s.methods[m] << " not resolved in the training-like condition";
    // Different trial draws (each condition has its own stream): 40 trials move a 90 % threshold by about a
    // coarse step at most.
    EXPECT_NEAR(like, ideal, o.coarse_step_deg) << s.methods[m];
  }
}

TEST(Resolution, DeviceErrorsFromDatasetManifest) {
  RadarConfig cfg = load_radar_config(test::preset("paper-16ch"));
  const auto dir = std::filesystem::temp_directory_path() / ("r2s2_resolution_manifest_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  auto write = [&](const nlohmann::json& j) { std::ofstream(dir / "manifest.json") << j.dump(); };
  std::vector<double> gains(16), phases(16);
  for (int c = 0; c < 16; ++c) gains[c] = 0.1 * c, phases[c] = -2.0 * c;
  write({{"provenance", {{"kind", "simulation"}, {"device", {{"channel_gains_db", gains}, {"channel_phases_deg", phases}}}}}});
  DeviceErrors d = load_device_errors(dir.string(), cfg);
  EXPECT_EQ(d.channel_gains_db, gains);
  EXPECT_EQ(d.channel_phases_deg, phases);
  write({{"provenance", {{"kind", "simulation"}}}});
  d = load_device_errors(dir.string(), cfg);
  EXPECT_TRUE(d.channel_gains_db.empty() && d.channel_phases_deg.empty());
  EXPECT_NE(d.source.find("ideal array"), std::string::npos) << d.source;
  write({{"provenance", {{"device", {{"channel_gains_db", std::vector<double>(3, 0.0)}}}}}});
  try {
    load_device_errors(dir.string(), cfg);
    ADD_FAILURE() << "a wrong count was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("provenance.device.channel_gains_db"), std::string::npos) << e.what();
  }
  std::filesystem::remove_all(dir);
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
  o.coarse_step_deg = 0;
  EXPECT_THROW(measure_angular_resolution(cfg, o), Error);
  o = quick_options();
  o.reference_snr_db = 17;
  EXPECT_THROW(measure_angular_resolution(cfg, o), Error);
  o = quick_options();
  o.device.channel_gains_db = {1, 2, 3};
  EXPECT_THROW(measure_angular_resolution(cfg, o), Error);
  o = quick_options();
  o.weaker_target_db = -3;
  EXPECT_THROW(measure_angular_resolution(cfg, o), Error);
}

}  // namespace
}  // namespace r2s2
