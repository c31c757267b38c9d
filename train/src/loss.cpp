// The R2-S2 loss (paper eq. 4-13): reconstruction, energy and TV terms in range-Doppler and
// beamformer space, per sample so ranks and batches add up exactly.
#include "loss.h"

#include <cmath>

#include "r2s2/core/error.h"

namespace r2s2::train::detail {

const std::array<const char*, kLossTerms> kLossTermNames = {"rd_rec", "rd_energy", "rd_tv",
                                                            "bf_rec", "bf_energy", "bf_tv"};

torch::Tensor to_complex(const torch::Tensor& x) { return torch::complex(x.select(2, 0), x.select(2, 1)); }

torch::Tensor smooth_l1(const torch::Tensor& u, double beta) {
  auto a = u.abs();
  return torch::where(a < beta, 0.5 * a * a / beta, a - 0.5 * beta);
}

torch::Tensor channel_reconstruction(const torch::Tensor& pred, const torch::Tensor& label) {
  auto diff = pred - label;
  return (torch::real(diff).square() + torch::imag(diff).square()).mean({2, 3});
}

torch::Tensor map_magnitude(const torch::Tensor& z, std::vector<int64_t> map_dims) {
  // The epsilon keeps the gradient finite (zero) at an all-zero map, where an untrained model starts.
  constexpr double kEnergyEpsilon = 1e-12;
  return ((torch::real(z).square() + torch::imag(z).square()).mean(map_dims) + kEnergyEpsilon).sqrt();
}

torch::Tensor channel_energy(const torch::Tensor& pred, const torch::Tensor& label, double beta,
                             EnergyReading reading) {
  if (reading == EnergyReading::Cell) return smooth_l1(pred.abs() - label.abs(), beta).mean({2, 3});
  return smooth_l1(map_magnitude(pred, {2, 3}) - map_magnitude(label, {2, 3}), beta);
}

namespace {
// Mean absolute first difference of a real tensor along `dim` (0 when the axis has one element).
torch::Tensor mean_abs_diff(const torch::Tensor& m, int64_t dim, std::vector<int64_t> mean_dims) {
  if (m.size(dim) < 2) return torch::zeros({m.size(0), m.size(1)}, m.options());
  auto d = m.narrow(dim, 1, m.size(dim) - 1) - m.narrow(dim, 0, m.size(dim) - 1);
  return d.abs().mean(mean_dims);
}
}  // namespace

torch::Tensor channel_total_variation(const torch::Tensor& pred) {
  auto mag = pred.abs();  // (B, N, R, D)
  return mean_abs_diff(mag, 2, {2, 3}) + mean_abs_diff(mag, 3, {2, 3});
}

torch::Tensor average_over_channels(const torch::Tensor& values, const torch::Tensor& weights) {
  return (values * weights).sum(1) / weights.sum(1).clamp_min(1.0);
}

torch::Tensor beamform(const torch::Tensor& z, int nfft, int array_channels) {
  const int64_t n = nfft > 0 ? nfft : z.size(1);
  if (n < z.size(1)) throw Error("loss.beam_nfft: " + std::to_string(n) + " is below the channel count " +
                                 std::to_string(z.size(1)));
  auto f = torch::fft::fft(z, n, 1) * (1.0 / std::sqrt(static_cast<double>(std::max(1, array_channels))));
  return torch::fft::fftshift(f, std::vector<int64_t>{1});
}

torch::Tensor beam_reconstruction(const torch::Tensor& pred_bf, const torch::Tensor& label_bf) {
  auto diff = pred_bf - label_bf;
  return (torch::real(diff).square() + torch::imag(diff).square()).mean({1, 2, 3});
}

torch::Tensor beam_energy(const torch::Tensor& pred_bf, const torch::Tensor& label_bf, double beta,
                          EnergyReading reading) {
  if (reading == EnergyReading::Cell) return smooth_l1(pred_bf.abs() - label_bf.abs(), beta).mean({1, 2, 3});
  // One map per azimuth bin (eq. 11): (B, A, R, D) -> (B, A), then the mean over azimuth bins.
  return smooth_l1(map_magnitude(pred_bf, {2, 3}) - map_magnitude(label_bf, {2, 3}), beta).mean(1);
}

torch::Tensor beam_total_variation(const torch::Tensor& pred_bf) {
  auto mag = pred_bf.abs();  // (B, A, R, D)
  // Over azimuth (dim 1) and range (dim 2), each averaged over all its differences (hence over Doppler).
  auto b = mag.size(0);
  torch::Tensor az = mag.size(1) > 1 ? (mag.narrow(1, 1, mag.size(1) - 1) - mag.narrow(1, 0, mag.size(1) - 1)).abs().mean({1, 2, 3})
                                     : torch::zeros({b}, mag.options());
  torch::Tensor rg = mag.size(2) > 1 ? (mag.narrow(2, 1, mag.size(2) - 1) - mag.narrow(2, 0, mag.size(2) - 1)).abs().mean({1, 2, 3})
                                     : torch::zeros({b}, mag.options());
  return az + rg;
}

torch::Tensor assemble(const torch::Tensor& pred, const torch::Tensor& label, const torch::Tensor& known,
                       const torch::Tensor& in_array) {
  auto k = known.unsqueeze(2).unsqueeze(3).unsqueeze(4);
  auto a = in_array.view({1, -1, 1, 1, 1});
  return (k * label + (1 - k) * pred) * a;
}

LossResult r2s2_loss(const torch::Tensor& pred, const torch::Tensor& label, const torch::Tensor& known,
                     const torch::Tensor& in_array, const LossConfig& cfg, double denominator) {
  if (pred.sizes() != label.sizes() || pred.dim() != 5 || pred.size(2) != 2)
    throw Error("loss: prediction and label must both be (batch, channels, 2, range, Doppler)");
  const int64_t b = pred.size(0);
  auto zeros = torch::zeros({b}, pred.options());
  LossResult out;
  for (auto& t : out.terms) t = zeros;
  torch::Tensor total = zeros;
  const std::array<double, kLossTerms> w = {cfg.rd_rec, cfg.rd_energy, cfg.rd_tv, cfg.bf_rec, cfg.bf_energy, cfg.bf_tv};
  auto add = [&](int i, const torch::Tensor& per_sample) {
    out.terms[i] = per_sample.detach();
    total = total + w[i] * per_sample;
  };
  auto label_weights = (1 - known) * in_array.view({1, -1});  // (B, N)
  if (w[0] > 0 || w[1] > 0 || w[2] > 0) {
    auto p = to_complex(pred), l = to_complex(label);
    if (w[0] > 0) add(0, average_over_channels(channel_reconstruction(p, l), label_weights));
    if (w[1] > 0) add(1, average_over_channels(channel_energy(p, l, cfg.energy_beta, cfg.energy), label_weights));
    if (w[2] > 0) add(2, average_over_channels(channel_total_variation(p), label_weights));
  }
  if (w[3] > 0 || w[4] > 0 || w[5] > 0) {
    const int array_channels = static_cast<int>(in_array.sum().item<double>() + 0.5);
    auto a = in_array.view({1, -1, 1, 1, 1});
    auto pbf = beamform(to_complex(assemble(pred, label, known, in_array)), cfg.beam_nfft, array_channels);
    auto lbf = beamform(to_complex(label * a), cfg.beam_nfft, array_channels);
    if (w[3] > 0) add(3, beam_reconstruction(pbf, lbf));
    if (w[4] > 0) add(4, beam_energy(pbf, lbf, cfg.energy_beta, cfg.energy));
    if (w[5] > 0) add(5, beam_total_variation(pbf));
  }
  out.total = total.sum() / denominator;
  return out;
}

}  // namespace r2s2::train::detail
