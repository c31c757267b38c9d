#pragma once
// Reconstruction metrics of the paper (Orr et al., R2-S2): relative L1 (eq. 3) and PSNR, in the range-Doppler
// space (per receiving channel, then averaged over channels) and in the beamformer space (FFT over the channel
// axis, global over all cells, which is what makes it sensitive to coherence between channels).
//
// Eq. 3 is read two ways (docs/training.md, "Metrics"):
//   paper reading (rd_l1, bf_l1): y_{i,j} is the whole map of sample i and channel j, so eq. 3 is a ratio of
//     norms, sum |p - l| / sum |l| over a channel's range-Doppler map (RD) or over a frame's whole beamformer
//     cube (BF). Zero-fill scores exactly 1 in RD.
//   cell reading (rd_l1_cell, bf_l1_cell): the mean over cells of |p - l| / |l|. On noise-only cells (most of a
//     radar map) zero is its optimum, so it measures the noise floor more than the reconstruction.
// Signal gating: a cell is signal when its label power exceeds the frame's noise power by signal_over_noise_db.
// The noise power is estimated robustly as median |x|^2 / ln 2 (the median of an exponential of mean sigma^2 is
// sigma^2 ln 2), over the label channels' range-Doppler cells of the frame in RD, over the label beamformer cube's
// cells in BF.
//
// This header is the one documented place for the floor on |label|, the PSNR peak and the noise estimate.
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "r2s2/core/array.h"
#include "r2s2/core/bootstrap.h"

namespace r2s2 {

struct MetricOptions {
  // Cell-reading L1: |label| is floored at l1_floor_relative * max|label| (max over the values compared) only so
  // that exact zeros in the label do not divide by zero; real radar data never comes near it. Dimensionless,
  // > 0; default 1e-7 (float32 epsilon: smaller values are rounding noise relative to the peak).
  double l1_floor_relative = 1e-7;
  // PSNR: upper bound in dB, returned when pred == label (MSE 0) so means over frames stay finite.
  // Default 200 dB; float32 rounding alone limits real comparisons to about 140 dB, so it never clips them.
  double psnr_max_db = 200.0;
  // Signal gating: a cell is signal when its label power is more than this many dB above the frame's noise
  // power (strictly greater). Finite; default 10 dB (a noise-only cell exceeds it with probability e^-10).
  double signal_over_noise_db = 10.0;
};

// Cell reading of eq. 3: mean over the n values of |pred - label| / max(|label|, floor). Throws r2s2::Error if
// n == 0, a value is NaN/Inf, the label is all zero (no scale to be relative to) or an option is out of range.
double l1_relative(const cfloat* pred, const cfloat* label, std::size_t n, const MetricOptions& options = {});

// Paper reading of eq. 3: sum |pred - label| / sum |label| over the n values. Same errors as l1_relative.
double l1_norm_ratio(const cfloat* pred, const cfloat* label, std::size_t n, const MetricOptions& options = {});

// 10 log10(peak^2 / MSE) with peak = max |label| and MSE = mean |pred - label|^2, capped at psnr_max_db
// (so identical inputs give psnr_max_db, never inf or NaN). Same errors as l1_relative.
double psnr_db(const cfloat* pred, const cfloat* label, std::size_t n, const MetricOptions& options = {});

// Robust noise power of complex Gaussian noise cells: median of |x|^2 over the n values / ln 2 (the upper
// median for even n). A minority of signal cells moves it little. 0 when more than half the values are exactly
// zero. Throws r2s2::Error if n == 0 or a value is NaN/Inf.
double noise_power_estimate(const cfloat* x, std::size_t n);

// Range-Doppler noise power of a frame as the metrics use it: noise_power_estimate over the cells of the
// given channels of label (channel, range, Doppler) pooled. Throws r2s2::Error on an empty or out-of-range
// channel list.
double rd_noise_power(const Array3<cfloat>& label, const std::vector<int>& channels);

struct ReconstructionMetrics {
  double rd_l1 = 0;       // range-Doppler L1, paper reading: mean over evaluated channels of the map's norm ratio
  double rd_psnr_db = 0;  // range-Doppler PSNR in dB, mean over the evaluated channels (mean of dB values)
  double bf_l1 = 0;       // beamformer L1, paper reading: norm ratio over the whole beamformer cube
  double bf_psnr_db = 0;  // beamformer PSNR in dB, global
  double rd_l1_cell = 0;  // range-Doppler L1, cell reading, mean over the evaluated channels
  double bf_l1_cell = 0;  // beamformer L1, cell reading, global
  // Norm ratios over signal cells only: RD per evaluated channel that has signal cells, then the mean over those
  // channels; BF over the signal cells of the beamformer cube. NaN when the frame has no signal cell.
  double signal_rd_l1 = std::numeric_limits<double>::quiet_NaN();
  double signal_bf_l1 = std::numeric_limits<double>::quiet_NaN();
  // 10 log10 of the mean |pred|^2 / sigma^2 over the noise-only (not signal) cells of the evaluated channels,
  // sigma^2 = rd_noise_power over those channels. 0 dB: noise-level output; -inf: exact zeros (zero-fill);
  // NaN when there is no noise-only cell or sigma^2 is 0.
  double noise_leak_db = std::numeric_limits<double>::quiet_NaN();
};

// pred, label: (ULA channel, range, Doppler), the whole assembled arrays (known + reconstructed channels).
// Range-Doppler metrics: each channel in evaluated_channels (typically the label channels) compared over its
// (range, Doppler) plane, then averaged; PSNR with the channel's own peak. Beamformer metrics: beamformer_space
// of both arrays compared over all (beam, range, Doppler) cells with one global peak. Signal cells and the noise
// leak as described at the top of this header. beam_nfft: FFT length over channels, 0 = channel count, larger
// zero-pads. Throws r2s2::Error on shape mismatch, an empty/out-of-range/duplicate channel list, beam_nfft below
// the channel count, NaN/Inf, or an all-zero label plane.
ReconstructionMetrics reconstruction_metrics(const Array3<cfloat>& pred, const Array3<cfloat>& label,
                                             const std::vector<int>& evaluated_channels, int beam_nfft = 0,
                                             const MetricOptions& options = {});

// The oracle_gated reference prediction, the headroom of the gated figures: on predicted_channels the label
// where the cell is signal (rd_noise_power over predicted_channels, signal_over_noise_db) and zero elsewhere;
// every other channel as measured (copied from label). Its signal_rd_l1 is 0 and its noise leak -inf. Same
// channel-list errors as reconstruction_metrics.
Array3<cfloat> oracle_gated(const Array3<cfloat>& label, const std::vector<int>& predicted_channels,
                            const MetricOptions& options = {});

// The beamformer representation the metrics compare: unwindowed, unnormalised FFT of length nfft
// (0 = channel count, larger zero-pads) over the channel axis of (channel, range, Doppler), centred: output
// (beam bin, range, Doppler) with bin k holding FFT frequency k - nfft/2 (integer division). Ordered by FFT bin,
// not by azimuth (the sign flip of docs/conventions.md is irrelevant to global metrics).
Array3<cfloat> beamformer_space(const Array3<cfloat>& cube, int nfft = 0);

// The figures of ReconstructionMetrics by their metrics.json name, in the order reports list them.
struct MetricField {
  const char* name;                       // "rd_l1", ..., "noise_leak_db"
  double ReconstructionMetrics::*value;   // the member
  bool power_db;                          // a dB power figure: averaged over frames in linear power, then dB
};
const std::vector<MetricField>& metric_fields();

// Means over frames, each frame weighing the same (as in the paper's tables). L1 and PSNR figures must be
// finite in every frame. A NaN figure (undefined in that frame: signal_*, noise_leak_db) is left out of its mean.
// noise_leak_db is averaged in linear power and converted back, so -inf frames (exact zeros) count as zero power
// and a mean of all -inf frames is -inf. A figure undefined in every frame gives NaN.
class MetricsAccumulator {
 public:
  // Throws r2s2::Error on a NaN/Inf L1 or PSNR or an infinite signal figure or a +inf noise leak.
  void add(const ReconstructionMetrics& frame);
  // Adds another accumulator's frames (for per-thread accumulation).
  void merge(const MetricsAccumulator& other);
  // Throws r2s2::Error when no frame was added.
  ReconstructionMetrics mean() const;
  std::size_t count() const { return count_; }

 private:
  std::vector<double> sum_, defined_;  // per metric_fields() entry: sum (linear for power_db) and frame count
  std::size_t count_ = 0;
};

struct MetricsSummary {
  ReconstructionMetrics mean;          // MetricsAccumulator's means
  ReconstructionMetrics ci_lo, ci_hi;  // bootstrap interval of each mean (bootstrap.h); dB figures via linear
  std::size_t frames = 0, groups = 0;  // frames and distinct groups summarised
};

// Means and group-bootstrap confidence intervals (bootstrap_mean; groups[f] is frame f's group, e.g. the
// dataset manifest's scene). Same frame checks as MetricsAccumulator::add; throws r2s2::Error when there is no
// frame or groups has another length.
MetricsSummary summarise_metrics(const std::vector<ReconstructionMetrics>& frames,
                                 const std::vector<std::string>& groups, const BootstrapOptions& options = {});

}  // namespace r2s2
