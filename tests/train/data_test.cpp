#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "r2s2/core/error.h"
#include "r2s2/core/npy.h"
#include "r2s2/core/range_doppler.h"
#include "r2s2/train/data.h"
#include "train_test_util.h"

namespace r2s2::train {
namespace {

Partition superres(int n = 16) {
  TaskConfig t;
  t.input_count = 4;
  return make_partition(t, n);
}

class DataTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    radar_ = test::tiny_radar();
    test::TinyDatasetSpec spec;
    spec.train_frames = 10;
    spec.val_frames = 0;
    dir_ = test::write_tiny_dataset(test::temp_dir("data"), radar_, spec);
  }
  static RadarConfig radar_;
  static std::string dir_;
};
RadarConfig DataTest::radar_;
std::string DataTest::dir_;

TEST_F(DataTest, UlaCubeIsCoreProcessingOfTheUlaChannels) {
  FrameSource src(dir_, DataConfig{}, superres(), {});
  const RangeDopplerCube got = src.ula_range_doppler(3);
  RangeDopplerOptions o;  // r2s2 process defaults: Hann windows, TDM compensation
  const RangeDopplerCube rd = RangeDopplerProcessor(radar_, o).process(read_dataset_frame(dir_, src.manifest(), 3));
  const UniformLine ula = radar_.azimuth_ula();
  ASSERT_EQ(got.dim(0), ula.channels.size());
  ASSERT_EQ(got.dim(1), static_cast<std::size_t>(radar_.range_bins()));
  ASSERT_EQ(got.dim(2), static_cast<std::size_t>(radar_.waveform.chirp_loops_per_frame));
  for (std::size_t c = 0; c < got.dim(0); ++c)
    for (std::size_t i = 0; i < got.dim(1) * got.dim(2); ++i)
      ASSERT_EQ(got.plane(c)[i], rd.plane(ula.channels[c])[i]);  // identical code path, identical bits
}

TEST_F(DataTest, InputRmsNormalisationIsScaleFree) {
  const Partition p = superres();
  FrameSource src(dir_, DataConfig{}, p, {});
  RangeDopplerCube cube = src.ula_range_doppler(1);
  const std::vector<bool> known = p.known_mask(0);
  const double s = normalization_divisor(cube, known, {});
  Batch b;
  b.size = 1;
  b.channels = 16;
  b.range_bins = static_cast<int>(cube.dim(1));
  b.doppler_bins = static_cast<int>(cube.dim(2));
  const std::size_t plane = cube.dim(1) * cube.dim(2);
  b.data.resize(16 * 2 * plane);
  b.known.resize(16);
  b.scale.resize(1);
  b.frames.resize(1);
  fill_batch_slot(b, 0, cube, known, s, 1);
  double e = 0;
  for (int c : p.model_inputs)
    for (std::size_t i = 0; i < 2 * plane; ++i) e += std::pow(b.data[c * 2 * plane + i], 2);
  constexpr double kTol = 1e-5;  // float32 sums of a few thousand squares
  EXPECT_NEAR(e / static_cast<double>(p.model_inputs.size() * plane), 1.0, kTol);
  // A sensor with 1000x the ADC gain gives the same normalised sample (sim and real share one rule).
  for (std::size_t i = 0; i < cube.size(); ++i) cube.data()[i] *= 1000.0f;
  EXPECT_NEAR(normalization_divisor(cube, known, {}) / s, 1000.0, 1000.0 * kTol);
  // Dead (all-zero) channels do not pull the scale down.
  std::vector<bool> all(16, true);
  const double s_all = normalization_divisor(cube, all, {});
  std::fill(cube.plane(0), cube.plane(0) + plane, cfloat(0, 0));
  std::vector<bool> all_but_first = all;
  all_but_first[0] = false;
  EXPECT_DOUBLE_EQ(normalization_divisor(cube, all, {}), normalization_divisor(cube, all_but_first, {}));
  EXPECT_GT(s_all, 0);
  NormalizationSpec fixed{NormalizationMode::Fixed, 42.0};
  EXPECT_EQ(normalization_divisor(cube, known, fixed), 42.0);
}

TEST_F(DataTest, LoaderKeepsOrderAndBoundsMemory) {
  TaskConfig t;
  t.kind = TaskKind::Missing;
  const Partition p = make_partition(t, 16);
  FrameSource src(dir_, DataConfig{}, p, {});
  std::vector<std::vector<LoadItem>> batches;
  for (int k = 0; k < 5; ++k) batches.push_back({{2 * k, mask_seed(1, 1, 2 * k), 0}, {2 * k + 1, mask_seed(1, 1, 2 * k + 1), 0}});
  BatchLoader loader(src, batches, 3, 2);
  Batch b;
  int k = 0;
  while (loader.next(b)) {
    ASSERT_EQ(b.size, 2);
    EXPECT_EQ(b.frames, (std::vector<int>{2 * k, 2 * k + 1}));
    // Each sample carries its own seeded mask.
    const auto known = p.known_mask(mask_seed(1, 1, 2 * k + 1));
    for (int c = 0; c < 16; ++c) EXPECT_EQ(b.known[16 + c], known[c] ? 1.0f : 0.0f);
    ++k;
  }
  EXPECT_EQ(k, 5);
  EXPECT_LE(loader.peak_alive(), 2u);
}

TEST_F(DataTest, LoaderReportsUnreadableFrames) {
  FrameSource src(dir_, DataConfig{}, superres(), {});
  BatchLoader loader(src, {{{0, 0, 0}}, {{777, 0, 0}}}, 2, 2);  // frame 777 does not exist
  Batch b;
  EXPECT_THROW(
      {
        while (loader.next(b)) {
        }
      },
      Error);
}

TEST_F(DataTest, WrongUlaSizeIsRejected) {
  EXPECT_THROW(FrameSource(dir_, DataConfig{}, superres(8), {}), Error);
}

}  // namespace
}  // namespace r2s2::train
