// The paper's reconstruction metrics (metrics.h): L1 in both readings, PSNR, signal-cell L1 and
// noise leak, in range-Doppler and beamformer space.
#include "r2s2/core/constants.h"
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
  if (!std::isfinite(o.signal_over_noise_db))
    throw Error("metrics: signal_over_noise_db must be finite, got " + std::to_string(o.signal_over_noise_db));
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

double error_magnitude(cfloat p, cfloat l) {
  return magnitude(static_cast<double>(p.real()) - static_cast<double>(l.real()),
                   static_cast<double>(p.imag()) - static_cast<double>(l.imag()));
}

// sum |p - l| / sum |l| (the label sum is > 0 once checked_peak passed).
double ratio_unchecked(const cfloat* pred, const cfloat* label, std::size_t n) {
  double num = 0.0, den = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    num += error_magnitude(pred[i], label[i]);
    den += magnitude(label[i]);
  }
  return num / den;
}

double power(cfloat v) {
  const double re = v.real(), im = v.imag();
  return re * re + im * im;
}

// Upper median of the powers, / ln 2 (see metrics.h).
double noise_from_powers(std::vector<double>& powers) {
  const std::size_t mid = powers.size() / 2;
  std::nth_element(powers.begin(), powers.begin() + static_cast<std::ptrdiff_t>(mid), powers.end());
  return powers[mid] / kLn2;
}

double signal_threshold(double noise_power, const MetricOptions& o) {
  return noise_power * std::pow(10.0, o.signal_over_noise_db / 10.0);
}

// Channel list in [0, channels), non-empty, no duplicates.
void check_channels(const std::vector<int>& list, std::size_t channels, const char* what) {
  if (list.empty()) throw Error(std::string(what) + ": the channel list is empty");
  std::vector<bool> seen(channels, false);
  for (int c : list) {
    if (c < 0 || static_cast<std::size_t>(c) >= channels)
      throw Error(std::string(what) + ": channel " + std::to_string(c) + " is outside [0, " + std::to_string(channels) +
                  ")");
    if (seen[static_cast<std::size_t>(c)])
      throw Error(std::string(what) + ": channel " + std::to_string(c) + " is listed twice");
    seen[static_cast<std::size_t>(c)] = true;
  }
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

double l1_norm_ratio(const cfloat* pred, const cfloat* label, std::size_t n, const MetricOptions& options) {
  checked_peak(pred, label, n, options, "L1 norm ratio");
  return ratio_unchecked(pred, label, n);
}

double psnr_db(const cfloat* pred, const cfloat* label, std::size_t n, const MetricOptions& options) {
  const double peak = checked_peak(pred, label, n, options, "PSNR");
  return psnr_unchecked(pred, label, n, peak, options);
}

double noise_power_estimate(const cfloat* x, std::size_t n) {
  if (n == 0) throw Error("noise_power_estimate: no values");
  if (!x) throw Error("noise_power_estimate: null data pointer");
  std::vector<double> p(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(x[i].real()) || !std::isfinite(x[i].imag()))
      throw Error("noise_power_estimate: NaN/Inf at element " + std::to_string(i));
    p[i] = power(x[i]);
  }
  return noise_from_powers(p);
}

double rd_noise_power(const Array3<cfloat>& label, const std::vector<int>& channels) {
  check_channels(channels, label.dim(0), "rd_noise_power");
  const std::size_t plane = label.dim(1) * label.dim(2);
  if (plane == 0) throw Error("rd_noise_power: the cube has no range-Doppler cells " + shape_text(label));
  std::vector<double> p;
  p.reserve(plane * channels.size());
  for (int c : channels) {
    const cfloat* l = label.plane(static_cast<std::size_t>(c));
    for (std::size_t i = 0; i < plane; ++i) {
      if (!std::isfinite(l[i].real()) || !std::isfinite(l[i].imag()))
        throw Error("rd_noise_power: NaN/Inf in channel " + std::to_string(c));
      p.push_back(power(l[i]));
    }
  }
  return noise_from_powers(p);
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
  const std::size_t plane = label.dim(1) * label.dim(2);
  if (plane == 0) throw Error("reconstruction_metrics: the cubes have no range-Doppler cells " + shape_text(label));
  check_channels(evaluated_channels, label.dim(0), "reconstruction_metrics (evaluated channels)");
  // Validate everything (NaN anywhere, all-zero label planes) before the FFT.
  checked_peak(pred.data(), label.data(), label.size(), options, "whole cube");

  ReconstructionMetrics m;
  const double rd_noise = rd_noise_power(label, evaluated_channels);
  const double rd_threshold = signal_threshold(rd_noise, options);
  double signal_sum = 0.0, leak_sum = 0.0;
  std::size_t signal_channels = 0, noise_cells = 0;
  for (int c : evaluated_channels) {
    const cfloat* p = pred.plane(static_cast<std::size_t>(c));
    const cfloat* l = label.plane(static_cast<std::size_t>(c));
    const std::string what = "range-Doppler, channel " + std::to_string(c);
    const double peak = checked_peak(p, l, plane, options, what.c_str());
    m.rd_l1 += ratio_unchecked(p, l, plane);
    m.rd_l1_cell += l1_unchecked(p, l, plane, peak, options);
    m.rd_psnr_db += psnr_unchecked(p, l, plane, peak, options);
    double num = 0.0, den = 0.0;
    for (std::size_t i = 0; i < plane; ++i) {
      if (power(l[i]) > rd_threshold) {
        num += error_magnitude(p[i], l[i]);
        den += magnitude(l[i]);
      } else {
        leak_sum += power(p[i]);
        ++noise_cells;
      }
    }
    if (den > 0.0) {
      signal_sum += num / den;
      ++signal_channels;
    }
  }
  const double channels = static_cast<double>(evaluated_channels.size());
  m.rd_l1 /= channels;
  m.rd_l1_cell /= channels;
  m.rd_psnr_db /= channels;
  if (signal_channels > 0) m.signal_rd_l1 = signal_sum / static_cast<double>(signal_channels);
  if (noise_cells > 0 && rd_noise > 0.0)
    m.noise_leak_db = 10.0 * std::log10(leak_sum / static_cast<double>(noise_cells) / rd_noise);  // -inf for zeros

  // Global metrics are invariant to the order of the beam bins, so the uncentred spectrum serves.
  const Array3<cfloat> pred_bf = channel_fft(pred, beam_nfft), label_bf = channel_fft(label, beam_nfft);
  const std::size_t cells = label_bf.size();
  const double peak = checked_peak(pred_bf.data(), label_bf.data(), cells, options, "beamformer");
  m.bf_l1 = ratio_unchecked(pred_bf.data(), label_bf.data(), cells);
  m.bf_l1_cell = l1_unchecked(pred_bf.data(), label_bf.data(), cells, peak, options);
  m.bf_psnr_db = psnr_unchecked(pred_bf.data(), label_bf.data(), cells, peak, options);
  const double bf_threshold = signal_threshold(noise_power_estimate(label_bf.data(), cells), options);
  double num = 0.0, den = 0.0;
  for (std::size_t i = 0; i < cells; ++i)
    if (power(label_bf.data()[i]) > bf_threshold) {
      num += error_magnitude(pred_bf.data()[i], label_bf.data()[i]);
      den += magnitude(label_bf.data()[i]);
    }
  if (den > 0.0) m.signal_bf_l1 = num / den;
  return m;
}

Array3<cfloat> oracle_gated(const Array3<cfloat>& label, const std::vector<int>& predicted_channels,
                            const MetricOptions& options) {
  check_options(options);
  const double threshold = signal_threshold(rd_noise_power(label, predicted_channels), options);
  Array3<cfloat> out = label;
  const std::size_t plane = label.dim(1) * label.dim(2);
  for (int c : predicted_channels) {
    cfloat* o = out.plane(static_cast<std::size_t>(c));
    for (std::size_t i = 0; i < plane; ++i)
      if (!(power(o[i]) > threshold)) o[i] = cfloat(0, 0);
  }
  return out;
}

const std::vector<MetricField>& metric_fields() {
  using R = ReconstructionMetrics;
  static const std::vector<MetricField> fields = {
      {"rd_l1", &R::rd_l1, false},
      {"bf_l1", &R::bf_l1, false},
      {"rd_l1_cell", &R::rd_l1_cell, false},
      {"bf_l1_cell", &R::bf_l1_cell, false},
      {"signal_rd_l1", &R::signal_rd_l1, false},
      {"signal_bf_l1", &R::signal_bf_l1, false},
      {"noise_leak_db", &R::noise_leak_db, true},
      {"rd_psnr_db", &R::rd_psnr_db, false},
      {"bf_psnr_db", &R::bf_psnr_db, false},
  };
  return fields;
}

namespace {

// The value a frame contributes to a mean: linear power for dB figures, NaN when undefined. Throws on values
// no frame may carry.
double frame_value(const ReconstructionMetrics& frame, const MetricField& f) {
  const double v = frame.*(f.value);
  const std::string name = f.name;
  const bool may_be_undefined = name.rfind("signal_", 0) == 0 || f.power_db;
  if (std::isnan(v)) {
    if (may_be_undefined) return v;
    throw Error("metrics: frame figure " + name + " is NaN");
  }
  if (f.power_db) {
    if (v == std::numeric_limits<double>::infinity()) throw Error("metrics: frame figure " + name + " is +inf");
    return std::pow(10.0, v / 10.0);  // -inf dB -> 0
  }
  if (!std::isfinite(v)) throw Error("metrics: frame figure " + name + " is infinite");
  return v;
}

double from_value(double v, const MetricField& f) {
  if (!f.power_db || std::isnan(v)) return v;
  return 10.0 * std::log10(v);  // 0 -> -inf
}

}  // namespace

void MetricsAccumulator::add(const ReconstructionMetrics& frame) {
  const auto& fields = metric_fields();
  std::vector<double> v(fields.size());
  for (std::size_t k = 0; k < fields.size(); ++k) v[k] = frame_value(frame, fields[k]);  // all checks first
  if (sum_.empty()) sum_.assign(fields.size(), 0.0), defined_.assign(fields.size(), 0.0);
  for (std::size_t k = 0; k < fields.size(); ++k)
    if (!std::isnan(v[k])) sum_[k] += v[k], defined_[k] += 1.0;
  ++count_;
}

void MetricsAccumulator::merge(const MetricsAccumulator& other) {
  if (other.count_ == 0) return;
  if (sum_.empty()) sum_.assign(other.sum_.size(), 0.0), defined_.assign(other.sum_.size(), 0.0);
  for (std::size_t k = 0; k < sum_.size(); ++k) sum_[k] += other.sum_[k], defined_[k] += other.defined_[k];
  count_ += other.count_;
}

ReconstructionMetrics MetricsAccumulator::mean() const {
  if (count_ == 0) throw Error("MetricsAccumulator: mean of zero frames");
  const auto& fields = metric_fields();
  ReconstructionMetrics m;
  for (std::size_t k = 0; k < fields.size(); ++k)
    m.*(fields[k].value) =
        defined_[k] > 0 ? from_value(sum_[k] / defined_[k], fields[k]) : std::numeric_limits<double>::quiet_NaN();
  return m;
}

MetricsSummary summarise_metrics(const std::vector<ReconstructionMetrics>& frames,
                                 const std::vector<std::string>& groups, const BootstrapOptions& options) {
  if (frames.empty()) throw Error("summarise_metrics: no frames");
  if (groups.size() != frames.size())
    throw Error("summarise_metrics: " + std::to_string(groups.size()) + " group names for " +
                std::to_string(frames.size()) + " frames");
  const auto& fields = metric_fields();
  std::vector<std::vector<double>> series(fields.size(), std::vector<double>(frames.size()));
  MetricsAccumulator acc;
  for (std::size_t f = 0; f < frames.size(); ++f) {
    acc.add(frames[f]);
    for (std::size_t k = 0; k < fields.size(); ++k) series[k][f] = frame_value(frames[f], fields[k]);
  }
  const std::vector<BootstrapInterval> ci = bootstrap_mean(series, groups, options);
  MetricsSummary s;
  s.mean = acc.mean();
  for (std::size_t k = 0; k < fields.size(); ++k) {
    s.ci_lo.*(fields[k].value) = from_value(ci[k].lo, fields[k]);
    s.ci_hi.*(fields[k].value) = from_value(ci[k].hi, fields[k]);
  }
  s.frames = frames.size();
  std::vector<std::string> distinct = groups;
  std::sort(distinct.begin(), distinct.end());
  s.groups = static_cast<std::size_t>(std::unique(distinct.begin(), distinct.end()) - distinct.begin());
  return s;
}

}  // namespace r2s2
