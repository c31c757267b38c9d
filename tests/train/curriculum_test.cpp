#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <complex>
#include <memory>

#include "r2s2/core/beamform.h"
#include "r2s2/core/constants.h"
#include "r2s2/core/error.h"
#include "r2s2/train/curriculum.h"
#include "r2s2/train/data.h"
#include "r2s2/train/trainer.h"
#include "train_test_util.h"

namespace r2s2::train {
namespace {

using test::superres;

// One wave, one cell, a fixed SNR: every draw is then a single plane wave whose position we can check.
CurriculumConfig single_wave(double snr_db) {
  CurriculumConfig c;
  c.epochs = 1;
  c.max_clusters = 1;
  c.max_waves = 1;
  c.snr_db_min = c.snr_db_max = snr_db;
  c.max_azimuth_deg = 40;
  return c;
}

// Peak cell of the cube (mean power over channels) as (range bin, Doppler bin).
std::pair<std::size_t, std::size_t> peak_cell(const RangeDopplerCube& rd, double* peak_power = nullptr) {
  std::size_t best = 0;
  double best_p = -1;
  for (std::size_t i = 0; i < rd.dim(1) * rd.dim(2); ++i) {
    double p = 0;
    for (std::size_t c = 0; c < rd.dim(0); ++c) p += std::norm(rd.plane(c)[i]);
    if (p > best_p) best_p = p, best = i;
  }
  if (peak_power) *peak_power = best_p / static_cast<double>(rd.dim(0));
  return {best / rd.dim(2), best % rd.dim(2)};
}

class CurriculumTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    radar_ = test::tiny_radar(64, 32);
    test::TinyDatasetSpec spec;
    spec.train_frames = 4;
    spec.val_frames = 2;
    dir_ = test::write_tiny_dataset(test::temp_dir("curriculum"), radar_, spec);
  }
  static RadarConfig radar_;
  static std::string dir_;
};
RadarConfig CurriculumTest::radar_;
std::string CurriculumTest::dir_;

TEST_F(CurriculumTest, ScenesAreSeededAndInsideTheirBounds) {
  CurriculumConfig c;
  c.max_azimuth_deg = 30;
  int seen_multi = 0;
  for (std::uint64_t seed = 1; seed <= 200; ++seed) {
    const AnalyticScene a = draw_analytic_scene(radar_, c, seed), b = draw_analytic_scene(radar_, c, seed);
    ASSERT_EQ(a.targets.size(), b.targets.size());
    for (std::size_t i = 0; i < a.targets.size(); ++i) EXPECT_EQ(a.targets[i].azimuth_rad, b.targets[i].azimuth_rad);
    ASSERT_GE(a.targets.size(), 1u);
    ASSERT_LE(a.targets.size(), static_cast<std::size_t>(c.max_clusters * c.max_waves));
    EXPECT_EQ(a.targets[0].amplitude, 1.0);  // the strongest wave carries the SNR
    EXPECT_GE(a.snr_db, c.snr_db_min);
    EXPECT_LE(a.snr_db, c.snr_db_max);
    for (const auto& t : a.targets) {
      EXPECT_LE(std::abs(t.azimuth_rad), 30 * kDeg);
      EXPECT_LE(t.amplitude, 1.0);
      EXPECT_GE(t.amplitude, std::pow(10.0, -c.weaker_db_max / 20.0));
      EXPECT_GT(t.range_m, 0.0);
      EXPECT_LT(t.range_m, radar_.max_range_m());
      EXPECT_LE(std::abs(t.velocity_mps), radar_.max_velocity_mps());
    }
    seen_multi += a.targets.size() > 1;
  }
  EXPECT_GT(seen_multi, 100);  // 1..4 cells of 1..3 waves: most frames hold more than one wave
  EXPECT_NE(draw_analytic_scene(radar_, c, 1).targets[0].range_m, draw_analytic_scene(radar_, c, 2).targets[0].range_m);
}

TEST_F(CurriculumTest, ClosePairsAndRegionsAreDrawnInsideTheirBounds) {
  CurriculumConfig c;
  c.max_azimuth_deg = 40;
  c.pair_fraction = 1.0;  // every location a close pair
  c.pair_min_separation_deg = 3;
  c.pair_max_separation_deg = 20;
  c.pair_weaker_db_max = 6;
  c.region_range_bins = 8;
  c.region_doppler_bins = 4;
  c.max_clusters = 6;
  double min_sep = 90, max_sep = 0;
  for (std::uint64_t seed = 1; seed <= 300; ++seed) {
    const AnalyticScene a = draw_analytic_scene(radar_, c, seed);
    ASSERT_EQ(a.targets.size() % 2, 0u);  // pairs only
    double r_lo = 1e9, r_hi = -1e9, v_lo = 1e9, v_hi = -1e9;
    for (std::size_t i = 0; i < a.targets.size(); i += 2) {
      const PointScatterer &p = a.targets[i], &q = a.targets[i + 1];
      EXPECT_EQ(p.range_m, q.range_m);
      EXPECT_EQ(p.velocity_mps, q.velocity_mps);
      const double sep = std::abs(p.azimuth_rad - q.azimuth_rad) * kRadToDeg;
      // Separations are drawn in [3, 20] deg; 1e-9 deg covers the rounding of centre +- sep / 2.
      constexpr double kDegRounding = 1e-9;
      EXPECT_GE(sep, 3 - kDegRounding);
      EXPECT_LE(sep, 20 + kDegRounding);
      min_sep = std::min(min_sep, sep), max_sep = std::max(max_sep, sep);
      EXPECT_LE(std::abs(p.azimuth_rad), 40 * kDeg + 1e-12);
      EXPECT_LE(std::abs(q.azimuth_rad), 40 * kDeg + 1e-12);
      const double below_db = 20 * std::log10(p.amplitude / q.amplitude);
      EXPECT_GE(below_db, -1e-9);
      EXPECT_LE(below_db, 6 + 1e-9);
      r_lo = std::min(r_lo, p.range_m), r_hi = std::max(r_hi, p.range_m);
      v_lo = std::min(v_lo, p.velocity_mps), v_hi = std::max(v_hi, p.velocity_mps);
    }
    EXPECT_EQ(a.targets[0].amplitude, 1.0);  // the first pair's first wave carries the SNR
    EXPECT_LE(r_hi - r_lo, 8 * radar_.range_resolution_m() + 1e-9);
    EXPECT_LE(v_hi - v_lo, 4 * radar_.velocity_resolution_mps() + 1e-9);
  }
  // 300 frames of 1..6 pairs cover the separation range.
  EXPECT_LT(min_sep, 4);
  EXPECT_GT(max_sep, 19);
  // Without pairs and regions the draws are those of a config without the keys.
  CurriculumConfig plain;
  plain.max_azimuth_deg = 40;
  CurriculumConfig keys_off = plain;
  keys_off.pair_min_separation_deg = 7;  // inert while pair_fraction is 0
  for (std::uint64_t seed : {5u, 6u})
    EXPECT_EQ(draw_analytic_scene(radar_, plain, seed).targets[0].azimuth_rad,
              draw_analytic_scene(radar_, keys_off, seed).targets[0].azimuth_rad);
}

TEST_F(CurriculumTest, AWaveLandsInItsRangeDopplerAndAngleBin) {
  FrameSource src(dir_, DataConfig{}, superres(), {});
  AnalyticFrames af;
  af.config = single_wave(40);
  const UniformLine ula = radar_.azimuth_ula();
  for (std::uint64_t seed : {3u, 17u, 101u}) {
    const PointScatterer t = draw_analytic_scene(radar_, af.config, seed).targets.at(0);
    const RangeDopplerCube rd = analytic_ula_range_doppler(src, af, seed);
    const auto [r, d] = peak_cell(rd);
    // Within one bin: off-bin targets split their power between two neighbouring bins.
    constexpr double kBinTol = 1.0;
    EXPECT_NEAR(static_cast<double>(r), t.range_m / radar_.range_resolution_m(), kBinTol) << seed;
    const double doppler_bin = radar_.waveform.chirp_loops_per_frame / 2 + t.velocity_mps / radar_.velocity_resolution_mps();
    EXPECT_NEAR(static_cast<double>(d), doppler_bin, kBinTol) << seed;
    // The TDM-disambiguated ULA snapshot points at the wave's azimuth.
    std::vector<cfloat> cell(radar_.num_virtual_channels(), cfloat(0, 0));
    for (std::size_t c = 0; c < ula.channels.size(); ++c) cell[ula.channels[c]] = rd(c, r, d);
    const std::vector<double> az = estimate_azimuths(cell, radar_, BeamformerKind::Fft, BeamformOptions{});
    ASSERT_FALSE(az.empty());
    // 40 dB on 16 lambda/2 elements: the interpolated FFT peak is far inside a degree of the truth.
    constexpr double kAngleTolDeg = 1.0;
    EXPECT_NEAR(az[0] * kRadToDeg, t.azimuth_rad * kRadToDeg, kAngleTolDeg) << seed;
  }
}

TEST_F(CurriculumTest, NoiseStandsAtTheDrawnSnr) {
  FrameSource src(dir_, DataConfig{}, superres(), {});
  for (double snr : {10.0, 25.0}) {
    AnalyticFrames af;
    af.config = single_wave(snr);
    double sum_db = 0;
    const int frames = 8;
    for (int k = 0; k < frames; ++k) {
      const RangeDopplerCube rd = analytic_ula_range_doppler(src, af, 1000 + k);
      double peak = 0;
      peak_cell(rd, &peak);
      // Noise: median cell power / ln 2 (median of an exponential variable), robust to the wave's cells.
      std::vector<double> p;
      for (std::size_t c = 0; c < rd.dim(0); ++c)
        for (std::size_t i = 0; i < rd.dim(1) * rd.dim(2); ++i) p.push_back(std::norm(rd.plane(c)[i]));
      std::nth_element(p.begin(), p.begin() + p.size() / 2, p.end());
      sum_db += 10 * std::log10(peak / (p[p.size() / 2] / kLn2));
    }
    // Mean over 8 frames of a peak that itself holds noise: within 1.5 dB at 10 dB SNR and above.
    constexpr double kSnrTolDb = 1.5;
    EXPECT_NEAR(sum_db / frames, snr, kSnrTolDb);
  }
}

TEST_F(CurriculumTest, DeviceErrorsReachTheEchoes) {
  FrameSource src(dir_, DataConfig{}, superres(), {});
  AnalyticFrames ideal, faulty;
  ideal.config = faulty.config = single_wave(120);  // noise 120 dB down: the ratio is the device error alone
  const int n = radar_.num_virtual_channels();
  for (int ch = 0; ch < n; ++ch) {
    faulty.device.channel_gains_db.push_back(0.25 * (ch % 5) - 0.5);
    faulty.device.channel_phases_deg.push_back(7.0 * ch - 40.0);
  }
  const RangeDopplerCube a = analytic_ula_range_doppler(src, ideal, 5), b = analytic_ula_range_doppler(src, faulty, 5);
  const auto [r, d] = peak_cell(a);
  const UniformLine ula = radar_.azimuth_ula();
  for (std::size_t c = 0; c < ula.channels.size(); ++c) {
    const int ch = ula.channels[c];
    const std::complex<double> ratio = std::complex<double>(b(c, r, d)) / std::complex<double>(a(c, r, d));
    constexpr double kDbTol = 1e-3, kDegTol = 1e-2;  // float32 processing of a noise-free echo
    EXPECT_NEAR(20 * std::log10(std::abs(ratio)), faulty.device.channel_gains_db[ch], kDbTol) << c;
    double dphi = std::arg(ratio) * kRadToDeg - faulty.device.channel_phases_deg[ch];
    dphi = std::remainder(dphi, 360.0);
    EXPECT_NEAR(dphi, 0.0, kDegTol) << c;
  }
}

TEST_F(CurriculumTest, LoaderServesAnalyticSamples) {
  const Partition p = superres();
  FrameSource src(dir_, DataConfig{}, p, {});
  AnalyticFrames af;
  af.config.epochs = 1;
  LoadItem item{0, 9, 0, 0, 0};
  item.frame = -1;
  item.analytic_seed = 77;
  BatchLoader loader(src, {{item}}, 1, 1, {}, &af);
  Batch b;
  ASSERT_TRUE(loader.next(b));
  const RangeDopplerCube want = analytic_ula_range_doppler(src, af, 77);
  const double s = normalization_divisor(want, p.known_mask(9), {});
  EXPECT_EQ(b.frames[0], -1);
  EXPECT_DOUBLE_EQ(b.scale[0], s);
  const std::size_t plane = want.dim(1) * want.dim(2);
  for (int c = 0; c < 16; ++c)
    for (std::size_t i = 0; i < plane; ++i)
      ASSERT_EQ(b.data[c * 2 * plane + i], static_cast<float>(want.plane(c)[i].real() * static_cast<float>(1.0 / s)));
  // Without a curriculum an analytic item is refused before anything runs.
  EXPECT_THROW(BatchLoader(src, {{item}}, 1, 1), Error);
}

TEST_F(CurriculumTest, ConfigIsStrictAndWrittenOnlyWhenOn) {
  const TrainConfig off = train_config_from_json("{}", "t");
  EXPECT_EQ(train_config_to_json(off).find("curriculum"), std::string::npos);
  const TrainConfig on = train_config_from_json(R"({"epochs": 4, "curriculum": {"epochs": 2, "max_waves": 2}})", "t");
  EXPECT_EQ(on.curriculum.epochs, 2);
  EXPECT_EQ(train_config_to_json(train_config_from_json(train_config_to_json(on), "rt")), train_config_to_json(on));
  // The pair, region and mix keys are written only when used, so older curriculum configs keep their text.
  EXPECT_EQ(train_config_to_json(on).find("pair_fraction"), std::string::npos);
  const TrainConfig pairs = train_config_from_json(
      R"({"epochs": 4, "curriculum": {"epochs": 2, "pair_fraction": 0.5, "mix_fraction": 0.25, "region_range_bins": 32}})", "t");
  EXPECT_EQ(train_config_to_json(train_config_from_json(train_config_to_json(pairs), "rt")), train_config_to_json(pairs));
  EXPECT_NE(train_config_to_json(pairs).find("\"pair_fraction\": 0.5"), std::string::npos);
  EXPECT_NE(train_config_to_json(pairs).find("\"mix_fraction\": 0.25"), std::string::npos);
  // mix_fraction alone turns the curriculum on (analytic samples inside dataset epochs).
  const TrainConfig mix = train_config_from_json(R"({"curriculum": {"mix_fraction": 0.3}})", "t");
  EXPECT_TRUE(mix.curriculum.on());
  EXPECT_NE(train_config_to_json(mix).find("curriculum"), std::string::npos);
  for (const char* bad : {R"({"epochs": 2, "curriculum": {"epochs": 3}})", R"({"curriculum": {"epoch": 1}})",
                          R"({"curriculum": {"snr_db_min": 30, "snr_db_max": 10}})", R"({"curriculum": {"max_waves": 0}})",
                          R"({"curriculum": {"pair_fraction": 1.5}})", R"({"curriculum": {"mix_fraction": -0.1}})",
                          R"({"curriculum": {"pair_min_separation_deg": 10, "pair_max_separation_deg": 5}})",
                          R"({"curriculum": {"region_range_bins": -1}})"}) {
    try {
      train_config_from_json(bad, "cfg.json");
      ADD_FAILURE() << "accepted: " << bad;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("curriculum"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("cfg.json"), std::string::npos) << e.what();
    }
  }
}

TEST_F(CurriculumTest, DeviceFromGivesTheAnalyticFramesAnotherDatasetsErrors) {
  // A second dataset, the same frames' spec, with device errors in its manifest (as a fitted simulation has).
  test::TinyDatasetSpec spec;
  spec.train_frames = 4;
  spec.val_frames = 2;
  nlohmann::json gains = nlohmann::json::array(), phases = nlohmann::json::array();
  for (int ch = 0; ch < radar_.num_virtual_channels(); ++ch) gains.push_back(1.5 * (ch % 3) - 1.5), phases.push_back(20.0 * ch - 60.0);
  spec.provenance_json = nlohmann::json{{"kind", "analytic-test"},
                                        {"device", {{"channel_gains_db", gains}, {"channel_phases_deg", phases}}}}.dump();
  const std::string faulty = test::write_tiny_dataset(test::temp_dir("curriculum_faulty"), radar_, spec);
  TrainConfig c = test::tiny_train_config(5, 1);
  c.curriculum.epochs = 1;  // every training sample analytic, so the datasets' own frames do not enter the loss
  auto first_epoch_loss = [&](const std::string& data, const std::string& device_from, const std::string& name) {
    TrainOptions o;
    o.dataset_dir = data;
    o.out_dir = test::temp_dir(name);
    o.config = c;
    o.config.curriculum.device_from = device_from;
    o.quiet = true;
    return train_model(o).epochs.at(0).train_loss;
  };
  const double borrowed = first_epoch_loss(dir_, faulty, "dev_from");
  EXPECT_EQ(borrowed, first_epoch_loss(faulty, "", "dev_own"));     // the same errors as training on that dataset
  EXPECT_NE(borrowed, first_epoch_loss(dir_, "", "dev_ideal"));     // and not the training dataset's (none)
  try {
    first_epoch_loss(dir_, dir_ + "/no_such_dataset", "dev_missing");
    ADD_FAILURE() << "a device_from without a manifest was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no_such_dataset/manifest.json"), std::string::npos) << e.what();
  }
  const TrainConfig rt = train_config_from_json(R"({"curriculum": {"mix_fraction": 0.5, "device_from": "sim"}})", "t");
  EXPECT_EQ(rt.curriculum.device_from, "sim");
  EXPECT_EQ(train_config_to_json(train_config_from_json(train_config_to_json(rt), "rt")), train_config_to_json(rt));
  EXPECT_THROW(train_config_from_json(R"({"curriculum": {"epochs": 1, "device_errors": false, "device_from": "sim"}})", "t"), Error);
}

TEST_F(CurriculumTest, CropSizedFramesAreOneCropOfTheSameArray) {
  const RadarConfig small = crop_sized_radar(radar_, 16, 8);
  EXPECT_EQ(small.range_bins(), 16);
  EXPECT_EQ(small.waveform.chirp_loops_per_frame, 8);
  // Only the number of samples and loops changes: array, timing and so every angle and phase are the dataset's.
  EXPECT_EQ(small.num_virtual_channels(), radar_.num_virtual_channels());
  EXPECT_EQ(small.loop_period_s(), radar_.loop_period_s());
  EXPECT_EQ(small.max_range_m(), radar_.max_range_m());
  EXPECT_EQ(small.azimuth_ula().spacing_m, radar_.azimuth_ula().spacing_m);

  DataConfig data;
  data.crop_range_bins = 16;
  data.crop_doppler_bins = 8;
  FrameSource src(dir_, data, superres(), {});
  AnalyticFrames af;
  af.config = single_wave(40);
  af.config.crop_sized_frames = true;
  af.radar = std::make_shared<const RadarConfig>(small);
  af.processor = std::make_shared<const RangeDopplerProcessor>(small, range_doppler_options(data));
  const UniformLine ula = small.azimuth_ula();
  for (std::uint64_t seed : {4u, 9u}) {
    const PointScatterer t = draw_analytic_scene(small, af.config, seed).targets.at(0);
    const RangeDopplerCube rd = analytic_ula_range_doppler(src, af, seed);
    ASSERT_EQ(rd.dim(1), 16u);
    ASSERT_EQ(rd.dim(2), 8u);
    const auto [r, d] = peak_cell(rd);
    constexpr double kBinTol = 1.0;  // off-bin targets split their power between two bins
    EXPECT_NEAR(static_cast<double>(r), t.range_m / small.range_resolution_m(), kBinTol) << seed;
    std::vector<cfloat> cell(small.num_virtual_channels(), cfloat(0, 0));
    for (std::size_t c = 0; c < ula.channels.size(); ++c) cell[ula.channels[c]] = rd(c, r, d);
    const std::vector<double> az = estimate_azimuths(cell, small, BeamformerKind::Fft, BeamformOptions{});
    ASSERT_FALSE(az.empty());
    constexpr double kAngleTolDeg = 1.0;  // 40 dB on 16 lambda/2 elements, as in the full-size frame
    EXPECT_NEAR(az[0] * kRadToDeg, t.azimuth_rad * kRadToDeg, kAngleTolDeg) << seed;
  }
  // They need crops to be sized by.
  const std::string msg = [] {
    try {
      train_config_from_json(R"({"curriculum": {"epochs": 1, "crop_sized_frames": true}})", "cfg.json");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  }();
  EXPECT_NE(msg.find("crop_sized_frames"), std::string::npos) << msg;
  EXPECT_NE(msg.find("cfg.json"), std::string::npos) << msg;
}

TEST_F(CurriculumTest, RestartLrStartsTheDatasetEpochsAtLrStart) {
  TrainConfig c = test::tiny_train_config(4, 4);
  c.curriculum.epochs = 2;
  c.curriculum.restart_lr = true;
  c.batch_size = 2;  // two steps per epoch on the 4 training frames
  c.data.crop_range_bins = 16;
  c.data.crop_doppler_bins = 8;
  c.curriculum.crop_sized_frames = true;
  TrainOptions o;
  o.dataset_dir = dir_;
  o.out_dir = test::temp_dir("restart_lr");
  o.config = c;
  o.quiet = true;
  const TrainSummary s = train_model(o);
  const std::size_t steps = s.step_losses.size(), per_epoch = steps / 4;
  ASSERT_EQ(steps % 4, 0u);
  ASSERT_GE(per_epoch, 2u);
  const auto lr = [&](std::size_t i) { return s.step_losses[i].back(); };
  EXPECT_DOUBLE_EQ(lr(0), c.optimizer.lr_start);
  EXPECT_DOUBLE_EQ(lr(2 * per_epoch - 1), c.optimizer.lr_end);  // the analytic schedule ends at lr_end...
  EXPECT_DOUBLE_EQ(lr(2 * per_epoch), c.optimizer.lr_start);    // ...and the dataset epochs start afresh
  EXPECT_DOUBLE_EQ(lr(steps - 1), c.optimizer.lr_end);
  for (const auto& e : s.epochs) EXPECT_TRUE(std::isfinite(e.train_loss));
}

TEST_F(CurriculumTest, ARunWithACurriculumTrainsAndResumesExactly) {
  TrainConfig c = test::tiny_train_config(3, 3);
  c.curriculum.epochs = 1;
  c.curriculum.pair_fraction = 0.5;
  c.curriculum.mix_fraction = 0.5;  // epochs 2-3: about half the samples analytic, seeded
  c.data.prefetch_batches = 2;
  auto opts = [&](const std::string& name) {
    TrainOptions o;
    o.dataset_dir = dir_;
    o.out_dir = test::temp_dir(name);
    o.config = c;
    o.quiet = true;
    return o;
  };
  const TrainSummary full = train_model(opts("cur_full"));
  TrainOptions part = opts("cur_part");
  part.stop_after_epoch = 1;
  train_model(part);
  part.stop_after_epoch = 0;
  part.resume = true;
  const TrainSummary resumed = train_model(part);
  ASSERT_EQ(full.epochs.size(), 3u);
  ASSERT_EQ(resumed.epochs.size(), 3u);
  for (int e = 0; e < 3; ++e) {
    EXPECT_TRUE(std::isfinite(full.epochs[e].train_loss));
    EXPECT_EQ(full.epochs[e].train_loss, resumed.epochs[e].train_loss) << e;  // seeded analytic frames
  }
  // The mixed epochs differ from the same run without mixing (the analytic samples are really served).
  c.curriculum.mix_fraction = 0;
  const TrainSummary unmixed = train_model(opts("cur_unmixed"));
  EXPECT_EQ(unmixed.epochs[0].train_loss, full.epochs[0].train_loss);
  EXPECT_NE(unmixed.epochs[1].train_loss, full.epochs[1].train_loss);
}

}  // namespace
}  // namespace r2s2::train
