#include "r2s2/core/metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <limits>
#include <random>
#include <vector>

#include "r2s2/core/error.h"

namespace r2s2 {
namespace {

constexpr double kPi = 3.14159265358979323846;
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

// (channel, range, Doppler) = (3, 1, 2). Channel 0 exact, channel 1 off in one cell, channel 2 off by scale.
struct SmallCubes {
  Array3<cfloat> label{3, 1, 2}, pred{3, 1, 2};
  SmallCubes() {
    const cfloat l[3][2] = {{{3, 0}, {2, 0}}, {{1, 0}, {0, 1}}, {{4, 0}, {0, -2}}};
    const cfloat p[3][2] = {{{3, 0}, {2, 0}}, {{0, 0}, {0, 1}}, {{2, 0}, {0, -1}}};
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
  // Channel 1: L1 (1/1 + 0) / 2 = 0.5; peak 1, MSE 1/2. Channel 2: L1 (2/4 + 1/2) / 2 = 0.5; peak 4, MSE
  // (4 + 1) / 2. Channel 0: L1 0, PSNR = cap.
  const double psnr1 = 10 * std::log10(1.0 / 0.5), psnr2 = 10 * std::log10(16.0 / 2.5);
  ReconstructionMetrics m = reconstruction_metrics(s.pred, s.label, {1});
  EXPECT_NEAR(m.rd_l1, 0.5, kExact);
  EXPECT_NEAR(m.rd_psnr_db, psnr1, kExact);
  m = reconstruction_metrics(s.pred, s.label, {2, 1});
  EXPECT_NEAR(m.rd_l1, 0.5, kExact);
  EXPECT_NEAR(m.rd_psnr_db, (psnr1 + psnr2) / 2, kExact);
  // Per-channel peaks: pooling channels 1 and 2 (peak 4, MSE 6 / 4) would give 10.3 dB instead of 5.5 dB.
  const double pooled = 10 * std::log10(16.0 / (6.0 / 4.0));
  EXPECT_GT(std::abs(m.rd_psnr_db - pooled), 4.0);
  m = reconstruction_metrics(s.pred, s.label, {0, 1, 2});
  EXPECT_NEAR(m.rd_l1, 1.0 / 3.0, kExact);
  EXPECT_NEAR(m.rd_psnr_db, (cap + psnr1 + psnr2) / 3, kExact);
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
  // L1 = (1/4 + 1/2 + 0 + 0) / 4; peak 4, MSE (1 + 1) / 4.
  ReconstructionMetrics m = reconstruction_metrics(pred, label, {1});
  EXPECT_NEAR(m.bf_l1, 0.75 / 4, kFloatFft);
  EXPECT_NEAR(m.bf_psnr_db, 10 * std::log10(16.0 / 0.5), kFloatFft);
  // Zero padding to 4: beams x0 + x1 (-j)^k. Cell 0 label (4, 3 - j, 2, 3 + j), pred (3, 3, 3, 3).
  // Cell 1 unchanged. L1 = (1/4 + 1/sqrt10 + 1/2 + 1/sqrt10) / 8; peak 4, MSE (1 + 1 + 1 + 1) / 8.
  m = reconstruction_metrics(pred, label, {1}, 4);
  EXPECT_NEAR(m.bf_l1, (0.75 + 2 / std::sqrt(10.0)) / 8, kFloatFft);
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
