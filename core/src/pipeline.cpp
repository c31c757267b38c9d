// The per-frame processing chain of `r2s2 process` (pipeline.h): range-Doppler, beamforming,
// detection and the frame's images.
#include "r2s2/core/constants.h"
#include "r2s2/core/pipeline.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "r2s2/core/image.h"
#include "r2s2/core/io_util.h"
#include "r2s2/core/npy.h"

namespace r2s2 {

namespace {

ProcessOptions with_threads(ProcessOptions o) {
  if (o.threads != 0) {
    o.range_doppler.threads = o.threads;
    o.beamform.threads = o.threads;
    o.detection.threads = o.threads;
  }
  return o;
}


// Colour-scale top: a high percentile of the finite positive cells rather than the maximum, so one
// saturating return (Tx-to-Rx leakage at range zero) does not push the whole scene to the bottom colour.
double robust_top_db(const Array2<float>& power) {
  constexpr double kTopPercentile = 0.9995;
  std::vector<float> v;
  v.reserve(power.size());
  for (std::size_t i = 0; i < power.size(); ++i)
    if (std::isfinite(power.data()[i]) && power.data()[i] > 0) v.push_back(power.data()[i]);
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(kTopPercentile * static_cast<double>(v.size())));
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return 10.0 * std::log10(static_cast<double>(v[k]));
}

// Data areas narrower than this (pixels) are stretched so thin maps (32 Doppler bins) stay readable.
constexpr int kMinPlotWidth = 360;

}  // namespace

FrameProcessor::FrameProcessor(const RadarConfig& radar, const ProcessOptions& options)
    : config_(radar), options_(with_threads(options)), range_doppler_(radar, options_.range_doppler) {}

ProcessedFrame FrameProcessor::process(const AdcCube& adc) const {
  ProcessedFrame f;
  f.range_doppler = range_doppler_.process(adc, &f.tdm);
  f.range_doppler_power = range_doppler_power(f.range_doppler);
  RangeAzimuthMap full = range_azimuth_map(f.range_doppler, config_, options_.beamformer, options_.beamform);
  const std::vector<double> axis = azimuth_axis_rad(config_, options_.beamformer, options_.beamform);
  // FFT bins beyond |sin(az)| = 1 (element pitch under lambda/2) are not directions: keep the real ones.
  std::vector<std::size_t> keep;
  for (std::size_t a = 0; a < axis.size(); ++a)
    if (std::isfinite(axis[a])) keep.push_back(a);
  f.range_azimuth = RangeAzimuthMap(full.rows(), keep.size());
  for (std::size_t r = 0; r < full.rows(); ++r)
    for (std::size_t i = 0; i < keep.size(); ++i) f.range_azimuth(r, i) = full(r, keep[i]);
  for (std::size_t a : keep) f.azimuth_axis_rad.push_back(axis[a]);
  const BeamformerKind kind = options_.beamformer;
  const BeamformOptions bf = options_.beamform;
  const RadarConfig& radar = config_;
  const int max_targets = options_.detection.max_targets_per_cell;
  AngleEstimator estimator = [&radar, kind, bf, max_targets](const std::vector<cfloat>& cell) {
    return estimate_azimuths(cell, radar, kind, bf, max_targets);
  };
  f.detections = detect_targets(f.range_doppler, config_, estimator, options_.detection);
  if (f.tdm.applied) apply_tdm_velocities(f.detections, f.tdm.hypothesis, config_);
  f.bev = polar_to_cartesian(f.range_azimuth, config_.range_resolution_m(), f.azimuth_axis_rad, options_.bev);
  return f;
}

void write_processed_frame(const std::string& dir, const ProcessedFrame& f, const RadarConfig& radar) {
  make_directories(dir);
  write_cube_npy(dir + "/rd.npy", f.range_doppler);
  write_text_atomic(dir + "/detections.json", detections_to_json(f.detections));

  const double vmax = radar.max_velocity_mps(), vres = radar.velocity_resolution_mps();
  const std::size_t nr = f.range_doppler_power.rows(), nd = f.range_doppler_power.cols();
  // Heat maps draw row 0 at the top: flip range so far range is up.
  Array2<float> rd_img(nr, nd);
  for (std::size_t r = 0; r < nr; ++r)
    for (std::size_t d = 0; d < nd; ++d) rd_img(nr - 1 - r, d) = f.range_doppler_power(r, d);
  HeatmapOptions rd_opt;
  rd_opt.title = "range-Doppler (" + radar.name + ")";
  rd_opt.x_label = "radial velocity (m/s)";
  rd_opt.y_label = "range (m)";
  rd_opt.x_min = -vmax;
  rd_opt.x_max = -vmax + vres * static_cast<double>(nd);
  rd_opt.y_min = 0;
  rd_opt.y_max = radar.range_resolution_m() * static_cast<double>(nr);
  rd_opt.max_db = robust_top_db(rd_img);
  rd_opt.target_width = std::max<int>(kMinPlotWidth, static_cast<int>(2 * nd));
  rd_opt.target_height = std::min<int>(800, std::max<int>(360, static_cast<int>(2 * nr)));
  write_png(dir + "/rd.png", render_heatmap(rd_img, rd_opt));

  const std::size_t na = f.range_azimuth.cols();
  Array2<float> ra_img(nr, na);
  for (std::size_t r = 0; r < nr; ++r)
    for (std::size_t a = 0; a < na; ++a) ra_img(nr - 1 - r, a) = f.range_azimuth(r, a);
  HeatmapOptions ra_opt = rd_opt;
  ra_opt.title = "range-azimuth (" + radar.name + ")";
  ra_opt.x_label = "azimuth (deg)";
  ra_opt.x_min = f.azimuth_axis_rad.empty() ? -90 : f.azimuth_axis_rad.front() * kRadToDeg;
  ra_opt.x_max = f.azimuth_axis_rad.empty() ? 90 : f.azimuth_axis_rad.back() * kRadToDeg;
  ra_opt.max_db = robust_top_db(ra_img);
  ra_opt.target_width = std::max<int>(kMinPlotWidth, static_cast<int>(4 * na));
  write_png(dir + "/range_azimuth.png", render_heatmap(ra_img, ra_opt));

  HeatmapOptions bev_opt;
  bev_opt.title = "bird's-eye view (" + radar.name + ")";
  bev_opt.x_label = "x (m)";
  bev_opt.y_label = "y (m)";
  bev_opt.x_min = f.bev.x_min_m;
  bev_opt.x_max = f.bev.x_max_m;
  bev_opt.y_min = f.bev.y_min_m;
  bev_opt.y_max = f.bev.y_max_m;
  bev_opt.max_db = robust_top_db(f.bev.image);
  bev_opt.dynamic_range_db = 40;
  bev_opt.target_width = std::min<int>(900, static_cast<int>(f.bev.image.cols()));
  bev_opt.target_height = std::min<int>(450, static_cast<int>(f.bev.image.rows()));
  write_png(dir + "/bev.png", render_heatmap(f.bev.image, bev_opt));
}

}  // namespace r2s2
