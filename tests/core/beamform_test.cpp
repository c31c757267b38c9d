#include "r2s2/core/constants.h"
#include "r2s2/core/beamform.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "r2s2/core/error.h"
#include "r2s2/core/fft.h"
#include "r2s2/core/range_doppler.h"
#include "test_util.h"

namespace r2s2 {
namespace {

// "Lands in its bin": the argmax is the nearest bin to the exact fractional bin (targets are placed at
// fractional offsets well away from .5, so the nearest bin is unambiguous).
constexpr double kHalfBin = 0.5;
// -3 dB in power: the dip between two peaks must fall below half the weaker peak to count as resolved.
constexpr double kResolvedDipRatio = 0.5;

RadarConfig radar(const char* name) { return load_radar_config(test::preset(name)); }

RangeDopplerCube range_doppler(const RadarConfig& cfg, const AdcCube& adc, bool compensate_tdm = true) {
  RangeDopplerOptions o;
  o.compensate_tdm = compensate_tdm;
  return RangeDopplerProcessor(cfg, o).process(adc);
}

double range_bin_of(const RadarConfig& cfg, double range_m) { return range_m / cfg.range_resolution_m(); }
double doppler_bin_of(const RadarConfig& cfg, double v) {
  return cfg.waveform.chirp_loops_per_frame / 2 + v / cfg.velocity_resolution_mps();
}
// Closed form from the steering sign: bin k of `bins` reads sin(az) = (k - bins/2) lambda / (bins d).
double fft_bin_of(const RadarConfig& cfg, int bins, double az) {
  return bins / 2 + std::sin(az) * bins * cfg.azimuth_ula().spacing_m / cfg.wavelength_m();
}

std::vector<cfloat> cell_of(const RangeDopplerCube& rd, std::size_t r, std::size_t d) {
  std::vector<cfloat> v(rd.dim(0));
  for (std::size_t c = 0; c < rd.dim(0); ++c) v[c] = rd(c, r, d);
  return v;
}

// Per-sample noise power giving the requested per-channel SNR at a target's range-Doppler cell, from the
// processing gains of the default Hann windows (coherent gain 1, noise gain = sum of squared weights).
double noise_power_for_cell_snr(const RadarConfig& cfg, double amplitude, double snr_db) {
  const int S = cfg.waveform.samples_per_chirp, M = cfg.waveform.chirp_loops_per_frame;
  auto sum_sq = [](const std::vector<float>& w) {
    double s = 0;
    for (float v : w) s += double(v) * v;
    return s;
  };
  const double noise_gain = sum_sq(make_window(WindowSpec{WindowKind::Hann}, S)) *
                            sum_sq(make_window(WindowSpec{WindowKind::Hann}, M));
  // Real sampling keeps half the tone's amplitude in the positive-frequency bin.
  const double a = cfg.waveform.sampling == Sampling::Real ? amplitude / 2 : amplitude;
  const double signal = std::pow(a * S * M, 2);
  return signal / (noise_gain * std::pow(10.0, snr_db / 10.0));
}

struct Peak3 {
  std::size_t r = 0, d = 0, k = 0;
};
Peak3 argmax(const RdaCube& c) {
  Peak3 p;
  float best = -1;
  for (std::size_t r = 0; r < c.dim(0); ++r)
    for (std::size_t d = 0; d < c.dim(1); ++d)
      for (std::size_t k = 0; k < c.dim(2); ++k)
        if (std::norm(c(r, d, k)) > best) best = std::norm(c(r, d, k)), p = {r, d, k};
  return p;
}

std::pair<std::size_t, std::size_t> argmax(const RangeAzimuthMap& m) {
  std::pair<std::size_t, std::size_t> p{0, 0};
  for (std::size_t r = 0; r < m.rows(); ++r)
    for (std::size_t k = 0; k < m.cols(); ++k)
      if (m(r, k) > m(p.first, p.second)) p = {r, k};
  return p;
}

// Two-target resolution on a sampled profile: the two largest local maxima, and whether the lowest value
// between them is more than 3 dB below the weaker one.
struct TwoPeaks {
  int count = 0;  // local maxima found
  std::size_t first = 0, second = 0;
  bool resolved = false;
};
TwoPeaks two_peaks(const std::vector<double>& p) {
  std::vector<std::size_t> maxima;
  for (std::size_t i = 1; i + 1 < p.size(); ++i)
    if (p[i] > p[i - 1] && p[i] >= p[i + 1]) maxima.push_back(i);
  std::sort(maxima.begin(), maxima.end(), [&](std::size_t a, std::size_t b) { return p[a] > p[b]; });
  TwoPeaks t;
  t.count = static_cast<int>(maxima.size());
  if (maxima.size() < 2) return t;
  t.first = std::min(maxima[0], maxima[1]);
  t.second = std::max(maxima[0], maxima[1]);
  const double dip = *std::min_element(p.begin() + static_cast<long>(t.first), p.begin() + static_cast<long>(t.second));
  t.resolved = dip < kResolvedDipRatio * std::min(p[t.first], p[t.second]);
  return t;
}

std::vector<double> fft_profile(const RdaCube& rda, std::size_t r, std::size_t d) {
  std::vector<double> p(rda.dim(2));
  for (std::size_t k = 0; k < p.size(); ++k) p[k] = std::norm(rda(r, d, k));
  return p;
}

// ---------------------------------------------------------------------------------------------------------

TEST(Beamform, ParseAndNames) {
  for (auto k : {BeamformerKind::Fft, BeamformerKind::Bartlett, BeamformerKind::Capon, BeamformerKind::Music,
                 BeamformerKind::Esprit})
    EXPECT_EQ(parse_beamformer(beamformer_name(k)), k);
  EXPECT_THROW(parse_beamformer("musik"), Error);
  EXPECT_THROW(parse_beamformer(""), Error);
}

TEST(Beamform, FftAxisFollowsTheSteeringSign) {
  const RadarConfig cfg = radar("awr1843-usrr");
  BeamformOptions o;
  const std::vector<double> az = azimuth_axis_rad(cfg, BeamformerKind::Fft, o);
  const std::vector<double> s = fft_sine_axis(cfg, 64);
  ASSERT_EQ(az.size(), 64u);
  const double d = cfg.azimuth_ula().spacing_m, lambda = cfg.wavelength_m();
  for (int k = 0; k < 64; ++k) {
    EXPECT_DOUBLE_EQ(s[k], (k - 32) * lambda / (64 * d));
    EXPECT_DOUBLE_EQ(az[k], std::asin(s[k]));
    if (k) {
      EXPECT_GT(az[k], az[k - 1]);
    }
  }
  EXPECT_DOUBLE_EQ(az[32], 0.0);
  // A spacing below lambda/2 leaves bins with |sin| > 1: they are marked NaN.
  RadarConfig dense = cfg;
  for (auto& rx : dense.array.rx_positions_m) rx[0] *= 0.5;
  for (auto& tx : dense.array.tx_positions_m) tx[0] *= 0.5;
  const std::vector<double> dense_axis = azimuth_axis_rad(dense, BeamformerKind::Fft, o);
  EXPECT_TRUE(std::isnan(dense_axis.front()));
  EXPECT_FALSE(std::isnan(dense_axis[32]));
  // Grid kinds: uniform over the FOV, inclusive.
  const std::vector<double> grid = azimuth_axis_rad(cfg, BeamformerKind::Capon, o);
  ASSERT_EQ(grid.size(), 64u);
  EXPECT_DOUBLE_EQ(grid.front(), -60 * kDeg);
  EXPECT_DOUBLE_EQ(grid.back(), 60 * kDeg);
}

// FFT estimate against predicted_fft_azimuth: parabolic interpolation on log power of a Hann main lobe
// sampled 4x or 8x (64 bins over 16 or 8 elements) is biased by well under 1 % of a bin (~1 deg), and the
// line fit models the residual TDM phase step (at most ~0.15 deg of tilt in these tests) to ~30 %.
// Measured: 0.0003 deg (paper-16ch), 0.035 deg (awr1843-usrr).
constexpr double kFftInterpolationTolerance = 0.05 * kDeg;

// Closed-form FFT angle of a moving target after TDM handling. TDM slot s fires s chirp periods into the
// loop, adding phase 2 pi f_D s T_chirp; compensation removes 2 pi f_bin s T_chirp with f_bin the Doppler bin
// centre (none when off). The residual phase over the ULA, fitted by least squares with a line in element
// index, tilts the array phase: slope b rad/element moves sin(az) by -b lambda / (2 pi d).
double predicted_fft_azimuth(const RadarConfig& cfg, const test::PointTarget& t, bool compensated) {
  const UniformLine ula = cfg.azimuth_ula();
  const auto va = cfg.virtual_array();
  const double lambda = cfg.wavelength_m(), tc = cfg.chirp_period_s();
  const double fd = 2 * t.velocity_mps / lambda;
  const double bin = std::round(doppler_bin_of(cfg, t.velocity_mps));
  const double f_bin = (bin - cfg.waveform.chirp_loops_per_frame / 2) * 2 * cfg.velocity_resolution_mps() / lambda;
  const double f_residual = compensated ? fd - f_bin : fd;
  const double n = static_cast<double>(ula.channels.size()), mean_i = 0.5 * (n - 1);
  double num = 0, den = 0;
  for (std::size_t i = 0; i < ula.channels.size(); ++i) {
    const double phase = 2 * kPi * f_residual * va[static_cast<std::size_t>(ula.channels[i])].tdm_slot * tc;
    num += (static_cast<double>(i) - mean_i) * phase;
    den += (static_cast<double>(i) - mean_i) * (static_cast<double>(i) - mean_i);
  }
  return std::asin(std::sin(t.azimuth_rad) - (num / den) * lambda / (2 * kPi * ula.spacing_m));
}

// A point target lands in its range, Doppler and azimuth bins; FFT angle estimation refines it.
void expect_point_target_in_its_bins(const char* preset, const test::PointTarget& t) {
  SCOPED_TRACE(preset);
  const RadarConfig cfg = radar(preset);
  AdcCube adc = test::empty_cube(cfg);
  test::add_point_target(adc, cfg, t);
  const RangeDopplerCube rd = range_doppler(cfg, adc);
  BeamformOptions o;
  const RdaCube rda = fft_beamform(rd, cfg, o);
  const int bins = fft_azimuth_bins(cfg, o);
  ASSERT_EQ(rda.dim(0), static_cast<std::size_t>(cfg.range_bins()));
  ASSERT_EQ(rda.dim(1), static_cast<std::size_t>(cfg.waveform.chirp_loops_per_frame));
  ASSERT_EQ(rda.dim(2), static_cast<std::size_t>(bins));
  const Peak3 p = argmax(rda);
  EXPECT_LE(std::abs(static_cast<double>(p.r) - range_bin_of(cfg, t.range_m)), kHalfBin);
  EXPECT_LE(std::abs(static_cast<double>(p.d) - doppler_bin_of(cfg, t.velocity_mps)), kHalfBin);
  EXPECT_LE(std::abs(static_cast<double>(p.k) - fft_bin_of(cfg, bins, t.azimuth_rad)), kHalfBin);
  // The axis agrees with the closed-form bin: the peak bin's angle is within half a bin's angle step.
  const std::vector<double> axis = azimuth_axis_rad(cfg, BeamformerKind::Fft, o);
  EXPECT_LE(std::abs(axis[p.k] - t.azimuth_rad), 0.5 * (axis[p.k + 1] - axis[p.k - 1]));
  // Range-azimuth power map: same range and azimuth bins.
  const RangeAzimuthMap ra = range_azimuth_power(rda);
  EXPECT_EQ(argmax(ra), std::make_pair(p.r, p.k));
  // The map fused into the beamformer (computed block by block) is the same sum in the same order.
  RdaCube fused_beams;
  RangeAzimuthMap fused;
  fft_beamform_into(rd, cfg, o, fused_beams, &fused);
  ASSERT_EQ(fused.rows(), ra.rows());
  ASSERT_EQ(fused.cols(), ra.cols());
  for (std::size_t i = 0; i < ra.size(); ++i) ASSERT_EQ(fused.data()[i], ra.data()[i]) << "cell " << i;
  for (std::size_t i = 0; i < rda.size(); ++i) ASSERT_EQ(fused_beams.data()[i], rda.data()[i]) << "beam cell " << i;
  // The interpolated estimate matches the closed form, which includes the small tilt left by TDM
  // compensation at the Doppler bin centre for a velocity between bins.
  const std::vector<double> est = estimate_azimuths(cell_of(rd, p.r, p.d), cfg, BeamformerKind::Fft, o);
  ASSERT_EQ(est.size(), 1u);
  EXPECT_NEAR(est[0], predicted_fft_azimuth(cfg, t, true), kFftInterpolationTolerance);
}

TEST(Beamform, PointTargetLandsInItsBinsRealSampling) {
  test::PointTarget t;
  t.range_m = 20.1;  // bin 40.2
  t.velocity_mps = 1.7;
  t.azimuth_rad = 17.0 * kDeg;
  expect_point_target_in_its_bins("paper-16ch", t);
}

TEST(Beamform, PointTargetLandsInItsBinsComplexSampling) {
  test::PointTarget t;
  t.range_m = 12.3;
  t.velocity_mps = -1.3;
  t.azimuth_rad = -31.0 * kDeg;
  expect_point_target_in_its_bins("awr1843-usrr", t);
}

// Two equal targets at one range and velocity, azimuths at sin = centre -/+ half the separation, with
// quadrature phases at the array centre (between the in-phase case, where lobes add, and the anti-phase one,
// where a null appears between them whatever their separation).
struct Pair {
  RadarConfig cfg;
  RangeDopplerCube rd;
  std::size_t r = 0, d = 0;
  double az1 = 0, az2 = 0;
};
Pair make_pair_scene(double sine_separation, double snr_db) {
  Pair s;
  s.cfg = radar("paper-16ch");
  const UniformLine ula = s.cfg.azimuth_ula();
  const double lambda = s.cfg.wavelength_m();
  const double centre_sine = std::sin(8.0 * kDeg);
  const double s1 = centre_sine - sine_separation / 2, s2 = centre_sine + sine_separation / 2;
  s.az1 = std::asin(s1);
  s.az2 = std::asin(s2);
  test::PointTarget a;
  a.range_m = 25.0;
  a.velocity_mps = 5 * s.cfg.velocity_resolution_mps();  // on a Doppler bin: TDM compensation is exact
  a.azimuth_rad = s.az1;
  test::PointTarget b = a;
  b.azimuth_rad = s.az2;
  // Element phase is -2 pi x sin / lambda: offset target b so the two are in quadrature at the centre.
  const double x_centre = 0.5 * static_cast<double>(ula.channels.size() - 1) * ula.spacing_m;
  b.phase_rad = a.phase_rad + kPi / 2 + 2 * kPi * x_centre * (s2 - s1) / lambda;
  AdcCube adc = test::empty_cube(s.cfg);
  test::add_point_target(adc, s.cfg, a);
  test::add_point_target(adc, s.cfg, b);
  if (snr_db < std::numeric_limits<double>::infinity())
    test::add_noise(adc, s.cfg, noise_power_for_cell_snr(s.cfg, a.amplitude, snr_db), 1234);
  s.rd = range_doppler(s.cfg, adc);
  s.r = static_cast<std::size_t>(std::lround(range_bin_of(s.cfg, a.range_m)));
  s.d = static_cast<std::size_t>(std::lround(doppler_bin_of(s.cfg, a.velocity_mps)));
  return s;
}

// Rayleigh limit of an N-element lambda/2 ULA without taper: delta sin = 2 / N.
double rayleigh_sine(const RadarConfig& cfg) {
  return 2.0 * cfg.wavelength_m() / (2.0 * cfg.azimuth_ula().spacing_m) / static_cast<double>(cfg.azimuth_ula().channels.size());
}

BeamformOptions untapered_fine_fft() {
  BeamformOptions o;
  o.window = WindowSpec{WindowKind::Rectangular};  // the Rayleigh limit is that of the uniform aperture
  o.azimuth_bins = 512;                            // fine sampling of the beam pattern
  return o;
}

TEST(Beamform, FftResolvesPairBeyondRayleighLimit) {
  const RadarConfig cfg = radar("paper-16ch");
  constexpr double kWideFactor = 1.5;  // separation in Rayleigh limits
  const Pair s = make_pair_scene(kWideFactor * rayleigh_sine(cfg), std::numeric_limits<double>::infinity());
  const BeamformOptions o = untapered_fine_fft();
  const RdaCube rda = fft_beamform(s.rd, s.cfg, o);
  const TwoPeaks t = two_peaks(fft_profile(rda, s.r, s.d));
  ASSERT_GE(t.count, 2);
  EXPECT_TRUE(t.resolved);
  // The two peaks sit near the targets (within half the separation, in bins of the fine axis).
  const int bins = fft_azimuth_bins(s.cfg, o);
  const double half_sep_bins = 0.5 * (fft_bin_of(s.cfg, bins, s.az2) - fft_bin_of(s.cfg, bins, s.az1));
  EXPECT_NEAR(static_cast<double>(t.first), fft_bin_of(s.cfg, bins, s.az1), half_sep_bins);
  EXPECT_NEAR(static_cast<double>(t.second), fft_bin_of(s.cfg, bins, s.az2), half_sep_bins);
}

TEST(Beamform, CloseFftPairUnresolvedMusicAndEspritResolve) {
  const RadarConfig cfg = radar("paper-16ch");
  constexpr double kCloseFactor = 0.5;  // separation in Rayleigh limits
  constexpr double kSnrDb = 40.0;       // per channel at the target cell
  const double sep = kCloseFactor * rayleigh_sine(cfg);
  const Pair s = make_pair_scene(sep, kSnrDb);
  // FFT: the two main lobes merge.
  const RdaCube rda = fft_beamform(s.rd, s.cfg, untapered_fine_fft());
  EXPECT_FALSE(two_peaks(fft_profile(rda, s.r, s.d)).resolved);
  const std::vector<cfloat> cell = cell_of(s.rd, s.r, s.d);
  // Single-snapshot MUSIC and ESPRIT with FB smoothing, default options (model order by MDL): both angles.
  // (In phase at the array centre, FB averaging would not decorrelate the pair and six subarray shifts
  // barely do, correlation ~0.95: one snapshot then shows one source. That limit is not tested here.)
  // At 40 dB the subspace error moves each estimate by well under a tenth of the separation (~0.36 deg);
  // measured ~0.01 of it.
  constexpr double kSubspaceTolerance = 0.1;  // fraction of the separation, in sine
  for (BeamformerKind kind : {BeamformerKind::Music, BeamformerKind::Esprit}) {
    SCOPED_TRACE(beamformer_name(kind));
    std::vector<double> est = estimate_azimuths(cell, s.cfg, kind, BeamformOptions{}, 2);
    ASSERT_EQ(est.size(), 2u);
    std::sort(est.begin(), est.end());
    EXPECT_NEAR(std::sin(est[0]), std::sin(s.az1), kSubspaceTolerance * sep);
    EXPECT_NEAR(std::sin(est[1]), std::sin(s.az2), kSubspaceTolerance * sep);
  }
  // The MUSIC range-azimuth map (Doppler bins as snapshots) also splits the pair at the target range.
  BeamformOptions mo;
  mo.azimuth_bins = 256;
  const RangeAzimuthMap m = range_azimuth_map(s.rd, s.cfg, BeamformerKind::Music, mo);
  std::vector<double> row(m.row(s.r), m.row(s.r) + m.cols());
  const TwoPeaks t = two_peaks(row);
  EXPECT_TRUE(t.resolved);
  const std::vector<double> grid = azimuth_axis_rad(s.cfg, BeamformerKind::Music, mo);
  const double step = grid[1] - grid[0];
  constexpr double kMapTolerance = 1.0;  // grid steps: the peak is the grid point nearest the estimate
  EXPECT_NEAR(grid[t.first], s.az1, kMapTolerance * step);
  EXPECT_NEAR(grid[t.second], s.az2, kMapTolerance * step);
}

TEST(Beamform, ForwardBackwardAveragingDecorrelatesQuadraturePair) {
  // Without spatial smoothing (subarray = whole ULA) a single snapshot of two coherent sources has a rank-1
  // covariance; forward-backward averaging alone restores rank 2 for sources in quadrature at the array
  // centre, so MUSIC with the full 16-element aperture still finds both.
  const RadarConfig cfg = radar("paper-16ch");
  const double sep = 0.5 * rayleigh_sine(cfg);
  const Pair s = make_pair_scene(sep, 40.0);
  BeamformOptions o;
  o.subarray = static_cast<int>(cfg.azimuth_ula().channels.size());
  o.sources = 2;
  std::vector<double> est = estimate_azimuths(cell_of(s.rd, s.r, s.d), s.cfg, BeamformerKind::Music, o, 2);
  ASSERT_EQ(est.size(), 2u);
  std::sort(est.begin(), est.end());
  constexpr double kSubspaceTolerance = 0.1;  // fraction of the separation, in sine, as above
  EXPECT_NEAR(std::sin(est[0]), std::sin(s.az1), kSubspaceTolerance * sep);
  EXPECT_NEAR(std::sin(est[1]), std::sin(s.az2), kSubspaceTolerance * sep);
}

TEST(Beamform, TdmCompensationRestoresMovingTargetAngle) {
  const RadarConfig cfg = radar("awr1843-usrr");
  test::PointTarget t;
  t.range_m = 14.2;
  t.velocity_mps = 0.8 * cfg.max_velocity_mps();
  t.azimuth_rad = 25.0 * kDeg;
  AdcCube adc = test::empty_cube(cfg);
  test::add_point_target(adc, cfg, t);
  const std::size_t r = static_cast<std::size_t>(std::lround(range_bin_of(cfg, t.range_m)));
  const std::size_t d = static_cast<std::size_t>(std::lround(doppler_bin_of(cfg, t.velocity_mps)));
  auto fft_angle = [&](bool compensate) {
    const RangeDopplerCube rd = range_doppler(cfg, adc, compensate);
    const std::vector<double> est = estimate_azimuths(cell_of(rd, r, d), cfg, BeamformerKind::Fft, BeamformOptions{});
    return est.empty() ? std::numeric_limits<double>::quiet_NaN() : est[0];
  };
  // Compensated: the closed form (predicted_fft_azimuth) leaves only the residual of compensating at the
  // Doppler bin centre, 0.2 bin off the target: ~0.1 deg, checked to the interpolation tolerance. The
  // angle itself must be within kCompensatedTolerance: the worst residual (target half a bin off:
  // 2 pi * 0.5 / (loops * Tx) = 0.033 rad per slot, 0.065 rad on slot 2, a line-fit tilt of 0.25 deg at
  // 25 deg on this ULA) plus the interpolation tolerance. Measured: 0.13 deg.
  constexpr double kCompensatedTolerance = 0.3 * kDeg;
  const double compensated = fft_angle(true);
  EXPECT_NEAR(compensated, predicted_fft_azimuth(cfg, t, true), kFftInterpolationTolerance);
  EXPECT_NEAR(compensated, t.azimuth_rad, kCompensatedTolerance);
  // Uncompensated: ULA channels of slot 2 (the ULA holds slots 0 and 2) carry 2 * 2 pi f_D T_chirp = 96 deg
  // extra phase; its least-squares tilt predicts a ~6 deg shift. The FFT peak of a phase step follows that
  // line fit only roughly, so require at least half the predicted shift, in its direction.
  const double uncompensated = fft_angle(false);
  const double predicted_shift = predicted_fft_azimuth(cfg, t, false) - t.azimuth_rad;
  EXPECT_GT(std::abs(predicted_shift), 10 * kCompensatedTolerance);
  EXPECT_GT((uncompensated - t.azimuth_rad) / predicted_shift, 0.5);
}

TEST(Beamform, BartlettAndCaponFindTargetOnFullNonUniformArray) {
  const RadarConfig cfg = radar("awr1843-usrr");
  ASSERT_EQ(cfg.num_virtual_channels(), 12);
  ASSERT_EQ(cfg.azimuth_ula().channels.size(), 8u);  // the other 4 channels sit on the raised Tx2
  BeamformOptions o;
  const std::vector<double> grid = azimuth_axis_rad(cfg, BeamformerKind::Bartlett, o);
  const double step = grid[1] - grid[0];
  test::PointTarget t;
  t.range_m = 9.7;
  t.velocity_mps = 0.6;
  t.azimuth_rad = grid[20] + 0.3 * step;  // -21.3 deg, off the grid
  AdcCube adc = test::empty_cube(cfg);
  test::add_point_target(adc, cfg, t);
  test::add_noise(adc, cfg, noise_power_for_cell_snr(cfg, t.amplitude, 30.0), 77);
  const RangeDopplerCube rd = range_doppler(cfg, adc);
  const std::size_t r = static_cast<std::size_t>(std::lround(range_bin_of(cfg, t.range_m)));
  const std::size_t d = static_cast<std::size_t>(std::lround(doppler_bin_of(cfg, t.velocity_mps)));
  // At 30 dB per channel over 12 channels the Cramer-Rao spread of the angle is ~0.01 deg: 10 sigma.
  constexpr double kSpectrumEstimateTolerance = 0.1 * kDeg;
  for (BeamformerKind kind : {BeamformerKind::Bartlett, BeamformerKind::Capon}) {
    SCOPED_TRACE(beamformer_name(kind));
    const RangeAzimuthMap m = range_azimuth_map(rd, cfg, kind, o);
    ASSERT_EQ(m.rows(), static_cast<std::size_t>(cfg.range_bins()));
    ASSERT_EQ(m.cols(), grid.size());
    const auto p = argmax(m);
    EXPECT_EQ(p.first, r);
    EXPECT_LE(std::abs(grid[p.second] - t.azimuth_rad), 0.5 * step);
    const std::vector<double> est = estimate_azimuths(cell_of(rd, r, d), cfg, kind, o);
    ASSERT_EQ(est.size(), 1u);
    EXPECT_NEAR(est[0], t.azimuth_rad, kSpectrumEstimateTolerance);
  }
}

TEST(Beamform, CaponMatchesClosedFormForALoneSource) {
  // Noise-free single source: R = sigma^2 a0 a0^H + delta I with delta = loading * trace / N = loading
  // sigma^2. Then D N^2 / (a^H R^-1 a) = D N^2 sigma^2 * loading / (N - |a^H a0|^2 / (N + loading)), and the
  // untapered Bartlett map is D sigma^2 |a^H a0|^2: the Capon row follows from the Bartlett row.
  const RadarConfig cfg = radar("awr1843-usrr");
  BeamformOptions o;
  o.window = WindowSpec{WindowKind::Rectangular};
  const std::vector<double> grid = azimuth_axis_rad(cfg, BeamformerKind::Capon, o);
  test::PointTarget t;
  // On a range bin: off it, the tiny beat-frequency spread across the aperture (delay differences times the
  // slope) would change each element's amplitude on the window's slope, a mismatch Capon at 1 % loading
  // amplifies ~N / loading = 1200 times at the peak.
  t.range_m = 112 * cfg.range_resolution_m();
  t.azimuth_rad = grid[40];  // on a grid point, so both maps sample the peak itself
  AdcCube adc = test::empty_cube(cfg);
  test::add_point_target(adc, cfg, t);
  // A stationary target needs no TDM compensation; with it, the per-Doppler-bin phase it applies would give
  // the target's Doppler-leakage bins differing signatures (no longer rank one).
  const RangeDopplerCube rd = range_doppler(cfg, adc, false);
  const RangeAzimuthMap bartlett = range_azimuth_map(rd, cfg, BeamformerKind::Bartlett, o);
  const RangeAzimuthMap capon = range_azimuth_map(rd, cfg, BeamformerKind::Capon, o);
  const auto pb = argmax(bartlett), pc = argmax(capon);
  EXPECT_EQ(pb, std::make_pair(static_cast<std::size_t>(std::lround(range_bin_of(cfg, t.range_m))), std::size_t{40}));
  EXPECT_EQ(pc, pb);
  const double n = cfg.num_virtual_channels(), loading = o.diagonal_loading;
  double energy = 0;  // D N sigma^2: the range bin's energy over channels and Doppler
  for (std::size_t c = 0; c < rd.dim(0); ++c)
    for (std::size_t d = 0; d < rd.dim(2); ++d) energy += std::norm(cdouble(rd(c, pb.first, d)));
  const double full = energy * n;  // D N^2 sigma^2, Bartlett's value for a perfectly matched steering
  // Float maps: near the peak N^2 beta / (N + loading) is within 0.1 % of N, so float rounding of beta
  // (~1e-7) is amplified ~1000x; 1e-4 relative leaves margin (measured: 3e-5).
  constexpr double kClosedFormTolerance = 1e-4;  // relative
  for (std::size_t k = 0; k < grid.size(); ++k) {
    const double beta = bartlett(pb.first, k) / full;  // |a^H a0|^2 / N^2
    const double expected = full * loading / (n - n * n * beta / (n + loading));
    EXPECT_NEAR(capon(pb.first, k) / expected, 1.0, kClosedFormTolerance) << "azimuth bin " << k;
  }
  // So at the source Capon reads as untapered Bartlett up to the loading: ratio 1 + loading / N.
  EXPECT_NEAR(capon(pc.first, pc.second) / bartlett(pb.first, pb.second), 1.0 + loading / n, kClosedFormTolerance);
}

TEST(Beamform, ChannelFftMatchesUntaperedBeamformer) {
  const RadarConfig cfg = radar("awr1843-usrr");
  test::PointTarget t;
  t.range_m = 5.0;
  t.azimuth_rad = 12.0 * kDeg;
  AdcCube adc = test::empty_cube(cfg);
  test::add_point_target(adc, cfg, t);
  const RangeDopplerCube rd = range_doppler(cfg, adc);
  BeamformOptions o;
  o.window = WindowSpec{WindowKind::Rectangular};
  o.azimuth_bins = 32;
  const RdaCube rda = fft_beamform(rd, cfg, o);
  const Array3<cfloat> cf = channel_fft(extract_ula(rd, cfg), 32);
  ASSERT_EQ(cf.dim(0), 32u);
  // Same sums in the same order up to FFTW's codelet differences for the two layouts: float rounding.
  constexpr float kRelativeTolerance = 1e-5f;
  float peak = 0;
  for (std::size_t i = 0; i < rda.size(); ++i) peak = std::max(peak, std::abs(rda.data()[i]));
  for (std::size_t r = 0; r < rda.dim(0); ++r)
    for (std::size_t d = 0; d < rda.dim(1); ++d)
      for (std::size_t k = 0; k < 32; ++k) ASSERT_LE(std::abs(rda(r, d, k) - cf(k, r, d)), kRelativeTolerance * peak);
  // bins = max(channels, nfft).
  EXPECT_EQ(channel_fft(extract_ula(rd, cfg), 3).dim(0), 8u);
}

TEST(Beamform, ResultsDoNotDependOnThreadCount) {
  const RadarConfig cfg = radar("paper-16ch");
  AdcCube adc = test::empty_cube(cfg);
  test::PointTarget t;
  t.azimuth_rad = 0.3;
  test::add_point_target(adc, cfg, t);
  test::add_noise(adc, cfg, 1e-2, 5);
  const RangeDopplerCube rd = range_doppler(cfg, adc);
  BeamformOptions one, three;
  one.threads = 1;
  three.threads = 3;
  const RdaCube a = fft_beamform(rd, cfg, one), b = fft_beamform(rd, cfg, three);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_TRUE(std::equal(a.data(), a.data() + a.size(), b.data()));
  const RangeAzimuthMap ma = range_azimuth_map(rd, cfg, BeamformerKind::Music, one);
  const RangeAzimuthMap mb = range_azimuth_map(rd, cfg, BeamformerKind::Music, three);
  EXPECT_TRUE(std::equal(ma.data(), ma.data() + ma.size(), mb.data()));
  // Reusing the output cube gives the same result, and repeated frames reuse the cached FFT plans.
  RdaCube reuse = b;
  const std::size_t plans = fft_plan_cache_size();
  fft_beamform_into(rd, cfg, one, reuse);
  fft_beamform_into(rd, cfg, three, reuse);
  EXPECT_EQ(fft_plan_cache_size(), plans);
  EXPECT_TRUE(std::equal(a.data(), a.data() + a.size(), reuse.data()));
}

TEST(Beamform, MdlCountsSourcesAboveTheNoiseFloor) {
  // Two eigenvalues well above a flat floor of 1 with many snapshots: the likelihood term dominates.
  EXPECT_EQ(mdl_source_count({50, 1, 1, 20, 1, 1, 1}, 100), 2);
  // A flat spectrum has no source.
  EXPECT_EQ(mdl_source_count({1, 1, 1, 1}, 100), 0);
  EXPECT_THROW(mdl_source_count({}, 10), Error);
  EXPECT_THROW(mdl_source_count({1, 2}, 0), Error);
}

TEST(Beamform, BadInputThrows) {
  const RadarConfig cfg = radar("awr1843-usrr");
  AdcCube adc = test::empty_cube(cfg);
  const RangeDopplerCube rd = range_doppler(cfg, adc);
  const BeamformOptions good;
  // Wrong channel count.
  const RangeDopplerCube wrong(rd.dim(0) - 1, rd.dim(1), rd.dim(2));
  EXPECT_THROW(fft_beamform(wrong, cfg, good), Error);
  for (auto k : {BeamformerKind::Fft, BeamformerKind::Bartlett, BeamformerKind::Capon, BeamformerKind::Music})
    EXPECT_THROW(range_azimuth_map(wrong, cfg, k, good), Error);
  EXPECT_THROW(estimate_azimuths(std::vector<cfloat>(11), cfg, BeamformerKind::Fft, good), Error);
  EXPECT_THROW(extract_ula(wrong, cfg), Error);
  std::vector<cfloat> nan_cell(12, cfloat(1, 0));
  nan_cell[3] = cfloat(std::numeric_limits<float>::quiet_NaN(), 0);
  EXPECT_THROW(estimate_azimuths(nan_cell, cfg, BeamformerKind::Capon, good), Error);
  EXPECT_THROW(estimate_azimuths(std::vector<cfloat>(12, cfloat(1, 0)), cfg, BeamformerKind::Fft, good, 0), Error);
  // Empty ULA: one Tx and one Rx give a single virtual element.
  RadarConfig single = cfg;
  single.array.tx_positions_m = {{0, 0, 0}};
  single.array.tdm_tx_order = {0};
  single.array.rx_positions_m = {{0, 0, 0}};
  single.validate();
  AdcCube single_adc = test::empty_cube(single);
  const RangeDopplerCube single_rd = range_doppler(single, single_adc);
  EXPECT_THROW(fft_beamform(single_rd, single, good), Error);
  EXPECT_THROW(range_azimuth_map(single_rd, single, BeamformerKind::Music, good), Error);
  EXPECT_THROW(estimate_azimuths({cfloat(1, 0)}, single, BeamformerKind::Esprit, good), Error);
  EXPECT_THROW(azimuth_axis_rad(single, BeamformerKind::Fft, good), Error);
  // Nonsense options.
  auto with = [&](auto edit) {
    BeamformOptions o;
    edit(o);
    return o;
  };
  const std::vector<BeamformOptions> bad = {
      with([](BeamformOptions& o) { o.azimuth_bins = 0; }),
      with([](BeamformOptions& o) { o.azimuth_bins = -64; }),
      with([](BeamformOptions& o) { o.diagonal_loading = -1e-3; }),
      with([](BeamformOptions& o) { o.diagonal_loading = std::numeric_limits<double>::quiet_NaN(); }),
      with([](BeamformOptions& o) { o.threads = -2; }),
      with([](BeamformOptions& o) { o.subarray = 1; }),
      with([](BeamformOptions& o) { o.subarray = 9; }),   // the usrr ULA has 8 elements
      with([](BeamformOptions& o) { o.subarray = -1; }),
      with([](BeamformOptions& o) { o.sources = -1; }),
      with([](BeamformOptions& o) { o.subarray = 5, o.sources = 5; }),  // no noise subspace left
      with([](BeamformOptions& o) { o.window.sidelobe_db = -3; }),
  };
  const std::vector<cfloat> cell(12, cfloat(1, 0));
  for (std::size_t i = 0; i < bad.size(); ++i) {
    SCOPED_TRACE(i);
    EXPECT_THROW(estimate_azimuths(cell, cfg, BeamformerKind::Music, bad[i]), Error);
    EXPECT_THROW(range_azimuth_map(rd, cfg, BeamformerKind::Music, bad[i]), Error);
  }
  EXPECT_THROW(channel_fft(Array3<cfloat>(), 8), Error);
  EXPECT_THROW(channel_fft(Array3<cfloat>(4, 2, 2), -1), Error);
  EXPECT_THROW(range_azimuth_power(RdaCube(2, 2, 2), -1), Error);
}

}  // namespace
}  // namespace r2s2
