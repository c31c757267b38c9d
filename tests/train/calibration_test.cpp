// Array calibration (DataConfig::calibrate, data.h): the device errors a dataset records are divided out of
// its range-Doppler cubes, in training, in evaluation and, from the checkpoint, in inference.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "r2s2/core/constants.h"
#include "r2s2/core/dataset.h"
#include "r2s2/core/error.h"
#include "r2s2/train/data.h"
#include "r2s2/train/reconstructor.h"
#include "r2s2/train/trainer.h"
#include "train_test_util.h"

namespace r2s2::train {
namespace {

using test::superres;

// float32 cubes: one complex multiply per sample before the FFTs and one per cell after them differ by a
// few ulps of the largest cell.
constexpr double kRelTol = 1e-5;

double max_abs(const RangeDopplerCube& c) {
  double m = 0;
  for (std::size_t i = 0; i < c.size(); ++i) m = std::max(m, static_cast<double>(std::abs(c.data()[i])));
  return m;
}

double max_abs_difference(const RangeDopplerCube& a, const RangeDopplerCube& b) {
  double m = 0;
  for (std::size_t i = 0; i < a.size(); ++i) m = std::max(m, static_cast<double>(std::abs(a.data()[i] - b.data()[i])));
  return m;
}

class Calibration : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // Complex sampling: a device error on the recorded samples is exactly a complex factor per channel.
    radar_ = test::tiny_radar();
    radar_.waveform.sampling = Sampling::Complex;
    radar_.name = "paper-16ch-tiny-complex";
    radar_.validate();
    test::TinyDatasetSpec spec;
    spec.train_frames = 4;
    spec.val_frames = 2;
    ideal_ = test::write_tiny_dataset(test::temp_dir("cal_ideal"), radar_, spec);
    // The same frames as an uncalibrated device records them, its errors in provenance.device.
    const int channels = radar_.num_virtual_channels();
    nlohmann::json gains = nlohmann::json::array(), phases = nlohmann::json::array();
    for (int c = 0; c < channels; ++c) {
      gains_.push_back(1.5 * (c % 3) - 1.5);
      phases_.push_back(23.0 * c - 60.0);
      gains.push_back(gains_.back());
      phases.push_back(phases_.back());
    }
    device_ = test::temp_dir("cal_device");
    DatasetManifest m = load_dataset_manifest(ideal_);
    m.provenance_json = nlohmann::json{{"kind", "analytic-test"},
                                       {"device", {{"channel_gains_db", gains}, {"channel_phases_deg", phases}}}}.dump();
    for (const auto& f : m.frames) {
      AdcCube adc = read_dataset_frame(ideal_, m, f.index);
      for (int c = 0; c < channels; ++c) {
        const auto e = std::polar(static_cast<float>(std::pow(10.0, gains_[c] / 20.0)), static_cast<float>(phases_[c] * kDeg));
        cfloat* x = adc.plane(static_cast<std::size_t>(c));
        for (std::size_t i = 0; i < adc.dim(1) * adc.dim(2); ++i) x[i] *= e;
      }
      write_dataset_frame(device_, radar_, f.index, adc);
    }
    save_dataset_manifest(device_, m);
  }
  static DataConfig calibrated(const std::string& from = "") {
    DataConfig d;
    d.calibrate = true;
    d.calibration_from = from;
    return d;
  }
  static RadarConfig radar_;
  static std::string ideal_, device_;
  static std::vector<double> gains_, phases_;
};
RadarConfig Calibration::radar_;
std::string Calibration::ideal_, Calibration::device_;
std::vector<double> Calibration::gains_, Calibration::phases_;

TEST_F(Calibration, RemovesTheRecordedChannelErrors) {
  const FrameSource ideal(ideal_, DataConfig{}, superres(), {});
  const FrameSource raw(device_, DataConfig{}, superres(), {});
  const FrameSource cal(device_, calibrated(), superres(), {});
  EXPECT_EQ(cal.calibration().channel_gains_db, gains_);
  EXPECT_TRUE(raw.calibration().channel_gains_db.empty());
  const UniformLine ula = radar_.azimuth_ula();
  for (int frame : {0, 3, 5}) {
    SCOPED_TRACE("frame " + std::to_string(frame));
    const RangeDopplerCube want = ideal.ula_range_doppler(frame), got = cal.ula_range_doppler(frame);
    EXPECT_LT(max_abs_difference(got, want), kRelTol * max_abs(want));
    // Uncalibrated, every ULA position keeps its virtual channel's error.
    const RangeDopplerCube kept = raw.ula_range_doppler(frame);
    for (std::size_t u = 0; u < ula.channels.size(); ++u) {
      const std::size_t c = static_cast<std::size_t>(ula.channels[u]);
      std::size_t peak = 0;
      for (std::size_t i = 1; i < want.dim(1) * want.dim(2); ++i)
        if (std::abs(want.plane(u)[i]) > std::abs(want.plane(u)[peak])) peak = i;
      const std::complex<double> ratio = std::complex<double>(kept.plane(u)[peak]) / std::complex<double>(want.plane(u)[peak]);
      const std::complex<double> error = std::polar(std::pow(10.0, gains_[c] / 20.0), phases_[c] * kDeg);
      EXPECT_LT(std::abs(ratio / error - 1.0), 1e3 * kRelTol) << "ULA position " << u;  // one cell: relative to itself
    }
  }
}

TEST_F(Calibration, NeedsRecordedErrorsAndNamesTheManifest) {
  try {
    FrameSource s(ideal_, calibrated(), superres(), {});
    FAIL() << "calibrated a dataset that records no device errors";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(ideal_ + "/manifest.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("calibration_from"), std::string::npos) << e.what();
  }
  // A recording takes another dataset's errors (its fitted simulation's).
  const FrameSource borrowed(ideal_, calibrated(device_), superres(), {});
  EXPECT_EQ(borrowed.calibration().channel_phases_deg, phases_);
  EXPECT_THROW(train_config_from_json(R"({"data": {"calibration_from": "sim"}})", "t"), Error);
  // Calibrated, analytic frames must carry the errors the calibration removes.
  EXPECT_THROW(train_config_from_json(R"({"data": {"calibrate": true}, "curriculum": {"epochs": 1, "device_errors": false}})", "t"),
               Error);
  // Off, the config is written as before (no calibration keys); on, it round-trips.
  EXPECT_EQ(train_config_to_json(TrainConfig{}).find("calibrat"), std::string::npos);
  TrainConfig on;
  on.data = calibrated("sim");
  const TrainConfig back = train_config_from_json(train_config_to_json(on), "round trip");
  EXPECT_TRUE(back.data.calibrate);
  EXPECT_EQ(back.data.calibration_from, "sim");
}

TEST_F(Calibration, CheckpointCarriesItAndInferenceRemovesTheSameErrors) {
  TrainOptions o;
  o.dataset_dir = device_;
  o.out_dir = test::temp_dir("cal_run");
  o.config = test::tiny_train_config(3, 1);
  o.config.data.calibrate = true;
  o.quiet = true;
  const TrainSummary s = train_model(o);
  const Reconstructor model(s.best_path, 1);
  EXPECT_EQ(model.info().calibration.channel_gains_db, gains_);
  EXPECT_EQ(model.info().calibration.channel_phases_deg, phases_);
  // Inference needs no dataset: the checkpoint's errors calibrate the device's raw frames.
  const FrameSource ideal(ideal_, DataConfig{}, superres(), {});
  const DatasetManifest m = load_dataset_manifest(device_);
  for (int frame : {0, 4}) {
    const RangeDopplerCube want = ideal.ula_range_doppler(frame);
    const AdcCube adc = read_dataset_frame(device_, m, frame);
    EXPECT_LT(max_abs_difference(model.ula_range_doppler(adc), want), kRelTol * max_abs(want));
    EXPECT_LT(max_abs_difference(model.ula_range_doppler(adc, radar_), want), kRelTol * max_abs(want));
  }
  // Fine-tuning it on frames that reach it uncalibrated is refused.
  TrainOptions f = o;
  f.out_dir = test::temp_dir("cal_finetune");
  f.init_checkpoint = s.best_path;
  f.config.data.calibrate = false;
  try {
    train_model(f);
    FAIL() << "fine-tuned a calibrated model on uncalibrated frames";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("set data.calibrate"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace r2s2::train
