// The explicit per-channel gains of HardwareOptions, and fit_hardware() recovering known hardware from
// frames made with it: analytic point-target cubes (test_util.h) through apply_hardware().
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <cstdlib>

#include "core/test_util.h"
#include "r2s2/core/capture.h"
#include "r2s2/core/dataset.h"
#include "r2s2/core/error.h"
#include "r2s2/core/io_util.h"
#include "r2s2/core/ti_import.h"
#include "r2s2/sim/hardware_fit.h"
#include "r2s2/sim/sim_options.h"
#include "r2s2/sim/synthesis.h"
#include "sim/sim_test_util.h"

namespace r2s2::test {
namespace {

using sim::apply_hardware;
using sim::HardwareOptions;

HardwareOptions ideal_receiver() {
  HardwareOptions h;
  h.thermal_noise = false;
  h.phase_noise = false;
  h.quantisation = false;
  h.leakage = false;
  return h;
}

std::vector<double> ramp(std::size_t n, double start, double step) {
  std::vector<double> v(n);
  for (std::size_t i = 0; i < n; ++i) v[i] = start + step * static_cast<double>(i);
  return v;
}

void subtract_mean(std::vector<double>& v) {
  double mean = 0;
  for (double x : v) mean += x / static_cast<double>(v.size());
  for (double& x : v) x -= mean;
}

// Frames 0..n-1 of one group, as a dataset in `dir`.
void save_frames(const std::string& dir, const RadarConfig& radar, const std::vector<AdcCube>& cubes) {
  DatasetManifest m;
  m.radar = radar;
  m.provenance_json = R"({"kind": "analytic-test"})";
  for (std::size_t i = 0; i < cubes.size(); ++i) {
    write_dataset_frame(dir, radar, static_cast<int>(i), cubes[i]);
    DatasetFrame f;
    f.index = static_cast<int>(i);
    f.group = "g";
    m.frames.push_back(f);
  }
  save_dataset_manifest(dir, m);
}

// The fitted per-channel leakage against the truth (gains zero mean in dB, phases relative to channel 0):
// read off the same tone fit as the length, to noise 30+ dB under the tone.
void expect_leakage_channels(const sim::HardwareFitSummary& s, const HardwareOptions& truth) {
  constexpr double kGainTolDb = 0.1, kPhaseTolDeg = 1.0;
  ASSERT_EQ(s.leakage_gains_db.size(), truth.leakage_gains_db.size());
  ASSERT_EQ(s.leakage_phases_deg.size(), truth.leakage_phases_deg.size());
  for (std::size_t c = 0; c < s.leakage_gains_db.size(); ++c) {
    EXPECT_NEAR(s.leakage_gains_db[c], truth.leakage_gains_db[c], kGainTolDb) << "channel " << c;
    EXPECT_NEAR(std::remainder(s.leakage_phases_deg[c] - (truth.leakage_phases_deg[c] - truth.leakage_phases_deg[0]), 360.0),
                0.0, kPhaseTolDeg)
        << "channel " << c;
  }
}

TEST(HardwareChannels, ExplicitGainsAndPhasesScaleEachChannel) {
  const RadarConfig radar = load_radar_config(preset("awr1843-usrr"));
  const std::size_t C = static_cast<std::size_t>(radar.num_virtual_channels());
  AdcCube clean = empty_cube(radar);
  PointTarget t;
  t.amplitude = 1e-3;
  t.azimuth_rad = 0.2;
  add_point_target(clean, radar, t);
  HardwareOptions h = ideal_receiver();
  h.channel_gains_db = ramp(C, -1.0, 0.25);
  h.channel_phases_deg = ramp(C, 10.0, -7.0);
  AdcCube out = clean;
  apply_hardware(out, radar, h, 1, 2);
  const double counts_per_volt = std::pow(10.0, radar.hardware.receiver_gain_db / 20.0) /
                                 (radar.hardware.adc_full_scale_v / std::pow(2.0, radar.hardware.adc_bits - 1));
  // float32 cubes: the ratio of two single-precision samples is good to a few ulps of its size.
  constexpr double kRelTol = 1e-5;
  for (std::size_t c = 0; c < C; ++c) {
    const std::complex<double> expected =
        std::polar(std::pow(10.0, h.channel_gains_db[c] / 20.0), h.channel_phases_deg[c] * kDeg) * counts_per_volt;
    const std::complex<double> ratio = std::complex<double>(out(c, 3, 17)) / std::complex<double>(clean(c, 3, 17));
    EXPECT_NEAR(std::abs(ratio / expected - 1.0), 0.0, kRelTol) << "channel " << c;
  }
  h.channel_gains_db.pop_back();
  EXPECT_THROW(apply_hardware(out, radar, h, 1, 2), Error);
}

TEST(HardwareChannels, ExplicitLeakageGainsAndPhasesSetEachChannelsCouplingTone) {
  const RadarConfig radar = load_radar_config(preset("awr1843-usrr"));
  const std::size_t C = static_cast<std::size_t>(radar.num_virtual_channels());
  HardwareOptions h = ideal_receiver();
  h.leakage = true;
  h.leakage_gains_db = ramp(C, -3.0, 0.5);
  h.leakage_phases_deg = ramp(C, 20.0, 31.0);
  AdcCube out = empty_cube(radar);
  apply_hardware(out, radar, h, 1, 2);
  // Nothing but the tone: each channel's samples are the same tone times its own gain and phase, so every
  // sample's ratio to channel 0's is that ratio exactly (float32 samples: a few ulps).
  constexpr double kRelTol = 1e-5;
  for (std::size_t c = 1; c < C; ++c) {
    const std::complex<double> expected =
        std::polar(std::pow(10.0, (h.leakage_gains_db[c] - h.leakage_gains_db[0]) / 20.0),
                   (h.leakage_phases_deg[c] - h.leakage_phases_deg[0]) * kDeg);
    for (std::size_t n : {0u, 100u, 511u}) {
      const std::complex<double> ratio = std::complex<double>(out(c, 5, n)) / std::complex<double>(out(0, 5, n));
      EXPECT_NEAR(std::abs(ratio / expected - 1.0), 0.0, kRelTol) << "channel " << c << " sample " << n;
    }
  }
  h.leakage_phases_deg.pop_back();
  EXPECT_THROW(apply_hardware(out, radar, h, 1, 2), Error);
}

TEST(HardwareChannels, SimOptionsJsonReadsAndWritesTheLists) {
  const std::string text = R"({"scene_hardware": false, "hardware": {"channel_gains_db": [0.5, -0.5],
                               "channel_phases_deg": [0, 30]}})";
  const sim::SimOptions o = sim::sim_options_from_json(text, "inline");
  EXPECT_EQ(o.hardware.channel_gains_db, (std::vector<double>{0.5, -0.5}));
  EXPECT_EQ(o.hardware.channel_phases_deg, (std::vector<double>{0.0, 30.0}));
  const sim::SimOptions back = sim::sim_options_from_json(sim::sim_options_to_json(o), "round trip");
  EXPECT_EQ(back.hardware.channel_gains_db, o.hardware.channel_gains_db);
  EXPECT_EQ(back.hardware.channel_phases_deg, o.hardware.channel_phases_deg);
  EXPECT_FALSE(back.scene_hardware);
  EXPECT_THROW(sim::sim_options_from_json(R"({"hardware": {"channel_gains_db": 1}})", "inline"), Error);
  EXPECT_THROW(sim::sim_options_from_json(R"({"hardware": {"channel_gains_db": ["a"]}})", "inline"), Error);
  EXPECT_THROW(sim::sim_options_from_json(R"({"hardware": {"channel_gain_db": [1]}})", "inline"), Error);
  const sim::SimOptions leak =
      sim::sim_options_from_json(R"({"hardware": {"leakage_gains_db": [1, -1], "leakage_phases_deg": [0, 90]}})", "inline");
  EXPECT_EQ(leak.hardware.leakage_gains_db, (std::vector<double>{1.0, -1.0}));
  const sim::SimOptions leak_back = sim::sim_options_from_json(sim::sim_options_to_json(leak), "round trip");
  EXPECT_EQ(leak_back.hardware.leakage_phases_deg, (std::vector<double>{0.0, 90.0}));
  EXPECT_THROW(sim::sim_options_from_json(R"({"hardware": {"leakage_gains_db": "x"}})", "inline"), Error);
}

// Frames of static and moving point targets through the hardware model with known parameters; the fit
// must find them again and its options must reproduce them.
class HardwareFit : public ::testing::Test {
 protected:
  static constexpr int kFrames = 4;
  static constexpr double kNoiseFigureDb = 18.0;
  static constexpr double kLeakageDb = -20.0;
  // Puts the coupling tone 1.54 range bins out (the recording's leakage peaks between bins 1 and 2).
  static constexpr double kLeakageLengthM = 0.2;

  void SetUp() override {
    radar_ = load_radar_config(preset("awr1843-usrr"));
    const std::size_t C = static_cast<std::size_t>(radar_.num_virtual_channels());
    truth_ = ideal_receiver();
    truth_.thermal_noise = true;
    truth_.noise_figure_db = kNoiseFigureDb;
    truth_.quantisation = true;
    truth_.leakage = true;
    truth_.tx_rx_leakage_db = kLeakageDb;
    truth_.leakage_length_m = kLeakageLengthM;
    // Tx-like phase steps and an Rx ripple: no linear ramp across the array (which the fit cannot see).
    for (std::size_t c = 0; c < C; ++c) {
      const double tx = static_cast<double>(c / 4), rx = static_cast<double>(c % 4);
      truth_.channel_gains_db.push_back(0.8 * std::cos(1.3 * static_cast<double>(c)));
      truth_.channel_phases_deg.push_back(25.0 * tx * tx - 12.0 * ((rx == 3) ? 1.0 : 0.0));
      // Leakage of each Tx-Rx pair: its own gain (zero mean in dB) and phase (channel 0 at zero).
      truth_.leakage_gains_db.push_back(4.0 * std::sin(0.9 * static_cast<double>(c)));
      truth_.leakage_phases_deg.push_back(std::remainder(47.0 * static_cast<double>(c * c), 360.0));
    }
    subtract_mean(truth_.leakage_gains_db);
    std::vector<AdcCube> cubes;
    const double sigma = sim::thermal_noise_sigma_v(radar_, kNoiseFigureDb);
    for (int i = 0; i < kFrames; ++i) {
      AdcCube cube = empty_cube(radar_);
      const double az[] = {-0.35, 0.05, 0.4};
      for (int k = 0; k < 3; ++k) {  // static reflectors, 40-50 dB above the noise per sample
        PointTarget t;
        t.range_m = 3.0 + 4.0 * k + 0.3 * i;
        t.azimuth_rad = az[k] + 0.02 * i;
        t.amplitude = sigma * (150.0 + 60.0 * k);
        t.phase_rad = 1.1 * k + 0.7 * i;
        add_point_target(cube, radar_, t);
      }
      PointTarget mover;
      mover.range_m = 20.0 - i;
      mover.velocity_mps = 2.0;
      mover.amplitude = sigma * 100.0;
      add_point_target(cube, radar_, mover);
      apply_hardware(cube, radar_, truth_, 100 + static_cast<std::uint64_t>(i), 7);
      cubes.push_back(cube);
    }
    save_frames(dir_.path(), radar_, cubes);
  }
  ScratchDir dir_{"hardware_fit"};
  RadarConfig radar_;
  HardwareOptions truth_;
};

TEST_F(HardwareFit, RecoversNoiseLeakageAndChannelErrors) {
  sim::HardwareFitOptions o;
  o.threads = 1;
  const sim::HardwareFitSummary s = sim::fit_hardware(dir_.path(), radar_, o);
  EXPECT_EQ(s.frames, kFrames);
  // The median of ~300 exponential cells per range bin over ~500 bins: a few hundredths of a dB; target
  // sidelobes and quantisation (LSB^2/12, 0.1% of the noise power here) add less.
  constexpr double kNoiseFigureTolDb = 0.15;
  EXPECT_NEAR(s.noise_figure_db, kNoiseFigureDb, kNoiseFigureTolDb);
  // The leakage tone, fitted to the four frames' coherent mean over near range bins -3..6: the noise there
  // is 30+ dB under the tone; the grid of 0.01 bin is 1.3 mm of path, so 2 mm.
  constexpr double kLeakageTolDb = 0.1, kLeakageLengthTolM = 0.002;
  EXPECT_NEAR(s.tx_rx_leakage_db, kLeakageDb, kLeakageTolDb);
  EXPECT_GT(s.leakage_over_noise_db, 10.0);
  EXPECT_NEAR(s.leakage_length_m, kLeakageLengthM, kLeakageLengthTolM);
  EXPECT_LT(s.leakage_fit_residual, 0.01);
  expect_leakage_channels(s, truth_);
  EXPECT_EQ(s.options.hardware.leakage_gains_db, s.leakage_gains_db);
  EXPECT_EQ(s.options.hardware.leakage_length_m, s.leakage_length_m);
  // Channel errors: 12 static cells at 40+ dB SNR; residual target overlap (sidelobes of the other
  // reflectors, the TX2 channels' elevation offset at zero elevation is nil) bounds the error.
  constexpr double kGainTolDb = 0.1, kPhaseTolDeg = 1.0;
  ASSERT_EQ(s.channel_gains_db.size(), truth_.channel_gains_db.size());
  double mean_true = 0;
  for (double g : truth_.channel_gains_db) mean_true += g;
  mean_true /= static_cast<double>(truth_.channel_gains_db.size());
  // Compare phases after removing the best-fit linear ramp over x (not identifiable) and the offset.
  const auto va = radar_.virtual_array();
  std::vector<double> diff, x;
  for (std::size_t c = 0; c < s.channel_phases_deg.size(); ++c) {
    EXPECT_NEAR(s.channel_gains_db[c], truth_.channel_gains_db[c] - mean_true, kGainTolDb) << "channel " << c;
    double d = s.channel_phases_deg[c] - (truth_.channel_phases_deg[c] - truth_.channel_phases_deg[0]);
    d = std::remainder(d, 360.0);
    diff.push_back(d);
    x.push_back(va[c].position_m[0]);
  }
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  const double n = static_cast<double>(x.size());
  for (std::size_t c = 0; c < x.size(); ++c) sx += x[c], sy += diff[c], sxx += x[c] * x[c], sxy += x[c] * diff[c];
  const double slope = (n * sxy - sx * sy) / (n * sxx - sx * sx), offset = (sy - slope * sx) / n;
  for (std::size_t c = 0; c < x.size(); ++c)
    EXPECT_NEAR(diff[c] - (offset + slope * x[c]), 0.0, kPhaseTolDeg) << "channel " << c;
}

TEST(HardwareFitLeakage, RealSamplingFitsTheToneAndItsImage) {
  // A real-sampled radar: a real tone near zero range overlaps its negative-frequency image in the first bins.
  const RadarConfig radar = load_radar_config(preset("paper-16ch"));
  const std::size_t C = static_cast<std::size_t>(radar.num_virtual_channels());
  HardwareOptions truth = ideal_receiver();
  truth.thermal_noise = true;
  truth.noise_figure_db = 10.0;
  truth.leakage = true;
  truth.tx_rx_leakage_db = -20.0;
  for (const double length_m : {0.2, 0.1}) {
    SCOPED_TRACE("leakage length " + std::to_string(length_m) + " m");
    truth.leakage_length_m = length_m;
    truth.leakage_gains_db.clear();
    truth.leakage_phases_deg.clear();
    for (std::size_t c = 0; c < C; ++c) {
      truth.leakage_gains_db.push_back(3.0 * std::cos(1.7 * static_cast<double>(c)));
      truth.leakage_phases_deg.push_back(std::remainder(71.0 * static_cast<double>(c), 360.0));
    }
    subtract_mean(truth.leakage_gains_db);
    ScratchDir dir("hardware_fit_real_sampling");
    std::vector<AdcCube> cubes;
    for (int i = 0; i < 3; ++i) {
      AdcCube cube = empty_cube(radar);
      apply_hardware(cube, radar, truth, 200 + static_cast<std::uint64_t>(i), 9);
      cubes.push_back(cube);
    }
    save_frames(dir.path(), radar, cubes);
    sim::HardwareFitOptions o;
    o.threads = 1;
    const sim::HardwareFitSummary s = sim::fit_hardware(dir.path(), radar, o);
    // As the complex-sampling fit: the 0.01-bin grid is 0.7 mm of path here; the rest is noise 40+ dB under.
    constexpr double kLengthTolM = 0.002, kLevelTolDb = 0.1;
    EXPECT_NEAR(s.leakage_length_m, length_m, kLengthTolM);
    EXPECT_NEAR(s.tx_rx_leakage_db, truth.tx_rx_leakage_db, kLevelTolDb);
    EXPECT_LT(s.leakage_fit_residual, 0.01);
    expect_leakage_channels(s, truth);
  }
}

TEST_F(HardwareFit, OptionsRoundTripIntoSimOptions) {
  sim::HardwareFitOptions o;
  o.threads = 1;
  o.max_frames = 2;
  const sim::HardwareFitSummary s = sim::fit_hardware(dir_.path(), radar_, o);
  EXPECT_EQ(s.frames, 2);
  const std::string path = dir_.file("fit.json");
  write_text_atomic(path, sim::sim_options_to_json(s.options));
  const sim::SimOptions back = sim::load_sim_options(path);
  EXPECT_FALSE(back.scene_hardware);
  EXPECT_EQ(back.hardware.noise_figure_db, s.options.hardware.noise_figure_db);
  EXPECT_EQ(back.hardware.tx_rx_leakage_db, s.options.hardware.tx_rx_leakage_db);
  EXPECT_EQ(back.hardware.leakage, s.options.hardware.leakage);
  EXPECT_EQ(back.hardware.channel_gains_db, s.channel_gains_db);
  EXPECT_EQ(back.hardware.channel_phases_deg, s.channel_phases_deg);
  EXPECT_EQ(back.hardware.leakage_length_m, s.leakage_length_m);
  EXPECT_EQ(back.hardware.leakage_gains_db, s.leakage_gains_db);
  EXPECT_EQ(back.hardware.leakage_phases_deg, s.leakage_phases_deg);
  EXPECT_FALSE(back.hardware.channel_errors);
  // The report carries the same options.
  EXPECT_NE(sim::hardware_fit_report_json(s).find("\"noise_figure_db\""), std::string::npos);
  // A radar of another shape is refused.
  RadarConfig other = radar_;
  other.waveform.samples_per_chirp = 256;
  EXPECT_THROW(sim::fit_hardware(dir_.path(), other, o), Error);
}

// The real recording, when present: three frames imported, fitted; the fit gives a plausible device.
TEST(HardwareFitReal, FitsTheRoadRecordingWhenPresent) {
  const char* env = std::getenv("R2S2_REAL_DATA");
  const std::string root = env ? env : source_dir() + "/../shared/realdata";
  const std::string input = root + "/awr1843-road/radar";
  if (!file_exists(input + "/6000.bin"))
    GTEST_SKIP() << "real data absent: no " << input << "/6000.bin (set R2S2_REAL_DATA); the synthetic fit tests cover the method";
  ScratchDir dir("hardware_fit_real");
  ImportOptions io;
  io.input_dir = input;
  io.max_frames = 3;
  io.threads = 1;
  import_capture(load_capture_description(source_dir() + "/configs/captures/awr1843-road.json"), dir.path(), io);
  sim::HardwareFitOptions o;
  o.threads = 1;
  const sim::HardwareFitSummary s = sim::fit_hardware(dir.path(), load_radar_config(preset("awr1843-usrr")), o);
  EXPECT_EQ(s.frames, 3);
  EXPECT_GT(s.noise_sigma_counts, 0.0);
  EXPECT_EQ(s.channel_gains_db.size(), 12u);
  EXPECT_GT(s.channel_cells, 0);
  // The board's coupling, as one tone per channel: it sits between range bins 1 and 2 (0.13 m a bin; the
  // default 0.06 m would put it at 0.46), and the tone model leaves under a fifth of the near static energy
  // (all 34 training frames: 0.21 m, 6.9 %, docs/transfer.md).
  EXPECT_GT(s.leakage_length_m, 0.13);
  EXPECT_LT(s.leakage_length_m, 0.26);
  EXPECT_LT(s.leakage_fit_residual, 0.2);
  EXPECT_EQ(s.leakage_phases_deg.size(), 12u);
}

}  // namespace
}  // namespace r2s2::test
