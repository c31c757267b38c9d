#pragma once
// The one seam between train and core's evaluation and imaging helpers (baselines.h, metrics.h, image.h,
// beamform.h, bev.h): only core_seam.cpp includes them, so an API change there touches one file.
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "r2s2/core/array.h"
#include "r2s2/core/radar_config.h"

namespace r2s2::train::detail {

// One frame's (or a mean's) figures, as core's ReconstructionMetrics (metrics.h documents each). NaN: undefined.
struct SeamMetrics {
  double rd_l1 = 0, rd_psnr_db = 0, bf_l1 = 0, bf_psnr_db = 0;
  double rd_l1_cell = 0, bf_l1_cell = 0;
  double signal_rd_l1 = std::numeric_limits<double>::quiet_NaN();
  double signal_bf_l1 = std::numeric_limits<double>::quiet_NaN();
  double noise_leak_db = std::numeric_limits<double>::quiet_NaN();
};

// Baseline names as metrics.json uses them: zero_fill, linear, cubic, burg, plane_wave.
const std::vector<std::string>& baseline_names();
// Fills the channels where known is false with the named core baseline (ULA cube, in place). Without the radar
// the TDM-aware baselines (burg, plane_wave) see no TDM slot structure.
void reconstruct_baseline(Array3<cfloat>& cube, const std::vector<bool>& known, const std::string& method, int threads);
// The same with the TDM slot of each azimuth-ULA channel taken from the radar (the cube must be its ULA cube).
void reconstruct_baseline(Array3<cfloat>& cube, const std::vector<bool>& known, const std::string& method, int threads,
                          const RadarConfig& radar);
// Paper metrics of one frame (core's reconstruction_metrics); signal cells lie signal_over_noise_db above the noise.
SeamMetrics frame_metrics(const Array3<cfloat>& pred, const Array3<cfloat>& label, const std::vector<int>& evaluated,
                          int beam_nfft, double signal_over_noise_db);
// The oracle_gated reference prediction (core's oracle_gated) with evaluated as the predicted channels.
Array3<cfloat> oracle_gated_prediction(const Array3<cfloat>& label, const std::vector<int>& evaluated,
                                       double signal_over_noise_db);
constexpr double kIntervalConfidence = 0.95;  // the level of every *_ci95
// Means over frames and group-bootstrap kIntervalConfidence intervals (core's summarise_metrics); groups[f] is
// frame f's group.
struct SeamSummary {
  SeamMetrics mean, lo, hi;
  int groups = 0;
};
SeamSummary summarise_frames(const std::vector<SeamMetrics>& frames, const std::vector<std::string>& groups,
                             int resamples, std::uint64_t seed);

struct CurveSeries {
  std::string name;
  std::vector<double> x, y;
};
// Line plot PNG with a logarithmic y axis.
void write_line_plot(const std::string& path, const std::vector<CurveSeries>& series, const std::string& title,
                     const std::string& x_label, const std::string& y_label);

struct MapPlot {
  std::string title, x_label, y_label;
  double x_min = 0, x_max = 1, y_min = 0, y_max = 1;  // outer cell edges in axis units
  double dynamic_range_db = 60;
  double max_db = 0;        // top of the colour scale, used when use_max_db
  bool use_max_db = false;  // false: the map's own maximum
};
// Heat map PNG of linear power; row 0 is drawn at the top. NaN cells are grey.
void write_power_map(const std::string& path, const Array2<float>& power, const MapPlot& plot);

// Bird's-eye view of a ULA cube (ULA position, range, Doppler): FFT over the channels (nfft bins), power
// summed over Doppler, resampled onto a Cartesian grid (row 0 farthest). Outside the covered sector: NaN.
struct BirdsEye {
  Array2<float> power;
  double x_min = 0, x_max = 0, y_min = 0, y_max = 0;  // m
  // The range-azimuth power it was resampled from: rows range (far range first, as images show it), columns
  // increasing azimuth from az_min_deg to az_max_deg; range_max_m is the far edge of the top row.
  Array2<float> range_azimuth;
  double az_min_deg = 0, az_max_deg = 0, range_max_m = 0;
};
BirdsEye birds_eye(const Array3<cfloat>& ula_rd, const RadarConfig& radar, int nfft);

// Largest finite value of a power map in dB (0 for an empty map).
double max_db(const Array2<float>& power);

}  // namespace r2s2::train::detail
