// Each loss term of paper eq. 4-13 against values worked out by hand on a 2-channel, 2 x 2 example.
#include <gtest/gtest.h>

#include <cmath>

#include "loss.h"

namespace r2s2::train::detail {
namespace {

// float32 arithmetic on values of order 1: a few ulps.
constexpr double kTol = 1e-6;

// (B=1, N=2, 2, R=2, D=2) from complex entries [channel][r][d].
torch::Tensor real_layout(const std::vector<std::vector<std::vector<c10::complex<float>>>>& v) {
  auto t = torch::zeros({1, 2, 2, 2, 2});
  for (int c = 0; c < 2; ++c)
    for (int r = 0; r < 2; ++r)
      for (int d = 0; d < 2; ++d) {
        t[0][c][0][r][d] = v[c][r][d].real();
        t[0][c][1][r][d] = v[c][r][d].imag();
      }
  return t;
}

using C = c10::complex<float>;
const C j1(0, 1);

struct Example {
  // Channel 0 is measured, channel 1 is predicted. Label: ch0 [[1, 0], [0, 0]], ch1 [[0, 2j], [1, 0]].
  // Prediction: ch0 is garbage the loss must ignore, ch1 [[1, 1j], [1, 0]].
  torch::Tensor label = real_layout({{{C(1), C(0)}, {C(0), C(0)}}, {{C(0), C(0, 2)}, {C(1), C(0)}}});
  torch::Tensor pred = real_layout({{{C(5), C(5)}, {C(5), C(5)}}, {{C(1), C(0, 1)}, {C(1), C(0)}}});
  torch::Tensor known = torch::tensor({{1.0f, 0.0f}});
  torch::Tensor in_array = torch::tensor({1.0f, 1.0f});
};

LossConfig only(int term, EnergyReading energy = EnergyReading::Map) {
  LossConfig c;
  c.energy = energy;
  double* w[] = {&c.rd_rec, &c.rd_energy, &c.rd_tv, &c.bf_rec, &c.bf_energy, &c.bf_tv};
  for (int i = 0; i < kLossTerms; ++i) *w[i] = i == term ? 1.0 : 0.0;
  c.energy_beta = 0.5;
  return c;
}

double term_value(const Example& e, int term, EnergyReading energy = EnergyReading::Map) {
  return r2s2_loss(e.pred, e.label, e.known, e.in_array, only(term, energy), 1.0).total.item<double>();
}

TEST(Loss, SmoothL1Branches) {
  auto v = smooth_l1(torch::tensor({0.25, -0.25, 0.5, -2.0}, torch::kFloat64), 0.5);
  EXPECT_NEAR(v[0].item<double>(), 0.5 * 0.0625 / 0.5, kTol);  // quadratic branch
  EXPECT_NEAR(v[1].item<double>(), 0.0625, kTol);
  EXPECT_NEAR(v[2].item<double>(), 0.5 - 0.25, kTol);  // threshold: both branches meet at 0.25
  EXPECT_NEAR(v[3].item<double>(), 2.0 - 0.25, kTol);
}

TEST(Loss, RangeDopplerTermsByHand) {
  Example e;
  // Channel 1 differences: 1, -1j, 0, 0 -> |d|^2 = 1, 1, 0, 0 -> mean 0.5. Channel 0 is measured: ignored.
  EXPECT_NEAR(term_value(e, 0), 0.5, kTol);
  // Cell reading: |pred| = 1, 1, 1, 0; |label| = 0, 2, 1, 0; u = 1, -1, 0, 0 -> smoothL1: 0.75, 0.75, 0, 0
  // -> mean 0.375.
  EXPECT_NEAR(term_value(e, 1, EnergyReading::Cell), 0.375, kTol);
  // Map reading: rms(pred) = sqrt(3/4), rms(label) = sqrt(5/4); |u| < beta = 0.5 -> u^2 / (2 beta) = u^2.
  EXPECT_NEAR(term_value(e, 1), std::pow(std::sqrt(0.75) - std::sqrt(1.25), 2), kTol);
  // |pred| = [[1, 1], [1, 0]]: range differences (0, -1) -> 0.5; Doppler differences (0, -1) -> 0.5.
  EXPECT_NEAR(term_value(e, 2), 1.0, kTol);
}

TEST(Loss, BeamformerTermsByHand) {
  Example e;
  const double s = 1.0 / std::sqrt(2.0);
  // Two channels, nfft 2, after fftshift: BF = [(z0 - z1), (z0 + z1)] / sqrt(2) per cell.
  // Assembled: z0 = label ch0, z1 = pred ch1. Cells (r, d):
  //   (0,0): A = [0, 2]s       L = [1, 1]s       diff [-1, 1]s
  //   (0,1): A = [-1j, 1j]s    L = [-2j, 2j]s    diff [1j, -1j]s
  //   (1,0): A = [-1, 1]s      L = [-1, 1]s      diff 0
  //   (1,1): 0.
  // bf_rec = (4 * 0.5) / 8 cells = 0.25 (equals the channel-space error 2 / 8 by Parseval).
  EXPECT_NEAR(term_value(e, 3), 0.25, kTol);
  // Cell reading: |A| - |L|: (0,0): [-s, s], (0,1): [-s, -s], else 0; each |u| = s > 0.5 -> s - 0.25.
  EXPECT_NEAR(term_value(e, 4, EnergyReading::Cell), 4 * (s - 0.25) / 8, kTol);
  // Map reading, one map per bin: bin 0 has |A|^2 = 0, 1/2, 1/2, 0 (rms 1/2) against |L|^2 = 1/2, 2, 1/2, 0
  // (rms sqrt(3/4)); bin 1 has rms sqrt(3/4) in both. Mean over the two bins of u^2 (|u| < beta).
  EXPECT_NEAR(term_value(e, 4), std::pow(0.5 - std::sqrt(0.75), 2) / 2, kTol);
  // |A| as [bin][r][d]: bin 0 [[0, s], [s, 0]], bin 1 [[2s, s], [s, 0]].
  // Azimuth differences: [[2s, 0], [0, 0]] -> mean 0.5 s. Range differences: bin 0 (s, -s), bin 1 (-s, -s)
  // -> mean s. Total 1.5 s.
  EXPECT_NEAR(term_value(e, 5), 1.5 * s, kTol);
}

TEST(Loss, MapEnergyIgnoresPhaseAndPlacementButCellEnergyDoesNot) {
  // A prediction with the label's map energy but its energy in other cells: the map reading (energy
  // conservation of the whole map) sees no error, the cell reading sees every misplaced cell.
  Example e;
  auto moved = e.label.clone();
  moved[0][1] = e.label[0][1].flip({1, 2});  // channel 1 reversed in range and Doppler
  LossConfig c = only(1);
  EXPECT_NEAR(r2s2_loss(moved, e.label, e.known, e.in_array, c, 1.0).total.item<double>(), 0.0, kTol);
  c.energy = EnergyReading::Cell;
  // |moved| = 0, 1, 2, 0 against |label| = 0, 2, 1, 0: u = 0, -1, 1, 0 -> (0.75 + 0.75) / 4.
  EXPECT_NEAR(r2s2_loss(moved, e.label, e.known, e.in_array, c, 1.0).total.item<double>(), 0.375, kTol);
}

TEST(Loss, MapEnergyGradientIsFiniteAtZeroPrediction) {
  // The zero-initialised output layer starts at pred = 0, where sqrt would have an infinite slope.
  Example e;
  auto pred = torch::zeros_like(e.pred).requires_grad_(true);
  LossConfig c = only(1);
  c.bf_energy = 1;
  r2s2_loss(pred, e.label, e.known, e.in_array, c, 1.0).total.backward();
  EXPECT_TRUE(torch::isfinite(pred.grad()).all().item<bool>());
}

TEST(Loss, WeightsAddTermsAndPerSampleMeans) {
  Example e;
  LossConfig c;
  c.rd_rec = 2;
  c.rd_energy = 0;
  c.rd_tv = 0.5;
  c.bf_rec = 3;
  c.bf_energy = 0;
  c.bf_tv = 0;
  const double expected = 2 * 0.5 + 0.5 * 1.0 + 3 * 0.25;
  EXPECT_NEAR(r2s2_loss(e.pred, e.label, e.known, e.in_array, c, 1.0).total.item<double>(), expected, kTol);
  // Two samples with the same values and denominator 2 give the same mean.
  auto pred2 = torch::cat({e.pred, e.pred}), label2 = torch::cat({e.label, e.label}), known2 = torch::cat({e.known, e.known});
  EXPECT_NEAR(r2s2_loss(pred2, label2, known2, e.in_array, c, 2.0).total.item<double>(), expected, kTol);
  // A switched-off term is reported as zero.
  auto r = r2s2_loss(e.pred, e.label, e.known, e.in_array, c, 1.0);
  EXPECT_EQ(r.terms[1].item<double>(), 0.0);
  EXPECT_NEAR(r.terms[0].item<double>(), 0.5, kTol);
}

TEST(Loss, ZeroPaddedBeamformerKeepsMeanPower) {
  // With nfft > N the beamformer zero-pads; the 1/sqrt(N) scale keeps mean |BF|^2 = mean |z|^2 over channels.
  auto z = torch::randn({3, 4, 5, 6}, torch::kComplexFloat);
  auto bf = beamform(z, 16, 4);
  const double mean_bf = torch::abs(bf).square().mean().item<double>();
  const double mean_z = torch::abs(z).square().mean().item<double>();
  constexpr double kRelTol = 1e-5;  // float32 FFT rounding
  EXPECT_NEAR(mean_bf / mean_z, 1.0, kRelTol);
}

TEST(Loss, BeamformerGradientReachesPredictedChannels) {
  Example e;
  auto pred = e.pred.clone().requires_grad_(true);
  LossConfig c = only(3);
  c.bf_energy = 1;
  c.bf_tv = 1;
  r2s2_loss(pred, e.label, e.known, e.in_array, c, 1.0).total.backward();
  auto g = pred.grad();
  EXPECT_GT(g.select(1, 1).abs().sum().item<double>(), 0.1);   // predicted channel gets a gradient
  EXPECT_EQ(g.select(1, 0).abs().sum().item<double>(), 0.0);   // measured channel is replaced by the label
}

TEST(Loss, MissingChannelsAveragePerSample) {
  // Sample 0 predicts one channel, sample 1 two: each sample's rd_rec is its own mean over its label channels.
  auto label = torch::zeros({2, 3, 2, 1, 1});
  auto pred = torch::zeros({2, 3, 2, 1, 1});
  pred[0][1][0][0][0] = 2;  // error 4 on sample 0's only label channel
  pred[1][0][0][0][0] = 1;  // errors 1 and 3^2 = 9 on sample 1's two label channels
  pred[1][2][0][0][0] = 3;
  auto known = torch::tensor({{1.0f, 0.0f, 1.0f}, {0.0f, 1.0f, 0.0f}});
  auto r = r2s2_loss(pred, label, known, torch::ones({3}), only(0), 2.0);
  EXPECT_NEAR(r.terms[0][0].item<double>(), 4.0, kTol);
  EXPECT_NEAR(r.terms[0][1].item<double>(), 5.0, kTol);
  EXPECT_NEAR(r.total.item<double>(), 4.5, kTol);
}

}  // namespace
}  // namespace r2s2::train::detail
