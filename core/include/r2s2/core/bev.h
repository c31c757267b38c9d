#pragma once
// Bird's-eye view: resampling a polar range-azimuth map onto a Cartesian grid in the radar's ground plane.
// x = R sin(az) points right, y = R cos(az) points forward (along the boresight, -Z in the radar frame).
#include <vector>

#include "r2s2/core/array.h"
#include "r2s2/core/radar_config.h"

namespace r2s2 {

struct BevOptions {
  double x_half_width_m = 0.0;  // m, image spans x in [-half, +half]; 0 = covered range; default 0
  double y_max_m = 0.0;         // m, image spans y in [0, y_max]; 0 = covered range; default 0
  double pixel_m = 0.0;         // m, square pixel edge; 0 = range resolution; default 0
  float fill = 0.0f;            // value of pixels outside the covered sector (NaN allowed); default 0
  int threads = 0;              // worker threads; 0 = all cores; default 0
};

struct BevImage {
  Array2<float> image;    // (row, col): row 0 = farthest (top), col 0 = leftmost
  double x_min_m = 0.0;   // m, left edge of column 0
  double x_max_m = 0.0;   // m, right edge of the last column
  double y_min_m = 0.0;   // m, bottom edge of the last row (0: the radar)
  double y_max_m = 0.0;   // m, top edge of row 0
  double pixel_m = 0.0;   // m, pixel edge; pixel (i, j) centre: (x_min + (j + 0.5) p, y_max - (i + 0.5) p)
};

// ra: (range bin, azimuth bin) map, range bin k at k * range_resolution_m; azimuth_rad: the azimuth of each
// column, strictly increasing, within [-pi, pi]. The covered sector is 0 <= R <= (range bins - 1) * resolution,
// azimuth_rad.front() <= az <= azimuth_rad.back(); inside it each pixel centre is interpolated bilinearly in
// (range, azimuth), outside it gets options.fill. The extents are rounded up to whole pixels (x symmetric).
// Throws r2s2::Error on fewer than 2 range or azimuth bins, a size mismatch, a non-increasing or non-finite
// azimuth axis, a non-finite map value, or bad options.
BevImage polar_to_cartesian(const RangeAzimuthMap& ra, double range_resolution_m,
                            const std::vector<double>& azimuth_rad, const BevOptions& options);

// The bird's-eye view eval and infer draw of a ULA range-Doppler cube (ULA position, range, Doppler): channel_fft
// over the positions (nfft bins, unwindowed), power summed over Doppler, the bins that are a direction
// (|sin az| <= 1 on fft_sine_axis) resampled by polar_to_cartesian with default options and fill NaN.
struct UlaBirdsEye {
  BevImage bev;
  // The range-azimuth power the view was resampled from, as images show it: row 0 the farthest range bin;
  // columns in increasing azimuth, from the first used bin (az_min_deg) to the last (az_max_deg).
  RangeAzimuthMap range_azimuth;
  double az_min_deg = 0.0, az_max_deg = 0.0;
  double range_max_m = 0.0;  // m, range bins times the range resolution
};
UlaBirdsEye ula_birds_eye(const Array3<cfloat>& ula_rd, const RadarConfig& radar, int nfft);

}  // namespace r2s2
