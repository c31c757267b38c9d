#include "r2s2/core/constants.h"
#include "r2s2/core/bev.h"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <limits>
#include <vector>

#include "r2s2/core/beamform.h"
#include "r2s2/core/error.h"
#include "r2s2/core/radar_config.h"
#include "test_util.h"

namespace r2s2 {
namespace {

// Bilinear weights are computed in double and stored as float: values of order 1-100 keep ~1e-7 relative.
constexpr double kFloatTolerance = 1e-5;  // relative
// Pixels whose centre lies this close (relative) to the sector edge are not classified in the tests: which
// side rounding puts them on is not a property of the algorithm.
constexpr double kEdgeMargin = 1e-6;

std::vector<double> uniform_azimuths(int n, double lo_deg, double hi_deg) {
  std::vector<double> az(n);
  for (int i = 0; i < n; ++i) az[i] = (lo_deg + (hi_deg - lo_deg) * i / (n - 1)) * kPi / 180.0;
  return az;
}

// Uniform in sin(az), as an FFT beamformer delivers (denser near boresight in sine space, sparser in angle).
std::vector<double> sine_spaced_azimuths(int n, double max_sin) {
  std::vector<double> az(n);
  for (int i = 0; i < n; ++i) az[i] = std::asin(-max_sin + 2.0 * max_sin * i / (n - 1));
  return az;
}

double pixel_x(const BevImage& b, std::size_t j) { return b.x_min_m + (static_cast<double>(j) + 0.5) * b.pixel_m; }
double pixel_y(const BevImage& b, std::size_t i) { return b.y_max_m - (static_cast<double>(i) + 0.5) * b.pixel_m; }

TEST(Bev, BrightCellLandsAtItsCartesianPosition) {
  const double res = 0.5;
  const std::vector<double> az = uniform_azimuths(61, -60.0, 60.0);  // 2 deg steps
  struct Cell {
    std::size_t k, a;
  };
  for (Cell c : {Cell{40, 45}, Cell{40, 30}, Cell{90, 8}, Cell{12, 33}}) {
    RangeAzimuthMap ra(128, az.size(), 0.0f);
    ra(c.k, c.a) = 1.0f;
    BevOptions o;
    o.pixel_m = 0.1;
    const BevImage b = polar_to_cartesian(ra, res, az, o);
    const double R = static_cast<double>(c.k) * res, x0 = R * std::sin(az[c.a]), y0 = R * std::cos(az[c.a]);
    // Value-weighted centroid of the bump: the bilinear tent is symmetric in (range, azimuth) and the bump is
    // small against R, so its centroid is the cell's Cartesian position to well within a pixel.
    double w = 0.0, wx = 0.0, wy = 0.0, peak = 0.0;
    std::size_t peak_i = 0, peak_j = 0;
    for (std::size_t i = 0; i < b.image.rows(); ++i)
      for (std::size_t j = 0; j < b.image.cols(); ++j) {
        const double v = b.image(i, j);
        w += v, wx += v * pixel_x(b, j), wy += v * pixel_y(b, i);
        if (v > peak) peak = v, peak_i = i, peak_j = j;
      }
    ASSERT_GT(w, 0.0);
    EXPECT_NEAR(wx / w, x0, b.pixel_m) << c.k << " " << c.a;
    EXPECT_NEAR(wy / w, y0, b.pixel_m) << c.k << " " << c.a;
    // The brightest pixel sits on the bump: within the tent's half-widths (half a bin each way).
    const double pr = std::hypot(pixel_x(b, peak_j), pixel_y(b, peak_i)), pa = std::atan2(pixel_x(b, peak_j), pixel_y(b, peak_i));
    EXPECT_LT(std::abs(pr - R), 0.5 * res);
    EXPECT_LT(std::abs(pa - az[c.a]), 0.5 * (az[1] - az[0]));
    // The pixel holding (x0, y0): its centre is within pixel/sqrt(2) of the point, so the tent there is at least
    // (1 - dr / res)(1 - dt / (R daz)) with dr, dt <= pixel / sqrt(2).
    const std::size_t j0 = static_cast<std::size_t>((x0 - b.x_min_m) / b.pixel_m);
    const std::size_t i0 = static_cast<std::size_t>((b.y_max_m - y0) / b.pixel_m);
    const double d = b.pixel_m / std::sqrt(2.0);
    const double tent_floor = (1.0 - d / res) * (1.0 - d / (R * (az[1] - az[0])));
    EXPECT_GE(b.image(i0, j0), tent_floor - kFloatTolerance) << c.k << " " << c.a;
  }
}

TEST(Bev, OutsideTheSectorGetsTheFillValue) {
  const double res = 0.25;
  const std::vector<double> az = uniform_azimuths(33, -50.0, 40.0);  // asymmetric sector
  const RangeAzimuthMap ra(200, az.size(), 3.0f);
  BevOptions o;
  o.fill = -7.0f;
  o.x_half_width_m = 60.0;  // wider and deeper than the covered 49.75 m
  o.y_max_m = 55.0;
  o.pixel_m = 0.5;
  const BevImage b = polar_to_cartesian(ra, res, az, o);
  const double covered = 199 * res;
  std::size_t inside = 0, outside = 0;
  for (std::size_t i = 0; i < b.image.rows(); ++i)
    for (std::size_t j = 0; j < b.image.cols(); ++j) {
      const double x = pixel_x(b, j), y = pixel_y(b, i);
      const double r = std::hypot(x, y), a = std::atan2(x, y);
      const double edge = std::min({std::abs(r - covered) / covered, std::abs(a - az.front()), std::abs(a - az.back())});
      if (edge < kEdgeMargin) continue;
      const bool in = r < covered && a > az.front() && a < az.back();
      if (in) {
        EXPECT_NEAR(b.image(i, j), 3.0f, 3.0 * kFloatTolerance) << i << " " << j;  // bilinear of a constant
        ++inside;
      } else {
        EXPECT_EQ(b.image(i, j), -7.0f) << i << " " << j;
        ++outside;
      }
    }
  EXPECT_GT(inside, 1000u);
  EXPECT_GT(outside, 1000u);
}

TEST(Bev, BilinearReproducesLinearFunctionsOfRangeAndAzimuth) {
  const double res = 0.4;
  const std::vector<double> az = sine_spaced_azimuths(64, 0.9);
  RangeAzimuthMap by_range(100, az.size()), by_azimuth(100, az.size());
  for (std::size_t k = 0; k < 100; ++k)
    for (std::size_t a = 0; a < az.size(); ++a) {
      by_range(k, a) = static_cast<float>(static_cast<double>(k) * res);
      by_azimuth(k, a) = static_cast<float>(az[a]);
    }
  BevOptions o;
  o.fill = std::numeric_limits<float>::quiet_NaN();
  o.pixel_m = 0.3;
  const BevImage br = polar_to_cartesian(by_range, res, az, o);
  const BevImage ba = polar_to_cartesian(by_azimuth, res, az, o);
  std::size_t checked = 0;
  for (std::size_t i = 0; i < br.image.rows(); ++i)
    for (std::size_t j = 0; j < br.image.cols(); ++j) {
      if (std::isnan(br.image(i, j))) continue;
      const double x = pixel_x(br, j), y = pixel_y(br, i);
      EXPECT_NEAR(br.image(i, j), std::hypot(x, y), kFloatTolerance * 40.0);
      // Piecewise linear in azimuth between the (non-uniform) azimuth nodes: exact for a linear function.
      EXPECT_NEAR(ba.image(i, j), std::atan2(x, y), kFloatTolerance);
      ++checked;
    }
  EXPECT_GT(checked, 10000u);
}

TEST(Bev, DefaultExtentsCoverTheRangeAtRangeResolution) {
  const double res = 0.5;
  const RangeAzimuthMap ra(129, 16, 1.0f);  // covered range 64 m
  const BevImage b = polar_to_cartesian(ra, res, uniform_azimuths(16, -45.0, 45.0), BevOptions{});
  EXPECT_DOUBLE_EQ(b.pixel_m, res);
  EXPECT_EQ(b.image.rows(), 128u);
  EXPECT_EQ(b.image.cols(), 256u);
  EXPECT_DOUBLE_EQ(b.x_min_m, -64.0);
  EXPECT_DOUBLE_EQ(b.x_max_m, 64.0);
  EXPECT_DOUBLE_EQ(b.y_min_m, 0.0);
  EXPECT_DOUBLE_EQ(b.y_max_m, 64.0);
  // Row 0 is the far edge: straight ahead it is covered, its corners are not.
  EXPECT_EQ(b.image(0, 0), 0.0f);
  EXPECT_NEAR(b.image(1, 128), 1.0f, kFloatTolerance);
  // Thread count does not change the image.
  BevOptions one;
  one.threads = 1;
  const BevImage c = polar_to_cartesian(ra, res, uniform_azimuths(16, -45.0, 45.0), one);
  for (std::size_t i = 0; i < b.image.size(); ++i) ASSERT_EQ(b.image.data()[i], c.image.data()[i]);
}

TEST(Bev, RejectsBadInput) {
  const std::vector<double> az = uniform_azimuths(8, -30.0, 30.0);
  const RangeAzimuthMap ra(32, 8, 1.0f);
  EXPECT_THROW(polar_to_cartesian(ra, 0.5, uniform_azimuths(7, -30.0, 30.0), {}), Error);
  EXPECT_THROW(polar_to_cartesian(RangeAzimuthMap(1, 8, 1.0f), 0.5, az, {}), Error);
  EXPECT_THROW(polar_to_cartesian(RangeAzimuthMap(32, 1, 1.0f), 0.5, {0.0}, {}), Error);
  std::vector<double> backwards = az;
  std::swap(backwards[2], backwards[3]);
  EXPECT_THROW(polar_to_cartesian(ra, 0.5, backwards, {}), Error);
  std::vector<double> nan_az = az;
  nan_az[4] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(polar_to_cartesian(ra, 0.5, nan_az, {}), Error);
  EXPECT_THROW(polar_to_cartesian(ra, 0.0, az, {}), Error);
  EXPECT_THROW(polar_to_cartesian(ra, -1.0, az, {}), Error);
  RangeAzimuthMap nan_map = ra;
  nan_map(3, 3) = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(polar_to_cartesian(nan_map, 0.5, az, {}), Error);
  BevOptions o;
  o.pixel_m = -0.1;
  EXPECT_THROW(polar_to_cartesian(ra, 0.5, az, o), Error);
  o = BevOptions{};
  o.pixel_m = 1e-5;  // 1.5e12 pixels
  EXPECT_THROW(polar_to_cartesian(ra, 0.5, az, o), Error);
  o = BevOptions{};
  o.y_max_m = std::numeric_limits<double>::infinity();
  EXPECT_THROW(polar_to_cartesian(ra, 0.5, az, o), Error);
}

// A unit plane wave from azimuth az (the steering vector exp(-j 2 pi c d sin(az) / lambda) of docs/conventions.md)
// at range bin k0, on an FFT bin's exact sine: on the N-element ULA zero-padded to nfft, bin m away from that bin
// holds the Dirichlet kernel sin^2(pi m N / nfft) / sin^2(pi m / nfft) (N^2 at m = 0), so the range-azimuth map
// holds that on row k0 counted from the far end and zero elsewhere; the bird's-eye peak lies at
// (R sin az, R cos az), R = k0 times the range resolution, to within a pixel.
TEST(Bev, UlaBirdsEyePutsAPlaneWaveAtItsGroundPosition) {
  const RadarConfig radar = load_radar_config(test::preset("paper-16ch"));
  const UniformLine ula = radar.azimuth_ula();
  const int n = static_cast<int>(ula.channels.size()), nfft = 64;
  const std::size_t ranges = 64, dopplers = 4, k0 = 40, d0 = 1;
  const std::vector<double> sines = fft_sine_axis(radar, nfft);
  std::vector<std::size_t> used;  // the bins that are a direction, in increasing azimuth
  for (std::size_t k = 0; k < sines.size(); ++k)
    if (std::abs(sines[k]) <= 1.0) used.push_back(k);
  ASSERT_GE(used.size(), 2u);
  std::size_t column = 0;  // the used bin nearest sin(az) = 0.3, right of boresight
  for (std::size_t a = 0; a < used.size(); ++a)
    if (std::abs(sines[used[a]] - 0.3) < std::abs(sines[used[column]] - 0.3)) column = a;
  const double sin_az = sines[used[column]], az = std::asin(sin_az);
  Array3<cfloat> cube(static_cast<std::size_t>(n), ranges, dopplers, cfloat(0, 0));
  for (int c = 0; c < n; ++c)
    cube(static_cast<std::size_t>(c), k0, d0) =
        std::polar(1.0f, static_cast<float>(-2.0 * kPi * c * ula.spacing_m * sin_az / radar.wavelength_m()));

  const UlaBirdsEye view = ula_birds_eye(cube, radar, nfft);
  const double res = radar.range_resolution_m();
  EXPECT_DOUBLE_EQ(view.range_max_m, static_cast<double>(ranges) * res);
  EXPECT_DOUBLE_EQ(view.az_min_deg, std::asin(sines[used.front()]) * kRadToDeg);
  EXPECT_DOUBLE_EQ(view.az_max_deg, std::asin(sines[used.back()]) * kRadToDeg);
  ASSERT_EQ(view.range_azimuth.rows(), ranges);
  ASSERT_EQ(view.range_azimuth.cols(), used.size());
  const double full = static_cast<double>(n) * n;
  auto dirichlet = [&](double m) {
    if (m == 0) return full;
    return std::pow(std::sin(kPi * m * n / nfft) / std::sin(kPi * m / nfft), 2);
  };
  for (std::size_t r = 0; r < ranges; ++r)
    for (std::size_t a = 0; a < used.size(); ++a) {
      const double m = static_cast<double>(used[a]) - static_cast<double>(used[column]);
      const double want = r == ranges - 1 - k0 ? dirichlet(m) : 0.0;
      // Up to the FFT's float rounding of the N-term sums, relative to the peak.
      EXPECT_NEAR(view.range_azimuth(r, a), want, kFloatTolerance * full) << r << ", " << a;
    }

  const BevImage& b = view.bev;
  EXPECT_DOUBLE_EQ(b.pixel_m, res);
  float peak = 0;
  std::size_t peak_i = 0, peak_j = 0;
  for (std::size_t i = 0; i < b.image.rows(); ++i)
    for (std::size_t j = 0; j < b.image.cols(); ++j)
      if (b.image(i, j) > peak) peak = b.image(i, j), peak_i = i, peak_j = j;
  const double R = static_cast<double>(k0) * res;
  EXPECT_NEAR(pixel_x(b, peak_j), R * std::sin(az), b.pixel_m);
  EXPECT_NEAR(pixel_y(b, peak_i), R * std::cos(az), b.pixel_m);
  EXPECT_TRUE(std::isnan(b.image(0, 0)));  // the far left corner lies outside the covered sector
}

}  // namespace
}  // namespace r2s2
