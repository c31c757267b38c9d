#pragma once
// The R2-S2 loss, paper eq. 4-13 (internal: LibTorch types). Definitions, in the normalised units the model
// works in (docs/training.md repeats them):
//   pred, label: (B, N, R, D) complex; known: (B, N) 1 = measured; in_array: (N) 1 = part of the array.
//   Label channels of a sample are in_array & !known; the assembled array is label-free only there:
//     A = known * label + (1 - known) * pred, restricted to in_array.
//   rd_rec    (eq. 5)   per label channel: mean over cells of |pred - label|^2; averaged over label channels.
//   rd_energy (eq. 6-7) per label channel, loss.energy "map" (default): smoothL1_beta(rms(pred) - rms(label))
//             with rms(z) = sqrt(mean over the channel's cells of |z|^2), the magnitude of the whole map that
//             eq. 6-7's y_{i,j} denotes; "cell": mean over cells of smoothL1_beta(|pred| - |label|). Averaged
//             over label channels. smoothL1_beta(u) = 0.5 u^2 / beta if |u| < beta, else |u| - 0.5 beta
//             (PyTorch's, continuous; eq. 7 as printed has the same branches with beta folded in and a jump).
//   rd_tv     (eq. 8-9) per label channel: mean |d/dr |pred|| + mean |d/dDoppler |pred|| (first differences
//             along range and along Doppler; eq. 9's (k-1, l-1) read as the two neighbours).
//   Beamformer: BF(z) = fftshift(FFT_nfft over channels of z) / sqrt(channels in the array), which keeps the
//             mean power per bin equal to the mean power per channel (Parseval) so rd and bf terms share a scale.
//   bf_rec    (eq. 10)  mean over (azimuth, range, Doppler) of |BF(A) - BF(label)|^2 (global).
//   bf_energy (eq. 11)  "map": per azimuth bin m, smoothL1_beta(rms_m(BF(A)) - rms_m(BF(label))) over that
//             bin's (range, Doppler) map, then the mean over bins; "cell": mean over all cells of
//             smoothL1_beta(|BF(A)| - |BF(label)|).
//   bf_tv     (eq. 12-13) mean |d/dr |BF(A)|| + mean |d/dazimuth |BF(A)||, averaged over Doppler.
//   L = sum of weight * term per sample; a batch's loss is the sum over samples / `denominator`.
#include <torch/torch.h>

#include <array>
#include <string>
#include <vector>

#include "r2s2/train/config.h"

namespace r2s2::train::detail {

constexpr int kLossTerms = 6;
extern const std::array<const char*, kLossTerms> kLossTermNames;  // rd_rec, rd_energy, rd_tv, bf_rec, ...

// Complex (B, N, R, D) from the real layout (B, N, 2, R, D).
torch::Tensor to_complex(const torch::Tensor& x);

torch::Tensor smooth_l1(const torch::Tensor& u, double beta);
// Per-channel terms: (B, N, R, D) complex -> (B, N).
torch::Tensor channel_reconstruction(const torch::Tensor& pred, const torch::Tensor& label);
// RMS magnitude over map_dims: sqrt(mean |z|^2) (plus a tiny epsilon so the gradient at zero is finite).
torch::Tensor map_magnitude(const torch::Tensor& z, std::vector<int64_t> map_dims);
torch::Tensor channel_energy(const torch::Tensor& pred, const torch::Tensor& label, double beta,
                             EnergyReading reading);
torch::Tensor channel_total_variation(const torch::Tensor& pred);
// Mean of per-channel values over each sample's channels with weight 1: (B, N), (B, N) -> (B).
torch::Tensor average_over_channels(const torch::Tensor& values, const torch::Tensor& weights);
// BF(z) as above: (B, N, R, D) complex -> (B, nfft, R, D).
torch::Tensor beamform(const torch::Tensor& z, int nfft, int array_channels);
// Beamformer terms of (B, A, R, D) complex maps -> (B).
torch::Tensor beam_reconstruction(const torch::Tensor& pred_bf, const torch::Tensor& label_bf);
torch::Tensor beam_energy(const torch::Tensor& pred_bf, const torch::Tensor& label_bf, double beta,
                          EnergyReading reading);
torch::Tensor beam_total_variation(const torch::Tensor& pred_bf);

struct LossResult {
  torch::Tensor total;                         // scalar: sum over samples of the weighted loss / denominator
  std::array<torch::Tensor, kLossTerms> terms;  // (B) per-sample unweighted values, detached
};

// pred, label: (B, N, 2, R, D) real layout; known (B, N); in_array (N). Terms with weight 0 are skipped
// (reported as 0). denominator: usually the global batch size.
LossResult r2s2_loss(const torch::Tensor& pred, const torch::Tensor& label, const torch::Tensor& known,
                     const torch::Tensor& in_array, const LossConfig& config, double denominator);

// The assembled array in the real layout: measured channels from label, the rest from pred, zero outside
// the array.
torch::Tensor assemble(const torch::Tensor& pred, const torch::Tensor& label, const torch::Tensor& known,
                       const torch::Tensor& in_array);

}  // namespace r2s2::train::detail
