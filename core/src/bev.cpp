// Bird's-eye views (bev.h): range-azimuth maps resampled onto a Cartesian ground grid.
#include "r2s2/core/constants.h"
#include "r2s2/core/bev.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "r2s2/core/beamform.h"
#include "r2s2/core/error.h"
#include "r2s2/core/parallel.h"

namespace r2s2 {

namespace {
constexpr double kMaxPixels = 1e8;         // a larger image is almost surely a unit mistake
constexpr double kExtentRounding = 1e-9;  // relative slack so 128 m / 0.25 m gives 512 pixels, not 513
constexpr double kSectorSlack = 1e-12;    // relative slack on the sector edges (pixel centres on a bin)

double checked_extent(double v, const char* name) {
  if (!std::isfinite(v) || v < 0.0)
    throw Error(std::string("BEV: ") + name + " must be finite and >= 0, got " + std::to_string(v));
  return v;
}
}  // namespace

BevImage polar_to_cartesian(const RangeAzimuthMap& ra, double range_resolution_m,
                            const std::vector<double>& azimuth_rad, const BevOptions& options) {
  const std::size_t R = ra.rows(), A = ra.cols();
  if (R < 2 || A < 2)
    throw Error("BEV: range-azimuth map is " + std::to_string(R) + " x " + std::to_string(A) +
                "; it needs at least 2 range and 2 azimuth bins");
  if (azimuth_rad.size() != A)
    throw Error("BEV: " + std::to_string(azimuth_rad.size()) + " azimuths given for a map with " + std::to_string(A) +
                " azimuth bins");
  for (std::size_t j = 0; j < A; ++j) {
    if (!std::isfinite(azimuth_rad[j]) || std::abs(azimuth_rad[j]) > kPi)
      throw Error("BEV: azimuth " + std::to_string(j) + " (" + std::to_string(azimuth_rad[j]) +
                  " rad) is not finite or outside [-pi, pi]");
    if (j > 0 && !(azimuth_rad[j] > azimuth_rad[j - 1]))
      throw Error("BEV: the azimuth axis must increase strictly, but bin " + std::to_string(j) + " is not above bin " +
                  std::to_string(j - 1));
  }
  if (!std::isfinite(range_resolution_m) || range_resolution_m <= 0.0)
    throw Error("BEV: range resolution must be finite and > 0, got " + std::to_string(range_resolution_m));
  for (std::size_t i = 0; i < ra.size(); ++i)
    if (!std::isfinite(ra.data()[i]))
      throw Error("BEV: range-azimuth map value at (range " + std::to_string(i / A) + ", azimuth " +
                  std::to_string(i % A) + ") is not finite");

  const double covered_range = static_cast<double>(R - 1) * range_resolution_m;
  double half = checked_extent(options.x_half_width_m, "x_half_width_m");
  double y_top = checked_extent(options.y_max_m, "y_max_m");
  double pixel = checked_extent(options.pixel_m, "pixel_m");
  if (half == 0.0) half = covered_range;
  if (y_top == 0.0) y_top = covered_range;
  if (pixel == 0.0) pixel = range_resolution_m;
  const double cols_f = std::max(1.0, std::ceil(2.0 * half / pixel * (1.0 - kExtentRounding)));
  const double rows_f = std::max(1.0, std::ceil(y_top / pixel * (1.0 - kExtentRounding)));
  if (cols_f * rows_f > kMaxPixels)
    throw Error("BEV: a " + std::to_string(rows_f) + " x " + std::to_string(cols_f) + " image (pixel " +
                std::to_string(pixel) + " m) exceeds the limit of 1e8 pixels");

  BevImage out;
  const std::size_t rows = static_cast<std::size_t>(rows_f), cols = static_cast<std::size_t>(cols_f);
  out.image = Array2<float>(rows, cols, options.fill);
  out.pixel_m = pixel;
  out.x_min_m = -0.5 * cols_f * pixel;
  out.x_max_m = 0.5 * cols_f * pixel;
  out.y_min_m = 0.0;
  out.y_max_m = rows_f * pixel;

  const double az_lo = azimuth_rad.front(), az_hi = azimuth_rad.back();
  const double az_slack = kSectorSlack * std::max(1.0, az_hi - az_lo);
  const double range_limit = covered_range * (1.0 + kSectorSlack);
  parallel_for(rows, options.threads, [&](std::size_t i0, std::size_t i1) {
    for (std::size_t i = i0; i < i1; ++i) {
      const double y = out.y_max_m - (static_cast<double>(i) + 0.5) * pixel;
      float* dst = out.image.row(i);
      for (std::size_t j = 0; j < cols; ++j) {
        const double x = out.x_min_m + (static_cast<double>(j) + 0.5) * pixel;
        const double range = std::hypot(x, y), az = std::atan2(x, y);
        if (range > range_limit || az < az_lo - az_slack || az > az_hi + az_slack) continue;
        const double fr = std::min(range / range_resolution_m, static_cast<double>(R - 1));
        const std::size_t r0 = std::min(static_cast<std::size_t>(fr), R - 2);
        const double tr = fr - static_cast<double>(r0);
        const double a = std::clamp(az, az_lo, az_hi);
        const std::size_t upper = static_cast<std::size_t>(
            std::upper_bound(azimuth_rad.begin(), azimuth_rad.end(), a) - azimuth_rad.begin());
        const std::size_t a0 = std::min(upper == 0 ? 0 : upper - 1, A - 2);
        const double ta = (a - azimuth_rad[a0]) / (azimuth_rad[a0 + 1] - azimuth_rad[a0]);
        const double at_r0 = (1.0 - ta) * ra(r0, a0) + ta * ra(r0, a0 + 1);
        const double at_r1 = (1.0 - ta) * ra(r0 + 1, a0) + ta * ra(r0 + 1, a0 + 1);
        dst[j] = static_cast<float>((1.0 - tr) * at_r0 + tr * at_r1);
      }
    }
  });
  return out;
}

UlaBirdsEye ula_birds_eye(const Array3<cfloat>& ula_rd, const RadarConfig& radar, int nfft) {
  const Array3<cfloat> beams = channel_fft(ula_rd, nfft);  // (bin, range, Doppler), increasing azimuth
  const std::size_t bins = beams.dim(0), ranges = beams.dim(1), dopplers = beams.dim(2);
  const std::vector<double> sines = fft_sine_axis(radar, static_cast<int>(bins));
  std::vector<std::size_t> used;  // the bins that are a direction
  std::vector<double> azimuth;
  for (std::size_t k = 0; k < bins; ++k)
    if (std::abs(sines[k]) <= 1.0) {
      used.push_back(k);
      azimuth.push_back(std::asin(sines[k]));
    }
  RangeAzimuthMap ra(ranges, used.size(), 0.0f);
  for (std::size_t a = 0; a < used.size(); ++a)
    for (std::size_t r = 0; r < ranges; ++r) {
      double power = 0;
      for (std::size_t d = 0; d < dopplers; ++d) power += std::norm(beams(used[a], r, d));
      ra(r, a) = static_cast<float>(power);
    }
  BevOptions o;
  o.fill = std::numeric_limits<float>::quiet_NaN();
  UlaBirdsEye out;
  out.bev = polar_to_cartesian(ra, radar.range_resolution_m(), azimuth, o);
  out.range_azimuth = RangeAzimuthMap(ra.rows(), ra.cols(), 0.0f);
  for (std::size_t r = 0; r < ra.rows(); ++r)
    std::copy(&ra(r, 0), &ra(r, 0) + ra.cols(), &out.range_azimuth(ra.rows() - 1 - r, 0));
  if (!azimuth.empty()) out.az_min_deg = azimuth.front() * kRadToDeg, out.az_max_deg = azimuth.back() * kRadToDeg;
  out.range_max_m = static_cast<double>(ranges) * radar.range_resolution_m();
  return out;
}

}  // namespace r2s2
