#include "r2s2/core/constants.h"
#include "r2s2/core/metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "r2s2/core/error.h"

namespace r2s2 {
namespace {

// Metrics are accumulated in double from exactly representable small test values: only double rounding remains.
constexpr double kExact = 1e-12;
// Beamformer values come out of a float FFT of O(1) inputs: a few float epsilons relative.
constexpr double kFloatFft = 1e-6;

TEST(Metrics, L1AndPsnrMatchHandValues) {
  const std::vector<cfloat> label{{2, 0}, {1, 0}, {0, 2}};
  const std::vector<cfloat> pred{{1, 0}, {1, 0}, {0, 1}};
  // |p - l| / |l| = 1/2, 0, 1/2.
  EXPECT_NEAR(l1_relative(pred.data(), label.data(), 3), 1.0 / 3.0, kExact);
  // peak 2, MSE (1 + 0 + 1) / 3.
  EXPECT_NEAR(psnr_db(pred.data(), label.data(), 3), 10 * std::log10(4.0 / (2.0 / 3.0)), kExact);
  // Complex error: |(1 + 1j) - (1 - 1j)| = 2 against |label| = sqrt 2.
  const cfloat p1(1, 1), l1(1, -1);
  EXPECT_NEAR(l1_relative(&p1, &l1, 1), std::sqrt(2.0), kExact);
  EXPECT_NEAR(psnr_db(&p1, &l1, 1), 10 * std::log10(2.0 / 4.0), kExact);
}

TEST(Metrics, L1FloorIsAppliedOnlyBelowItsLevel) {
  const std::vector<cfloat> label{{4, 0}, {0, 0}, {2, 0}};
  const std::vector<cfloat> pred{{4, 0}, {1, 0}, {3, 0}};
  MetricOptions options;
  options.l1_floor_relative = 0.25;  // floor = 0.25 * peak 4 = 1
  // 0, |1| / max(0, 1) = 1, |1| / max(2, 1) = 1/2 (2 is above the floor, untouched).
  EXPECT_NEAR(l1_relative(pred.data(), label.data(), 3, options), 1.5 / 3.0, kExact);
  // Default floor: 1e-7 * 4.
  EXPECT_NEAR(l1_relative(pred.data(), label.data(), 3), (0.0 + 1.0 / (MetricOptions{}.l1_floor_relative * 4.0) + 0.5) / 3.0,
              1e-9 * 2.5e6);
}

TEST(Metrics, PsnrOfIdenticalInputsIsTheDocumentedCap) {
  const std::vector<cfloat> label{{2, 1}, {-1, 3}};
  const double psnr = psnr_db(label.data(), label.data(), 2);
  EXPECT_TRUE(std::isfinite(psnr));
  EXPECT_EQ(psnr, MetricOptions{}.psnr_max_db);
  EXPECT_EQ(l1_relative(label.data(), label.data(), 2), 0.0);
  MetricOptions options;
  options.psnr_max_db = 50.0;
  const std::vector<cfloat> close{{2, 1}, {-1, 3.0001f}};  // true PSNR ~ 90 dB: clipped at the cap
  EXPECT_EQ(psnr_db(close.data(), label.data(), 2, options), 50.0);
}

// (channel, range, Doppler) = (3, 1, 2). Channel 0 exact, channel 1 off in one cell, channel 2 off in its
// larger cell.
struct SmallCubes {
  Array3<cfloat> label{3, 1, 2}, pred{3, 1, 2};
  SmallCubes() {
    const cfloat l[3][2] = {{{3, 0}, {2, 0}}, {{1, 0}, {0, 1}}, {{4, 0}, {0, -2}}};
    const cfloat p[3][2] = {{{3, 0}, {2, 0}}, {{0, 0}, {0, 1}}, {{2, 0}, {0, -2}}};
    for (std::size_t c = 0; c < 3; ++c)
      for (std::size_t d = 0; d < 2; ++d) {
        label(c, 0, d) = l[c][d];
        pred(c, 0, d) = p[c][d];
      }
  }
};

TEST(Metrics, RangeDopplerMetricsArePerChannelThenAveraged) {
  SmallCubes s;
  const double cap = MetricOptions{}.psnr_max_db;
  // Channel 1: paper L1 1 / (1 + 1) = 0.5, cell L1 (1/1 + 0) / 2 = 0.5; peak 1, MSE 1/2.
  // Channel 2: paper L1 2 / (4 + 2) = 1/3, cell L1 (2/4 + 0) / 2 = 0.25; peak 4, MSE 4 / 2.
  // Channel 0: both L1 0, PSNR = cap.
  const double psnr1 = 10 * std::log10(1.0 / 0.5), psnr2 = 10 * std::log10(16.0 / 2.0);
  ReconstructionMetrics m = reconstruction_metrics(s.pred, s.label, {1});
  EXPECT_NEAR(m.rd_l1, 0.5, kExact);
  EXPECT_NEAR(m.rd_l1_cell, 0.5, kExact);
  EXPECT_NEAR(m.rd_psnr_db, psnr1, kExact);
  m = reconstruction_metrics(s.pred, s.label, {2, 1});
  EXPECT_NEAR(m.rd_l1, (0.5 + 1.0 / 3.0) / 2, kExact);
  EXPECT_NEAR(m.rd_l1_cell, (0.5 + 0.25) / 2, kExact);
  EXPECT_NEAR(m.rd_psnr_db, (psnr1 + psnr2) / 2, kExact);
  // Per-channel peaks: pooling channels 1 and 2 (peak 4, MSE 5 / 4) would give 11.1 dB instead of 6.0 dB.
  const double pooled = 10 * std::log10(16.0 / (5.0 / 4.0));
  EXPECT_GT(std::abs(m.rd_psnr_db - pooled), 4.0);
  m = reconstruction_metrics(s.pred, s.label, {0, 1, 2});
  EXPECT_NEAR(m.rd_l1, (0.0 + 0.5 + 1.0 / 3.0) / 3, kExact);
  EXPECT_NEAR(m.rd_l1_cell, (0.0 + 0.5 + 0.25) / 3, kExact);
  EXPECT_NEAR(m.rd_psnr_db, (cap + psnr1 + psnr2) / 3, kExact);
}

// The cell reading is the implementation the paper reading replaced: per channel l1_relative over the plane,
// then the mean over channels. Checked against that on a random cube, and against l1_norm_ratio likewise.
TEST(Metrics, CellReadingIsTheMeanOfPerChannelRelativeL1) {
  Array3<cfloat> label(4, 3, 5), pred(4, 3, 5);
  std::mt19937 rng(3);
  std::normal_distribution<float> g;
  for (std::size_t i = 0; i < label.size(); ++i) {
    label.data()[i] = cfloat(g(rng), g(rng));
    pred.data()[i] = cfloat(g(rng), g(rng));
  }
  const std::vector<int> channels{3, 0};
  const ReconstructionMetrics m = reconstruction_metrics(pred, label, channels);
  const std::size_t plane = 15;
  double cell = 0, ratio = 0;
  for (int c : channels) {
    cell += l1_relative(pred.plane(c), label.plane(c), plane);
    ratio += l1_norm_ratio(pred.plane(c), label.plane(c), plane);
  }
  EXPECT_NEAR(m.rd_l1_cell, cell / 2, kExact);
  EXPECT_NEAR(m.rd_l1, ratio / 2, kExact);
  const Array3<cfloat> pb = beamformer_space(pred), lb = beamformer_space(label);
  EXPECT_NEAR(m.bf_l1_cell, l1_relative(pb.data(), lb.data(), lb.size()), kFloatFft);
  EXPECT_NEAR(m.bf_l1, l1_norm_ratio(pb.data(), lb.data(), lb.size()), kFloatFft);
}

// Beamformer metrics by hand: 2 channels, nfft 2, X = (x0 + x1, x0 - x1) per cell, compared globally.
TEST(Metrics, BeamformerMetricsAreGlobalOverTheChannelFft) {
  Array3<cfloat> label(2, 1, 2), pred(2, 1, 2);
  label(0, 0, 0) = {3, 0};
  label(1, 0, 0) = {1, 0};
  label(0, 0, 1) = {2, 0};
  label(1, 0, 1) = {0, 1};
  pred = label;
  pred(1, 0, 0) = {0, 0};
  // Label beams: cell 0 (4, 2), cell 1 (2 + j, 2 - j). Prediction: cell 0 (3, 3), cell 1 unchanged.
  // Cell L1 = (1/4 + 1/2 + 0 + 0) / 4; paper L1 = (1 + 1) / (4 + 2 + 2 sqrt5); peak 4, MSE (1 + 1) / 4.
  ReconstructionMetrics m = reconstruction_metrics(pred, label, {1});
  EXPECT_NEAR(m.bf_l1_cell, 0.75 / 4, kFloatFft);
  EXPECT_NEAR(m.bf_l1, 2 / (6 + 2 * std::sqrt(5.0)), kFloatFft);
  EXPECT_NEAR(m.bf_psnr_db, 10 * std::log10(16.0 / 0.5), kFloatFft);
  // Zero padding to 4: beams x0 + x1 (-j)^k. Cell 0 label (4, 3 - j, 2, 3 + j), pred (3, 3, 3, 3).
  // Cell 1 label (2 + j, 3, 2 - j, 1), unchanged. Cell L1 = (1/4 + 1/sqrt10 + 1/2 + 1/sqrt10) / 8;
  // paper L1 = 4 / (4 + 2 sqrt10 + 2 + 2 sqrt5 + 3 + 1); peak 4, MSE (1 + 1 + 1 + 1) / 8.
  m = reconstruction_metrics(pred, label, {1}, 4);
  EXPECT_NEAR(m.bf_l1_cell, (0.75 + 2 / std::sqrt(10.0)) / 8, kFloatFft);
  EXPECT_NEAR(m.bf_l1, 4 / (10 + 2 * std::sqrt(10.0) + 2 * std::sqrt(5.0)), kFloatFft);
  EXPECT_NEAR(m.bf_psnr_db, 10 * std::log10(16.0 / 0.5), kFloatFft);
}

TEST(Metrics, BeamformerSpaceIsACentredUnnormalisedChannelFft) {
  for (int nfft : {0, 5, 8, 9}) {
    const std::size_t channels = 5, ranges = 2, dopplers = 3;
    Array3<cfloat> cube(channels, ranges, dopplers);
    std::mt19937 rng(5);
    std::normal_distribution<float> g;
    for (std::size_t i = 0; i < cube.size(); ++i) cube.data()[i] = cfloat(g(rng), g(rng));
    const Array3<cfloat> bf = beamformer_space(cube, nfft);
    const std::size_t n = nfft == 0 ? channels : static_cast<std::size_t>(nfft);
    ASSERT_EQ(bf.dim(0), n);
    for (std::size_t k = 0; k < n; ++k)
      for (std::size_t r = 0; r < ranges; ++r)
        for (std::size_t d = 0; d < dopplers; ++d) {
          const double freq = static_cast<double>(k) - static_cast<double>(n / 2);  // centred bin
          std::complex<double> expected(0, 0);
          for (std::size_t c = 0; c < channels; ++c)
            expected += std::complex<double>(cube(c, r, d)) * std::polar(1.0, -2 * kPi * freq * static_cast<double>(c) / static_cast<double>(n));
          EXPECT_LT(std::abs(std::complex<double>(bf(k, r, d)) - expected), kFloatFft * 10) << nfft << " " << k;
        }
  }
}

// Complex white noise of power sigma2 per cell on every channel, plus (added to it) `targets` plane waves of power
// target_power per channel in distinct random (range, Doppler) cells, each on an FFT grid direction
// (phase step 2 pi k / channels), so that each target's beamformer energy lies in one beam bin.
Array3<cfloat> noisy_scene(unsigned seed, std::size_t channels, std::size_t ranges, std::size_t dopplers, double sigma2,
                           int targets, double target_power) {
  Array3<cfloat> cube(channels, ranges, dopplers);
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, std::sqrt(sigma2 / 2));
  for (std::size_t i = 0; i < cube.size(); ++i)
    cube.data()[i] = cfloat(static_cast<float>(g(rng)), static_cast<float>(g(rng)));
  std::uniform_int_distribution<std::size_t> cell(0, ranges * dopplers - 1);
  std::uniform_int_distribution<int> bin(0, static_cast<int>(channels) - 1);
  std::vector<bool> used(ranges * dopplers, false);
  for (int t = 0; t < targets; ++t) {
    std::size_t k = cell(rng);
    while (used[k]) k = cell(rng);
    used[k] = true;
    const double step = 2 * kPi * bin(rng) / static_cast<double>(channels);
    for (std::size_t c = 0; c < channels; ++c)
      cube(c, k / dopplers, k % dopplers) += std::polar(static_cast<float>(std::sqrt(target_power)),
                                                        static_cast<float>(step * static_cast<double>(c)));
  }
  return cube;
}

double inf_db() { return std::numeric_limits<double>::infinity(); }

std::vector<int> outer_channels() { return {0, 1, 2, 3, 4, 5, 10, 11, 12, 13, 14, 15}; }  // 6..9 known

// Float rounding of pred = (1 + a) label is a few float epsilons per cell; the FFT adds its own relative to the
// beamformer cube's large values, which the cell reading divides by small |label| cells: 1e-5 covers both.
constexpr double kFloatScale = 1e-5;

TEST(Metrics, ScaledPredictionScoresItsScaleErrorInEveryReading) {
  const Array3<cfloat> label = noisy_scene(1, 16, 16, 16, 1.0, 10, 1000.0);
  const cfloat one_plus_a(1.3f, -0.4f);  // a = 0.3 - 0.4j, |a| = 0.5
  Array3<cfloat> pred = label;
  for (std::size_t i = 0; i < pred.size(); ++i) pred.data()[i] *= one_plus_a;
  const ReconstructionMetrics m = reconstruction_metrics(pred, label, outer_channels());
  for (double v : {m.rd_l1, m.bf_l1, m.rd_l1_cell, m.bf_l1_cell, m.signal_rd_l1, m.signal_bf_l1})
    EXPECT_NEAR(v, 0.5, kFloatScale);
  // Noise cells carry |1 + a|^2 = 1.85 times the label's noise power: the leak is near 10 log10 1.85 dB. On these
  // 3072 cells sigma^2 spreads by 2.6 % and the 4 % signal cells raise it by about 6 % (-0.26 dB): 0.5 dB
  // covers both.
  EXPECT_NEAR(m.noise_leak_db, 10 * std::log10(1.85), 0.5);
}

TEST(Metrics, ZeroFillScoresOneInThePaperReadingAndMinusInfiniteNoiseLeak) {
  const Array3<cfloat> label = noisy_scene(2, 16, 16, 16, 1.0, 10, 1000.0);
  Array3<cfloat> pred = label;
  for (int c : outer_channels()) std::fill(pred.plane(c), pred.plane(c) + 256, cfloat(0, 0));
  const ReconstructionMetrics m = reconstruction_metrics(pred, label, outer_channels());
  EXPECT_EQ(m.rd_l1, 1.0);  // the same sum over the same |l| values on both sides of the ratio
  EXPECT_EQ(m.signal_rd_l1, 1.0);
  EXPECT_NEAR(m.rd_l1_cell, 1.0, kExact);
  EXPECT_TRUE(std::isinf(m.noise_leak_db) && m.noise_leak_db < 0);
  EXPECT_TRUE(std::isfinite(m.bf_l1));
}

TEST(Metrics, NoiseEstimateIsTheMedianPowerOverLn2) {
  const double ln2 = std::log(2.0);
  // Powers 1, 2, 3: median 2. Powers 1, 2, 3, 4: upper median 3. Float sqrt rounding: a few epsilons.
  const std::vector<cfloat> odd{{1, 0}, {0, std::sqrt(2.0f)}, {std::sqrt(3.0f), 0}};
  EXPECT_NEAR(noise_power_estimate(odd.data(), 3), 2 / ln2, 1e-6);
  const std::vector<cfloat> even{{2, 0}, {1, 0}, {0, std::sqrt(3.0f)}, {0, std::sqrt(2.0f)}};
  EXPECT_NEAR(noise_power_estimate(even.data(), 4), 3 / ln2, 1e-6);
  // White noise of power 2 on 16 x 64 x 64 cells with 1 % strong cells: the median of 12 channels' 49152 cells
  // has a relative spread of 1.44 / sqrt(49152) = 0.7 %, and the strong cells raise it by about 1.5 %;
  // 5 % leaves room for both.
  constexpr double kNoiseEstimate = 0.05;
  const Array3<cfloat> cube = noisy_scene(3, 16, 64, 64, 2.0, 41, 1e6);
  EXPECT_NEAR(rd_noise_power(cube, outer_channels()) / 2.0, 1.0, kNoiseEstimate);
  EXPECT_NEAR(noise_power_estimate(cube.data(), cube.size()) / 2.0, 1.0, kNoiseEstimate);
  EXPECT_THROW(rd_noise_power(cube, {}), Error);
  EXPECT_THROW(rd_noise_power(cube, {16}), Error);
  EXPECT_THROW(noise_power_estimate(odd.data(), 0), Error);
}

// The noise leak of a prediction that is independent noise of the label's noise power is 0 dB, of twice the
// amplitude 6.02 dB. Spread: the mean |p|^2 over ~48700 noise cells (0.45 %, 0.02 dB) and sigma^2 from the
// median (0.65 %, 0.03 dB); the 1 % signal cells bias sigma^2 up by about 1.5 % (0.06 dB). 0.25 dB is about
// four spreads above that bias.
constexpr double kNoiseLeakDb = 0.25;

TEST(Metrics, NoiseLeakOfNoiseAtTheLabelLevelIsZeroDb) {
  const Array3<cfloat> label = noisy_scene(4, 16, 64, 64, 1.0, 41, 1000.0);
  for (double amplitude : {1.0, 2.0}) {
    Array3<cfloat> pred = noisy_scene(5, 16, 64, 64, amplitude * amplitude, 0, 0.0);
    for (int c : {6, 7, 8, 9}) std::copy(label.plane(c), label.plane(c) + 4096, pred.plane(c));
    const ReconstructionMetrics m = reconstruction_metrics(pred, label, outer_channels());
    EXPECT_NEAR(m.noise_leak_db, 20 * std::log10(amplitude), kNoiseLeakDb) << amplitude;
  }
}

// Targets of power A^2 = 1000 per channel lie on every channel of their cell, so the oracle keeps those cells
// whole and their beams (16 A = 506 sigma each) exact. Only noise beams above the 10 dB gate (probability e^-10
// each, ~0.7 of 16384 expected) differ, each adding about sqrt(160) sigma / (41 * 506 sigma) = 6e-4;
// 0.005 allows eight of them.
constexpr double kOracleSignalBf = 0.005;

TEST(Metrics, OracleGatedIsExactOnSignalCellsAndSilentElsewhere) {
  const Array3<cfloat> label = noisy_scene(6, 16, 32, 32, 1.0, 41, 1000.0);
  const std::vector<int> predicted = outer_channels();
  const Array3<cfloat> oracle = oracle_gated(label, predicted);
  const double threshold = 10.0 * rd_noise_power(label, predicted);  // 10 dB
  std::size_t signal = 0;
  for (std::size_t c = 0; c < 16; ++c)
    for (std::size_t i = 0; i < 1024; ++i) {
      const cfloat l = label.plane(c)[i], o = oracle.plane(c)[i];
      const bool is_predicted = c < 6 || c > 9;
      if (!is_predicted || std::norm(l) > threshold) {
        EXPECT_EQ(o, l) << c << " " << i;  // known channels as measured, signal cells exact
        signal += is_predicted ? 1 : 0;
      } else {
        EXPECT_EQ(o, cfloat(0, 0)) << c << " " << i;
      }
    }
  EXPECT_GE(signal, 41u * 12u);  // every target cell of every predicted channel is signal
  const ReconstructionMetrics m = reconstruction_metrics(oracle, label, predicted);
  EXPECT_EQ(m.signal_rd_l1, 0.0);
  EXPECT_TRUE(std::isinf(m.noise_leak_db) && m.noise_leak_db < 0);
  EXPECT_LT(m.signal_bf_l1, kOracleSignalBf);
  // Its paper L1 is the noise cells' share of each channel's sum |l|, which no gated prediction can beat.
  double share = 0;
  for (int c : predicted) {
    double noise = 0, all = 0;
    for (std::size_t i = 0; i < 1024; ++i) {
      const double a = std::abs(std::complex<double>(label.plane(c)[i]));
      all += a;
      noise += std::norm(label.plane(c)[i]) > threshold ? 0.0 : a;
    }
    share += noise / all;
  }
  EXPECT_NEAR(m.rd_l1, share / 12, kExact);
  // A gate above every target leaves no signal cell: the gated figures are undefined, the oracle all zeros.
  MetricOptions high;
  high.signal_over_noise_db = 40.0;
  const ReconstructionMetrics none = reconstruction_metrics(label, label, predicted, 0, high);
  EXPECT_TRUE(std::isnan(none.signal_rd_l1));
  // In BF the targets are 16 x 1000 over a noise of 16 sigma^2 (30 dB): still signal there, and exact.
  EXPECT_EQ(none.signal_bf_l1, 0.0);
  const Array3<cfloat> silent = oracle_gated(label, predicted, high);
  for (int c : predicted)
    for (std::size_t i = 0; i < 1024; ++i) EXPECT_EQ(silent.plane(c)[i], cfloat(0, 0));
  EXPECT_THROW(oracle_gated(label, {16}), Error);
  EXPECT_THROW(oracle_gated(label, {1, 1}), Error);
}

TEST(Metrics, AccumulatorAveragesFrames) {
  MetricsAccumulator acc, other;
  EXPECT_THROW(acc.mean(), Error);
  acc.add({1, 10, 2, 20});
  acc.add({3, 30, 4, 40});
  other.add({5, 50, 6, 60});
  acc.merge(other);
  EXPECT_EQ(acc.count(), 3u);
  const ReconstructionMetrics m = acc.mean();
  EXPECT_NEAR(m.rd_l1, 3.0, kExact);
  EXPECT_NEAR(m.rd_psnr_db, 30.0, kExact);
  EXPECT_NEAR(m.bf_l1, 4.0, kExact);
  EXPECT_NEAR(m.bf_psnr_db, 40.0, kExact);
  // Identical frames contribute the finite cap, so the mean stays finite.
  SmallCubes s;
  acc.add(reconstruction_metrics(s.label, s.label, {0, 1, 2}));
  EXPECT_TRUE(std::isfinite(acc.mean().rd_psnr_db));
  EXPECT_THROW(acc.add({std::numeric_limits<double>::quiet_NaN(), 0, 0, 0}), Error);
}

// Undefined figures (NaN) are left out of their mean; the noise leak is averaged in linear power.
TEST(Metrics, AccumulatorSkipsUndefinedFiguresAndAveragesNoiseLeakInPower) {
  const double inf = std::numeric_limits<double>::infinity(), nan = std::numeric_limits<double>::quiet_NaN();
  auto frame = [](double signal_rd, double leak_db) {
    ReconstructionMetrics m;
    m.signal_rd_l1 = signal_rd;
    m.noise_leak_db = leak_db;
    return m;
  };
  MetricsAccumulator acc;
  acc.add(frame(0.2, 0.0));
  acc.add(frame(nan, -inf));
  acc.add(frame(0.4, nan));
  const ReconstructionMetrics m = acc.mean();
  EXPECT_NEAR(m.signal_rd_l1, 0.3, kExact);                       // (0.2 + 0.4) / 2
  EXPECT_NEAR(m.noise_leak_db, 10 * std::log10(0.5), kExact);     // (1 + 0) / 2 in power
  EXPECT_TRUE(std::isnan(m.signal_bf_l1));                        // undefined in every frame
  MetricsAccumulator zeros;
  zeros.add(frame(0.1, -inf));
  zeros.add(frame(0.1, -inf));
  EXPECT_TRUE(std::isinf(zeros.mean().noise_leak_db) && zeros.mean().noise_leak_db < 0);
  EXPECT_THROW(acc.add(frame(inf, 0.0)), Error);
  EXPECT_THROW(acc.add(frame(0.1, inf)), Error);
  ReconstructionMetrics bad;
  bad.bf_l1_cell = nan;
  EXPECT_THROW(acc.add(bad), Error);
}

// Means and bootstrap intervals per figure; frames of one group are resampled together.
TEST(Metrics, SummaryGivesMeansAndIntervalsThatBracketThem) {
  std::vector<ReconstructionMetrics> frames;
  std::vector<std::string> groups;
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(0.5, 1.5);
  for (int f = 0; f < 24; ++f) {
    ReconstructionMetrics m;
    for (const auto& field : metric_fields()) m.*(field.value) = u(rng);
    m.noise_leak_db = f % 2 ? -inf_db() : 3.0;
    frames.push_back(m);
    groups.push_back("scene" + std::to_string(f / 3));
  }
  const MetricsSummary s = summarise_metrics(frames, groups);
  EXPECT_EQ(s.frames, 24u);
  EXPECT_EQ(s.groups, 8u);
  for (const auto& field : metric_fields()) {
    const double mean = s.mean.*(field.value), lo = s.ci_lo.*(field.value), hi = s.ci_hi.*(field.value);
    EXPECT_LT(lo, mean) << field.name;
    EXPECT_GT(hi, mean) << field.name;
  }
  // Half the frames give 0 power, half 10^0.3: the mean leak is 10 log10(10^0.3 / 2) = -0.01 dB.
  EXPECT_NEAR(s.mean.noise_leak_db, 10 * std::log10(std::pow(10.0, 0.3) / 2), kExact);
  EXPECT_THROW(summarise_metrics(frames, {"a"}), Error);
  EXPECT_THROW(summarise_metrics({}, {}), Error);
}

TEST(Metrics, BadInputThrows) {
  SmallCubes s;
  Array3<cfloat> other(3, 2, 1, cfloat(1, 0));
  EXPECT_THROW(reconstruction_metrics(other, s.label, {0}), Error);  // shape mismatch
  EXPECT_THROW(reconstruction_metrics(s.pred, s.label, {}), Error);
  EXPECT_THROW(reconstruction_metrics(s.pred, s.label, {3}), Error);
  EXPECT_THROW(reconstruction_metrics(s.pred, s.label, {-1}), Error);
  EXPECT_THROW(reconstruction_metrics(s.pred, s.label, {1, 1}), Error);
  EXPECT_THROW(reconstruction_metrics(s.pred, s.label, {1}, 2), Error);  // nfft below channel count
  Array3<cfloat> nan_pred = s.pred;
  nan_pred(2, 0, 1) = cfloat(std::numeric_limits<float>::quiet_NaN(), 0);
  EXPECT_THROW(reconstruction_metrics(nan_pred, s.label, {0}), Error);  // NaN outside the evaluated channel too
  Array3<cfloat> zero_label = s.label;
  zero_label(1, 0, 0) = zero_label(1, 0, 1) = cfloat(0, 0);
  EXPECT_THROW(reconstruction_metrics(s.pred, zero_label, {1}), Error);  // all-zero label plane
  const cfloat a(1, 0), z(0, 0), inf(std::numeric_limits<float>::infinity(), 0);
  EXPECT_THROW(l1_relative(&a, &a, 0), Error);
  EXPECT_THROW(l1_relative(&a, &z, 1), Error);
  EXPECT_THROW(psnr_db(&inf, &a, 1), Error);
  MetricOptions bad;
  bad.l1_floor_relative = 0.0;
  EXPECT_THROW(l1_relative(&a, &a, 1, bad), Error);
}

}  // namespace
}  // namespace r2s2
