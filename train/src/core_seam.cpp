#include "core_seam.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "r2s2/core/constants.h"
#include "r2s2/core/baselines.h"
#include "r2s2/core/beamform.h"
#include "r2s2/core/bev.h"
#include "r2s2/core/error.h"
#include "r2s2/core/image.h"
#include "r2s2/core/metrics.h"

namespace r2s2::train::detail {

const std::vector<std::string>& baseline_names() {
  static const std::vector<std::string> names = {"zero_fill", "linear", "cubic", "burg", "plane_wave"};
  return names;
}

void reconstruct_baseline(Array3<cfloat>& cube, const std::vector<bool>& known, const std::string& method, int threads) {
  ReconstructionOptions o;
  o.threads = threads;
  reconstruct_channels(cube, known, parse_reconstruction(method), o);
}

void reconstruct_baseline(Array3<cfloat>& cube, const std::vector<bool>& known, const std::string& method, int threads,
                          const RadarConfig& radar) {
  ReconstructionOptions o;
  o.threads = threads;
  set_tdm_slots(o, radar);
  if (o.tdm_slot_of_channel.size() != cube.dim(0))
    throw Error("baseline " + method + ": radar '" + radar.name + "' has a " +
                std::to_string(o.tdm_slot_of_channel.size()) + "-channel azimuth ULA but the cube has " +
                std::to_string(cube.dim(0)) + " channels");
  reconstruct_channels(cube, known, parse_reconstruction(method), o);
}

namespace {

SeamMetrics to_seam(const ReconstructionMetrics& m) {
  SeamMetrics s;
  s.rd_l1 = m.rd_l1, s.rd_psnr_db = m.rd_psnr_db, s.bf_l1 = m.bf_l1, s.bf_psnr_db = m.bf_psnr_db;
  s.rd_l1_cell = m.rd_l1_cell, s.bf_l1_cell = m.bf_l1_cell;
  s.signal_rd_l1 = m.signal_rd_l1, s.signal_bf_l1 = m.signal_bf_l1, s.noise_leak_db = m.noise_leak_db;
  return s;
}

ReconstructionMetrics from_seam(const SeamMetrics& s) {
  ReconstructionMetrics m;
  m.rd_l1 = s.rd_l1, m.rd_psnr_db = s.rd_psnr_db, m.bf_l1 = s.bf_l1, m.bf_psnr_db = s.bf_psnr_db;
  m.rd_l1_cell = s.rd_l1_cell, m.bf_l1_cell = s.bf_l1_cell;
  m.signal_rd_l1 = s.signal_rd_l1, m.signal_bf_l1 = s.signal_bf_l1, m.noise_leak_db = s.noise_leak_db;
  return m;
}

MetricOptions metric_options(double signal_over_noise_db) {
  MetricOptions o;
  o.signal_over_noise_db = signal_over_noise_db;
  return o;
}

}  // namespace

SeamMetrics frame_metrics(const Array3<cfloat>& pred, const Array3<cfloat>& label, const std::vector<int>& evaluated,
                          int beam_nfft, double signal_over_noise_db) {
  return to_seam(reconstruction_metrics(pred, label, evaluated, beam_nfft, metric_options(signal_over_noise_db)));
}

Array3<cfloat> oracle_gated_prediction(const Array3<cfloat>& label, const std::vector<int>& evaluated,
                                       double signal_over_noise_db) {
  return oracle_gated(label, evaluated, metric_options(signal_over_noise_db));
}

SeamSummary summarise_frames(const std::vector<SeamMetrics>& frames, const std::vector<std::string>& groups,
                             int resamples, std::uint64_t seed) {
  std::vector<ReconstructionMetrics> m;
  m.reserve(frames.size());
  for (const auto& f : frames) m.push_back(from_seam(f));
  BootstrapOptions o;
  o.resamples = resamples;
  o.seed = seed;
  o.confidence = kIntervalConfidence;
  const MetricsSummary s = summarise_metrics(m, groups, o);
  return {to_seam(s.mean), to_seam(s.ci_lo), to_seam(s.ci_hi), static_cast<int>(s.groups)};
}

void write_line_plot(const std::string& path, const std::vector<CurveSeries>& series, const std::string& title,
                     const std::string& x_label, const std::string& y_label) {
  std::vector<LineSeries> lines;
  for (const auto& s : series) lines.push_back({s.name, s.x, s.y});
  LinePlotOptions o;
  o.title = title;
  o.x_label = x_label;
  o.y_label = y_label;
  o.log_y = true;
  write_png(path, render_line_plot(lines, o));
}

void write_power_map(const std::string& path, const Array2<float>& power, const MapPlot& plot) {
  HeatmapOptions o;
  o.title = plot.title;
  o.x_label = plot.x_label;
  o.y_label = plot.y_label;
  o.x_min = plot.x_min;
  o.x_max = plot.x_max;
  o.y_min = plot.y_min;
  o.y_max = plot.y_max;
  o.dynamic_range_db = plot.dynamic_range_db;
  if (plot.use_max_db) o.max_db = plot.max_db;
  o.input_is_power = true;
  o.target_width = std::max<int>(240, static_cast<int>(power.cols()) * 2);
  o.target_height = std::max<int>(240, static_cast<int>(power.rows()) * 2);
  write_png(path, render_heatmap(power, o));
}

BirdsEye birds_eye(const Array3<cfloat>& ula_rd, const RadarConfig& radar, int nfft) {
  const Array3<cfloat> bf = channel_fft(ula_rd, nfft);  // (bin, range, Doppler), increasing azimuth
  const int bins = static_cast<int>(bf.dim(0)), ranges = static_cast<int>(bf.dim(1)), dopplers = static_cast<int>(bf.dim(2));
  const std::vector<double> sines = fft_sine_axis(radar, bins);
  std::vector<int> used;
  std::vector<double> azimuth;
  for (int k = 0; k < bins; ++k)
    if (std::abs(sines[k]) <= 1.0) {
      used.push_back(k);
      azimuth.push_back(std::asin(sines[k]));
    }
  RangeAzimuthMap ra(static_cast<std::size_t>(ranges), used.size(), 0.0f);
  for (std::size_t a = 0; a < used.size(); ++a)
    for (int r = 0; r < ranges; ++r) {
      double s = 0;
      for (int d = 0; d < dopplers; ++d) s += std::norm(bf(used[a], r, d));
      ra(r, a) = static_cast<float>(s);
    }
  BevOptions o;
  o.fill = std::numeric_limits<float>::quiet_NaN();
  const BevImage img = polar_to_cartesian(ra, radar.range_resolution_m(), azimuth, o);
  BirdsEye out{img.image, img.x_min_m, img.x_max_m, img.y_min_m, img.y_max_m, {}, 0, 0, 0};
  out.range_azimuth = Array2<float>(ra.rows(), ra.cols(), 0.0f);
  for (std::size_t r = 0; r < ra.rows(); ++r)
    std::copy(&ra(r, 0), &ra(r, 0) + ra.cols(), &out.range_azimuth(ra.rows() - 1 - r, 0));
  if (!azimuth.empty()) out.az_min_deg = azimuth.front() * kRadToDeg, out.az_max_deg = azimuth.back() * kRadToDeg;
  out.range_max_m = static_cast<double>(ranges) * radar.range_resolution_m();
  return out;
}

double max_db(const Array2<float>& power) {
  float m = 0;
  for (std::size_t i = 0; i < power.size(); ++i)
    if (std::isfinite(power.data()[i])) m = std::max(m, power.data()[i]);
  return m > 0 ? 10.0 * std::log10(m) : 0.0;
}

}  // namespace r2s2::train::detail
