#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "r2s2/core/error.h"
#include "r2s2/core/npy.h"
#include "r2s2/core/range_doppler.h"
#include "r2s2/train/data.h"
#include "train_test_util.h"

namespace r2s2::train {
namespace {

using test::superres;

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

// A plane wave from sin(azimuth) = u on an N-element lambda/2 ULA, in one range-Doppler cell (core's steering
// sign: element k reads exp(-j pi k u)), and a weaker second cell to show every cell is treated alike.
RangeDopplerCube plane_wave_cube(int n, double u) {
  RangeDopplerCube cube(static_cast<std::size_t>(n), 4, 3);
  for (int k = 0; k < n; ++k) {
    cube(static_cast<std::size_t>(k), 1, 2) = std::polar(2.0f, static_cast<float>(-3.14159265358979 * k * u));
    cube(static_cast<std::size_t>(k), 3, 0) = std::polar(0.5f, static_cast<float>(0.3 * k));
  }
  return cube;
}

// Phase step between neighbouring elements of the plane-wave cell, as sin(azimuth).
double apparent_sine(const RangeDopplerCube& cube) {
  return -std::arg(cube(1, 1, 2) * std::conj(cube(0, 1, 2))) / 3.14159265358979;
}

TEST(Augmentation, MirrorsTheSceneAndRotatesThePhase) {
  constexpr double kSine = 0.3;
  constexpr double kTol = 1e-5;  // float32 rounding of unit-modulus rotations
  const RangeDopplerCube ref = plane_wave_cube(16, kSine);
  int mirrored = 0, kept = 0;
  std::vector<double> phases;
  for (std::uint64_t seed = 1; seed <= 64; ++seed) {
    RangeDopplerCube cube = ref;
    augment_cube(cube, superres(), seed);
    const double s = apparent_sine(cube);
    const bool mirror = std::abs(s - kSine) > kTol;
    if (mirror) {
      EXPECT_NEAR(s, -kSine, kTol) << "seed " << seed << ": neither the scene nor its mirror image";
      ++mirrored;
    } else {
      ++kept;
      phases.push_back(std::arg(cube(0, 1, 2) / ref(0, 1, 2)));
    }
    // Every cell is the reference times one common unit phase, with the element order reversed if mirrored.
    const std::size_t n = cube.dim(0);
    const cfloat rot = cube(0, 1, 2) / ref(mirror ? n - 1 : 0, 1, 2);
    EXPECT_NEAR(std::abs(rot), 1.0, kTol);
    for (std::size_t k = 0; k < n; ++k)
      for (std::size_t r = 0; r < cube.dim(1); ++r)
        for (std::size_t d = 0; d < cube.dim(2); ++d)
          ASSERT_LT(std::abs(cube(k, r, d) - rot * ref(mirror ? n - 1 - k : k, r, d)), kTol) << "seed " << seed;
    RangeDopplerCube again = ref;
    augment_cube(again, superres(), seed);
    for (std::size_t i = 0; i < cube.size(); ++i) ASSERT_EQ(again.data()[i], cube.data()[i]) << "seed " << seed;
  }
  // Each outcome has probability 1/2: 64 draws with fewer than 16 of either happen with p < 1e-4.
  EXPECT_GE(mirrored, 16);
  EXPECT_GE(kept, 16);
  // The global phase is spread over the circle, not a constant.
  const auto [lo, hi] = std::minmax_element(phases.begin(), phases.end());
  EXPECT_GT(*hi - *lo, 3.0);
}

// Unit-power complex Gaussian noise on every channel (seeded), plus one strong cell.
RangeDopplerCube noise_with_target(std::size_t channels, std::size_t rows, std::size_t cols, std::size_t tr,
                                   std::size_t td, float amplitude) {
  RangeDopplerCube cube(channels, rows, cols);
  std::uint64_t state = 12345;
  auto gauss = [&] {  // Box-Muller from the portable stream
    const double u1 = (static_cast<double>(uniform_below(state, 1u << 30)) + 1.0) / static_cast<double>(1u << 30);
    const double u2 = static_cast<double>(uniform_below(state, 1u << 30)) / static_cast<double>(1u << 30);
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  };
  for (std::size_t i = 0; i < cube.size(); ++i)
    cube.data()[i] = cfloat(static_cast<float>(gauss() * std::sqrt(0.5)), static_cast<float>(gauss() * std::sqrt(0.5)));
  for (std::size_t c = 0; c < channels; ++c) cube(c, tr, td) = cfloat(amplitude, 0);
  return cube;
}

TEST(Crops, SignalCellsFindThePlantedTargetAndLittleNoise) {
  const std::vector<bool> all(16, true);
  // 30 dB above unit noise: far above the 10 dB threshold. A noise cell's mean power over 16 channels exceeds
  // 10x its mean with probability ~1e-20, so no noise cell may pass.
  const RangeDopplerCube cube = noise_with_target(16, 64, 32, 40, 7, std::sqrt(1000.0f));
  const std::vector<std::size_t> cells = signal_cells(cube, all, 10.0);
  ASSERT_EQ(cells.size(), 1u);
  EXPECT_EQ(cells[0], 40u * 32u + 7u);
}

TEST(Crops, SignalCropsContainTheTargetAndStayInside) {
  const std::vector<bool> all(16, true);
  const RangeDopplerCube cube = noise_with_target(16, 64, 32, 62, 1, std::sqrt(1000.0f));
  CropSpec spec;
  spec.range_bins = 16;
  spec.doppler_bins = 8;
  spec.signal_fraction = 1.0;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const CropWindow w = draw_crop(cube, all, spec, seed);
    EXPECT_EQ(w.range_bins, 16);
    EXPECT_EQ(w.doppler_bins, 8);
    // Near the corner the window is clamped, but still holds the target.
    EXPECT_EQ(w.range_start, 64 - 16);
    EXPECT_EQ(w.doppler_start, 0);
    const RangeDopplerCube c = crop_cube(cube, w);
    EXPECT_EQ(c(3, static_cast<std::size_t>(62 - w.range_start), 1), cube(3, 62, 1));
  }
  // Uniform crops move with the seed and are exact copies of their window.
  spec.signal_fraction = 0.0;
  std::vector<int> starts;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const CropWindow w = draw_crop(cube, all, spec, seed);
    ASSERT_GE(w.range_start, 0);
    ASSERT_LE(w.range_start + w.range_bins, 64);
    ASSERT_LE(w.doppler_start + w.doppler_bins, 32);
    starts.push_back(w.range_start * 100 + w.doppler_start);
    const RangeDopplerCube c = crop_cube(cube, w);
    for (int r = 0; r < w.range_bins; ++r)
      for (int d = 0; d < w.doppler_bins; ++d)
        ASSERT_EQ(c(5, r, d), cube(5, static_cast<std::size_t>(w.range_start + r), static_cast<std::size_t>(w.doppler_start + d)));
  }
  std::sort(starts.begin(), starts.end());
  EXPECT_GT(std::unique(starts.begin(), starts.end()) - starts.begin(), 10);
  // The same seed gives the same window.
  EXPECT_EQ(draw_crop(cube, all, spec, 7).range_start, draw_crop(cube, all, spec, 7).range_start);
  // An axis larger than the cube is taken whole.
  spec.range_bins = 1000;
  EXPECT_EQ(draw_crop(cube, all, spec, 3).range_bins, 64);
}

TEST_F(DataTest, LoaderCropsKeepTheWholeFrameNormalisation) {
  const Partition p = superres();
  FrameSource src(dir_, DataConfig{}, p, {});
  CropSpec spec;
  spec.range_bins = 8;
  spec.doppler_bins = 4;
  BatchLoader loader(src, {{{0, 0, 0, 0, 11}, {1, 0, 0, 0, 12}}}, 1, 1, spec);
  Batch b;
  ASSERT_TRUE(loader.next(b));
  EXPECT_EQ(b.range_bins, 8);
  EXPECT_EQ(b.doppler_bins, 4);
  const RangeDopplerCube full = src.ula_range_doppler(1);
  EXPECT_DOUBLE_EQ(b.scale[1], normalization_divisor(full, p.known_mask(0), {}));
  const CropWindow w = draw_crop(full, p.in_array, spec, 12);
  const std::size_t plane = 8 * 4;
  const float* sample1 = b.data.data() + 16 * 2 * plane;
  EXPECT_FLOAT_EQ(sample1[0], static_cast<float>(full(0, static_cast<std::size_t>(w.range_start),
                                                      static_cast<std::size_t>(w.doppler_start)).real() / b.scale[1]));
}

TEST(Augmentation, AsymmetricPartitionsAreNeverMirrored) {
  TaskConfig t;
  t.kind = TaskKind::Explicit;
  t.input_channels = {0, 1, 5};  // reversed: {10, 14, 15}, a different problem
  const Partition p = make_partition(t, 16);
  EXPECT_FALSE(mirror_symmetric(p));
  EXPECT_TRUE(mirror_symmetric(superres()));
  constexpr double kTol = 1e-5;  // float32 rounding
  const RangeDopplerCube ref = plane_wave_cube(16, 0.3);
  for (std::uint64_t seed = 1; seed <= 32; ++seed) {
    RangeDopplerCube cube = ref;
    augment_cube(cube, p, seed);
    const cfloat rot = cube(0, 1, 2) / ref(0, 1, 2);
    EXPECT_NEAR(std::abs(rot), 1.0, kTol);
    for (std::size_t i = 0; i < cube.size(); ++i) ASSERT_LT(std::abs(cube.data()[i] - rot * ref.data()[i]), kTol);
  }
}

TEST_F(DataTest, WrongUlaSizeIsRejected) {
  EXPECT_THROW(FrameSource(dir_, DataConfig{}, superres(8), {}), Error);
}

}  // namespace
}  // namespace r2s2::train
