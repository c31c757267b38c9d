#pragma once
// Reconstruction metrics of the paper (Orr et al., R2-S2): relative L1 (eq. 3) and PSNR, in the range-Doppler
// space (per receiving channel, then averaged over channels) and in the beamformer space (FFT over the channel
// axis, global over all cells, which is what makes it sensitive to coherence between channels).
//
// This header is the one documented place for the floor on |label| and for the PSNR peak.
#include <cstddef>
#include <vector>

#include "r2s2/core/array.h"

namespace r2s2 {

struct MetricOptions {
  // L1: |label| is floored at l1_floor_relative * max|label| (max over the values compared) only so that exact
  // zeros in the label do not divide by zero; real radar data never comes near it. Dimensionless, > 0;
  // default 1e-7 (float32 epsilon: smaller values are rounding noise relative to the peak).
  double l1_floor_relative = 1e-7;
  // PSNR: upper bound in dB, returned when pred == label (MSE 0) so means over frames stay finite.
  // Default 200 dB; float32 rounding alone limits real comparisons to about 140 dB, so it never clips them.
  double psnr_max_db = 200.0;
};

// Eq. 3: mean over the n values of |pred - label| / max(|label|, floor). Throws r2s2::Error if n == 0, a value is
// NaN/Inf, the label is all zero (no scale to be relative to) or an option is out of range.
double l1_relative(const cfloat* pred, const cfloat* label, std::size_t n, const MetricOptions& options = {});

// 10 log10(peak^2 / MSE) with peak = max |label| and MSE = mean |pred - label|^2, capped at psnr_max_db
// (so identical inputs give psnr_max_db, never inf or NaN). Same errors as l1_relative.
double psnr_db(const cfloat* pred, const cfloat* label, std::size_t n, const MetricOptions& options = {});

struct ReconstructionMetrics {
  double rd_l1 = 0;       // range-Doppler L1, mean over the evaluated channels
  double rd_psnr_db = 0;  // range-Doppler PSNR in dB, mean over the evaluated channels (mean of dB values)
  double bf_l1 = 0;       // beamformer L1, global
  double bf_psnr_db = 0;  // beamformer PSNR in dB, global
};

// pred, label: (ULA channel, range, Doppler), the whole assembled arrays (known + reconstructed channels).
// Range-Doppler metrics: each channel in evaluated_channels (typically the label channels) compared over its
// (range, Doppler) plane with its own peak, then averaged. Beamformer metrics: beamformer_space of both arrays
// compared over all (beam, range, Doppler) cells with one global peak. beam_nfft: FFT length over channels,
// 0 = channel count, larger zero-pads. Throws r2s2::Error on shape mismatch, an empty/out-of-range/duplicate
// channel list, beam_nfft below the channel count, NaN/Inf, or an all-zero label plane.
ReconstructionMetrics reconstruction_metrics(const Array3<cfloat>& pred, const Array3<cfloat>& label,
                                             const std::vector<int>& evaluated_channels, int beam_nfft = 0,
                                             const MetricOptions& options = {});

// The beamformer representation the metrics compare: unwindowed, unnormalised FFT of length nfft
// (0 = channel count, larger zero-pads) over the channel axis of (channel, range, Doppler), centred: output
// (beam bin, range, Doppler) with bin k holding FFT frequency k - nfft/2 (integer division). Ordered by FFT bin,
// not by azimuth (the sign flip of docs/conventions.md is irrelevant to global metrics).
Array3<cfloat> beamformer_space(const Array3<cfloat>& cube, int nfft = 0);

// Mean of per-frame metrics over a dataset (each frame weighs the same, as in the paper's tables).
class MetricsAccumulator {
 public:
  void add(const ReconstructionMetrics& frame);
  // Adds another accumulator's frames (for per-thread accumulation).
  void merge(const MetricsAccumulator& other);
  // Throws r2s2::Error when no frame was added.
  ReconstructionMetrics mean() const;
  std::size_t count() const { return count_; }

 private:
  ReconstructionMetrics sum_;
  std::size_t count_ = 0;
};

}  // namespace r2s2
