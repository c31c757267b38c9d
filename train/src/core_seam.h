#pragma once
// The one seam between train and core's evaluation helpers (baselines.h, metrics.h, image.h). Only
// core_seam.cpp includes those headers, so an API change there touches one file. Builds whose core lacks
// them still train; evaluation and plots then report what is missing.
#include <string>
#include <vector>

#include "r2s2/core/array.h"

namespace r2s2::train::detail {

struct SeamMetrics {
  double rd_l1 = 0, rd_psnr_db = 0, bf_l1 = 0, bf_psnr_db = 0;
};

bool have_core_metrics();  // baselines.h and metrics.h are in this build
bool have_core_images();   // image.h is in this build

// Baseline names as metrics.json uses them: zero_fill, linear, cubic, burg.
const std::vector<std::string>& baseline_names();
// Fills the channels where known is false with the named core baseline (ULA cube, in place).
void reconstruct_baseline(Array3<cfloat>& cube, const std::vector<bool>& known, const std::string& method, int threads);
// Paper metrics of one frame (core's reconstruction_metrics).
SeamMetrics frame_metrics(const Array3<cfloat>& pred, const Array3<cfloat>& label, const std::vector<int>& evaluated,
                          int beam_nfft);
// Core's beamformer representation (beam bin, range, Doppler), for images.
Array3<cfloat> beam_space(const Array3<cfloat>& cube, int nfft);

struct CurveSeries {
  std::string name;
  std::vector<double> x, y;
};
// Line plot PNG (log y). Returns false (and writes nothing) when image.h is not in this build.
bool write_line_plot(const std::string& path, const std::vector<CurveSeries>& series, const std::string& title,
                     const std::string& x_label, const std::string& y_label);

struct MapPlot {
  std::string title, x_label, y_label;
  double x_min = 0, x_max = 1, y_min = 0, y_max = 1;  // outer cell edges in axis units
  double dynamic_range_db = 60;
  double max_db = 0;       // top of the colour scale; used when use_max_db
  bool use_max_db = false;
};
// Heat map PNG of linear power (rows drawn top to bottom). Returns false when image.h is missing.
bool write_power_map(const std::string& path, const Array2<float>& power, const MapPlot& plot);

}  // namespace r2s2::train::detail
