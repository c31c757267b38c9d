#include "r2s2/core/metrics.h"

#include <algorithm>
#include <climits>
#include <cmath>
#include <string>

#include "r2s2/core/error.h"
#include "r2s2/core/fft.h"

namespace r2s2 {

namespace {

std::string shape_text(const Array3<cfloat>& a) {
  return "(" + std::to_string(a.dim(0)) + ", " + std::to_string(a.dim(1)) + ", " + std::to_string(a.dim(2)) + ")";
}

// Float components squared in double cannot overflow or underflow to a wrong result, so no hypot needed.
double magnitude(cfloat v) {
  const double re = v.real(), im = v.imag();
  return std::sqrt(re * re + im * im);
}
double magnitude(double re, double im) { return std::sqrt(re * re + im * im); }

void check_options(const MetricOptions& o) {
  if (!(o.l1_floor_relative > 0.0 && std::isfinite(o.l1_floor_relative)))
    throw Error("metrics: l1_floor_relative must be finite and > 0, got " + std::to_string(o.l1_floor_relative));
  if (!std::isfinite(o.psnr_max_db))
    throw Error("metrics: psnr_max_db must be finite, got " + std::to_string(o.psnr_max_db));
}

// Validates the inputs and returns the label peak max |label| (> 0).
double checked_peak(const cfloat* pred, const cfloat* label, std::size_t n, const MetricOptions& o, const char* what) {
  check_options(o);
  if (n == 0) throw Error(std::string("metrics (") + what + "): no values to compare");
  if (!pred || !label) throw Error(std::string("metrics (") + what + "): null data pointer");
  double peak = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(pred[i].real()) || !std::isfinite(pred[i].imag()))
      throw Error(std::string("metrics (") + what + "): prediction holds NaN/Inf at element " + std::to_string(i));
    if (!std::isfinite(label[i].real()) || !std::isfinite(label[i].imag()))
      throw Error(std::string("metrics (") + what + "): label holds NaN/Inf at element " + std::to_string(i));
    peak = std::max(peak, magnitude(label[i]));
  }
  if (peak == 0.0)
    throw Error(std::string("metrics (") + what + "): the label is all zero, so relative L1 and PSNR are undefined");
  return peak;
}

double l1_unchecked(const cfloat* pred, const cfloat* label, std::size_t n, double peak, const MetricOptions& o) {
  const double floor = o.l1_floor_relative * peak;
  double sum = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double dr = static_cast<double>(pred[i].real()) - static_cast<double>(label[i].real());
    const double di = static_cast<double>(pred[i].imag()) - static_cast<double>(label[i].imag());
    sum += magnitude(dr, di) / std::max(magnitude(label[i]), floor);
  }
  return sum / static_cast<double>(n);
}

double psnr_unchecked(const cfloat* pred, const cfloat* label, std::size_t n, double peak, const MetricOptions& o) {
  double sum = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double dr = static_cast<double>(pred[i].real()) - static_cast<double>(label[i].real());
    const double di = static_cast<double>(pred[i].imag()) - static_cast<double>(label[i].imag());
    sum += dr * dr + di * di;
  }
  if (sum == 0.0) return o.psnr_max_db;
  const double mse = sum / static_cast<double>(n);
  return std::min(o.psnr_max_db, 10.0 * std::log10(peak * peak / mse));
}

int checked_nfft(std::size_t channels, int nfft) {
  if (channels == 0) throw Error("beamformer_space: the cube has no channels");
  if (channels > static_cast<std::size_t>(INT_MAX)) throw Error("beamformer_space: too many channels");
  if (nfft == 0) return static_cast<int>(channels);
  if (nfft < static_cast<int>(channels))
    throw Error("beamformer_space: nfft " + std::to_string(nfft) + " is below the channel count " +
                std::to_string(channels) + " (0 = channel count)");
  return nfft;
}

// FFT over the channel axis, zero-padded to nfft, uncentred (bin k = frequency k).
Array3<cfloat> channel_fft(const Array3<cfloat>& cube, int nfft) {
  const std::size_t channels = cube.dim(0), cells = cube.dim(1) * cube.dim(2);
  const int n = checked_nfft(channels, nfft);
  Array3<cfloat> out(static_cast<std::size_t>(n), cube.dim(1), cube.dim(2));
  if (cells == 0) return out;
  if (cells > static_cast<std::size_t>(INT_MAX)) throw Error("beamformer_space: too many range-Doppler cells");
  std::copy(cube.data(), cube.data() + cube.size(), out.data());
  FftLayout layout;
  layout.n = n;
  layout.howmany = static_cast<int>(cells);
  layout.in_stride = layout.out_stride = static_cast<int>(cells);
  layout.in_dist = layout.out_dist = 1;
  fft_c2c(out.data(), out.data(), layout);
  return out;
}

}  // namespace

double l1_relative(const cfloat* pred, const cfloat* label, std::size_t n, const MetricOptions& options) {
  const double peak = checked_peak(pred, label, n, options, "L1");
  return l1_unchecked(pred, label, n, peak, options);
}

double psnr_db(const cfloat* pred, const cfloat* label, std::size_t n, const MetricOptions& options) {
  const double peak = checked_peak(pred, label, n, options, "PSNR");
  return psnr_unchecked(pred, label, n, peak, options);
}

Array3<cfloat> beamformer_space(const Array3<cfloat>& cube, int nfft) {
  const Array3<cfloat> spectrum = channel_fft(cube, nfft);
  const std::size_t n = spectrum.dim(0), plane = spectrum.dim(1) * spectrum.dim(2);
  Array3<cfloat> out(n, spectrum.dim(1), spectrum.dim(2));
  const std::size_t half = n / 2;
  // The beam axis is outermost, so centring moves whole planes: out bin k = frequency k - n/2.
  for (std::size_t k = 0; k < n; ++k) {
    const cfloat* src = spectrum.plane((k + n - half) % n);
    std::copy(src, src + plane, out.plane(k));
  }
  return out;
}

ReconstructionMetrics reconstruction_metrics(const Array3<cfloat>& pred, const Array3<cfloat>& label,
                                             const std::vector<int>& evaluated_channels, int beam_nfft,
                                             const MetricOptions& options) {
  if (pred.dim(0) != label.dim(0) || pred.dim(1) != label.dim(1) || pred.dim(2) != label.dim(2))
    throw Error("reconstruction_metrics: prediction shape " + shape_text(pred) + " differs from label shape " +
                shape_text(label));
  const std::size_t channels = label.dim(0), plane = label.dim(1) * label.dim(2);
  if (plane == 0) throw Error("reconstruction_metrics: the cubes have no range-Doppler cells " + shape_text(label));
  if (evaluated_channels.empty()) throw Error("reconstruction_metrics: evaluated_channels is empty");
  std::vector<bool> seen(channels, false);
  for (int c : evaluated_channels) {
    if (c < 0 || static_cast<std::size_t>(c) >= channels)
      throw Error("reconstruction_metrics: evaluated channel " + std::to_string(c) + " is outside [0, " +
                  std::to_string(channels) + ")");
    if (seen[static_cast<std::size_t>(c)])
      throw Error("reconstruction_metrics: evaluated channel " + std::to_string(c) + " is listed twice");
    seen[static_cast<std::size_t>(c)] = true;
  }
  // Validate everything (NaN anywhere, all-zero label planes) before the FFT.
  checked_peak(pred.data(), label.data(), label.size(), options, "whole cube");

  ReconstructionMetrics m;
  for (int c : evaluated_channels) {
    const cfloat* p = pred.plane(static_cast<std::size_t>(c));
    const cfloat* l = label.plane(static_cast<std::size_t>(c));
    const std::string what = "range-Doppler, channel " + std::to_string(c);
    const double peak = checked_peak(p, l, plane, options, what.c_str());
    m.rd_l1 += l1_unchecked(p, l, plane, peak, options);
    m.rd_psnr_db += psnr_unchecked(p, l, plane, peak, options);
  }
  m.rd_l1 /= static_cast<double>(evaluated_channels.size());
  m.rd_psnr_db /= static_cast<double>(evaluated_channels.size());

  // Global metrics are invariant to the order of the beam bins, so the uncentred spectrum serves.
  const Array3<cfloat> pred_bf = channel_fft(pred, beam_nfft), label_bf = channel_fft(label, beam_nfft);
  const double peak = checked_peak(pred_bf.data(), label_bf.data(), label_bf.size(), options, "beamformer");
  m.bf_l1 = l1_unchecked(pred_bf.data(), label_bf.data(), label_bf.size(), peak, options);
  m.bf_psnr_db = psnr_unchecked(pred_bf.data(), label_bf.data(), label_bf.size(), peak, options);
  return m;
}

void MetricsAccumulator::add(const ReconstructionMetrics& frame) {
  for (double v : {frame.rd_l1, frame.rd_psnr_db, frame.bf_l1, frame.bf_psnr_db})
    if (!std::isfinite(v)) throw Error("MetricsAccumulator: frame metric is NaN/Inf");
  sum_.rd_l1 += frame.rd_l1;
  sum_.rd_psnr_db += frame.rd_psnr_db;
  sum_.bf_l1 += frame.bf_l1;
  sum_.bf_psnr_db += frame.bf_psnr_db;
  ++count_;
}

void MetricsAccumulator::merge(const MetricsAccumulator& other) {
  sum_.rd_l1 += other.sum_.rd_l1;
  sum_.rd_psnr_db += other.sum_.rd_psnr_db;
  sum_.bf_l1 += other.sum_.bf_l1;
  sum_.bf_psnr_db += other.sum_.bf_psnr_db;
  count_ += other.count_;
}

ReconstructionMetrics MetricsAccumulator::mean() const {
  if (count_ == 0) throw Error("MetricsAccumulator: mean of zero frames");
  const double n = static_cast<double>(count_);
  return {sum_.rd_l1 / n, sum_.rd_psnr_db / n, sum_.bf_l1 / n, sum_.bf_psnr_db / n};
}

}  // namespace r2s2
