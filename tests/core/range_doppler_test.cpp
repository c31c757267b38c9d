#include "r2s2/core/range_doppler.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "r2s2/core/error.h"
#include "r2s2/core/fft.h"
#include "test_util.h"

namespace r2s2 {
namespace {

// A target is "in its bin" when the peak lies within half a bin of the closed-form position.
constexpr double kHalfBin = 0.5;
// Parseval in float32: relative rounding of sums over ~10^5 terms stays well under 1e-4.
constexpr double kParsevalRelTol = 1e-4;

struct Peak {
  std::size_t range = 0, doppler = 0;
};

Peak strongest_cell(const RangeDopplerCube& rd) {
  Peak p;
  double best = -1;
  for (std::size_t r = 0; r < rd.dim(1); ++r)
    for (std::size_t d = 0; d < rd.dim(2); ++d) {
      double s = 0;
      for (std::size_t c = 0; c < rd.dim(0); ++c) s += std::norm(rd(c, r, d));
      if (s > best) best = s, p.range = r, p.doppler = d;
    }
  return p;
}

void expect_target_in_bins(const RadarConfig& cfg, const test::PointTarget& t) {
  AdcCube adc = test::empty_cube(cfg);
  test::add_point_target(adc, cfg, t);
  RangeDopplerProcessor proc(cfg);
  RangeDopplerCube rd = proc.process(adc);
  ASSERT_EQ(rd.dim(0), static_cast<std::size_t>(cfg.num_virtual_channels()));
  ASSERT_EQ(rd.dim(1), static_cast<std::size_t>(cfg.range_bins()));
  ASSERT_EQ(rd.dim(2), static_cast<std::size_t>(cfg.waveform.chirp_loops_per_frame));
  Peak p = strongest_cell(rd);
  // The beat frequency is 2 slope R / c plus the intra-chirp Doppler 2 v / lambda, with R at mid-frame.
  const double frame_mid_s = 0.5 * cfg.waveform.chirp_loops_per_frame * cfg.loop_period_s();
  const double beat_hz = 2 * cfg.waveform.chirp_slope_hz_per_s * (t.range_m + t.velocity_mps * frame_mid_s) / kSpeedOfLight +
                         2 * t.velocity_mps / cfg.wavelength_m();
  const double expected_range_bin = beat_hz / (cfg.waveform.sample_rate_hz / cfg.waveform.samples_per_chirp);
  const double expected_doppler_bin = t.velocity_mps / cfg.velocity_resolution_mps() + cfg.waveform.chirp_loops_per_frame / 2;
  EXPECT_NEAR(static_cast<double>(p.range), expected_range_bin, kHalfBin + 1e-9) << cfg.name;
  EXPECT_NEAR(static_cast<double>(p.doppler), expected_doppler_bin, kHalfBin + 1e-9) << cfg.name;
}

TEST(RangeDoppler, PointTargetLandsInItsBinsRealSampling) {
  RadarConfig cfg = load_radar_config(test::preset("paper-16ch"));
  ASSERT_EQ(cfg.waveform.sampling, Sampling::Real);
  test::PointTarget t;
  t.range_m = 23.0 * cfg.range_resolution_m();
  t.velocity_mps = 5.0 * cfg.velocity_resolution_mps();
  t.azimuth_rad = 0.2;
  expect_target_in_bins(cfg, t);
  t.velocity_mps = -7.3 * cfg.velocity_resolution_mps();  // approaching, off-bin
  t.range_m = 71.4 * cfg.range_resolution_m();
  expect_target_in_bins(cfg, t);
}

TEST(RangeDoppler, PointTargetLandsInItsBinsComplexSampling) {
  RadarConfig cfg = load_radar_config(test::preset("awr1843-usrr"));
  test::PointTarget t;
  t.range_m = 12.0;
  t.velocity_mps = 2.5;
  t.azimuth_rad = -0.3;
  expect_target_in_bins(cfg, t);
  t.velocity_mps = -3.1;
  t.range_m = 27.3;
  expect_target_in_bins(cfg, t);
}

TEST(RangeDoppler, ExactBinToneHasCoherentGainAmplitude) {
  // Windows are normalised to unit mean, so a tone on an exact bin peaks at A * samples * chirps.
  constexpr double kWindowGainTol = 1e-3;  // float32 FFT of 32k points
  RadarConfig cfg = load_radar_config(test::preset("awr1843-mrr"));
  AdcCube adc = test::empty_cube(cfg);
  const int S = cfg.waveform.samples_per_chirp, M = cfg.waveform.chirp_loops_per_frame;
  const double pi = 3.14159265358979323846;
  for (std::size_t c = 0; c < adc.dim(0); ++c)
    for (int m = 0; m < M; ++m)
      for (int s = 0; s < S; ++s)
        adc(c, m, s) = std::polar(2.0f, static_cast<float>(2 * pi * (40.0 * s / S + 10.0 * m / M)));
  for (const char* w : {"hann", "hamming", "blackman", "blackman-harris", "taylor", "chebyshev", "rect"}) {
    RangeDopplerOptions o;
    o.range_window = parse_window(w);
    o.doppler_window = parse_window(w);
    RangeDopplerCube rd = RangeDopplerProcessor(cfg, o).process(adc);
    EXPECT_NEAR(std::abs(rd(0, 40, 10 + M / 2)) / (2.0 * S * M), 1.0, kWindowGainTol) << w;
  }
}

TEST(RangeDoppler, ParsevalHoldsWithRectangularWindows) {
  RadarConfig cfg = load_radar_config(test::preset("awr1843-usrr"));
  AdcCube adc = test::empty_cube(cfg);
  test::add_noise(adc, cfg, 1.0, 7);
  RangeDopplerOptions o;
  o.range_window = parse_window("rect");
  o.doppler_window = parse_window("rect");
  o.compensate_tdm = true;  // a pure phase rotation: energy unchanged
  RangeDopplerCube rd = RangeDopplerProcessor(cfg, o).process(adc);
  double e_time = 0, e_freq = 0;
  for (std::size_t i = 0; i < adc.size(); ++i) e_time += std::norm(adc.data()[i]);
  for (std::size_t i = 0; i < rd.size(); ++i) e_freq += std::norm(rd.data()[i]);
  const double n = cfg.waveform.samples_per_chirp * static_cast<double>(cfg.waveform.chirp_loops_per_frame);
  EXPECT_NEAR(e_freq / (n * e_time), 1.0, kParsevalRelTol);
}

TEST(RangeDoppler, OddChirpCountIsShiftedLikeEven) {
  RadarConfig cfg = load_radar_config(test::preset("awr1843-mrr"));
  cfg.waveform.chirp_loops_per_frame = 33;
  test::PointTarget t;
  t.range_m = 50.0;
  t.velocity_mps = 4.0 * cfg.velocity_resolution_mps();
  expect_target_in_bins(cfg, t);
}

TEST(RangeDoppler, StaticClutterRemovalNotchesZeroDoppler) {
  RadarConfig cfg = load_radar_config(test::preset("awr1843-mrr"));
  AdcCube adc = test::empty_cube(cfg);
  test::PointTarget still, mover;
  still.range_m = 30;
  mover.range_m = 60;
  mover.velocity_mps = 6 * cfg.velocity_resolution_mps();
  test::add_point_target(adc, cfg, still);
  test::add_point_target(adc, cfg, mover);
  RangeDopplerOptions o;
  o.remove_static_clutter = true;
  RangeDopplerCube rd = RangeDopplerProcessor(cfg, o).process(adc);
  Peak p = strongest_cell(rd);
  EXPECT_NEAR(static_cast<double>(p.range), mover.range_m / cfg.range_resolution_m(), kHalfBin);
  const int zero = cfg.waveform.chirp_loops_per_frame / 2;
  const std::size_t still_bin = static_cast<std::size_t>(std::lround(still.range_m / cfg.range_resolution_m()));
  // The static target is removed exactly (mean over chirps subtracted): residual is float rounding.
  EXPECT_LT(std::abs(rd(0, still_bin, zero)), 1e-3 * std::abs(rd(0, p.range, p.doppler)));
}

TEST(RangeDoppler, DcRemovalSuppressesOffset) {
  RadarConfig cfg = load_radar_config(test::preset("awr1843-mrr"));
  AdcCube adc = test::empty_cube(cfg);
  for (std::size_t i = 0; i < adc.size(); ++i) adc.data()[i] = cfloat(100.0f, -50.0f);
  RangeDopplerOptions o;
  o.remove_dc = true;
  RangeDopplerCube rd = RangeDopplerProcessor(cfg, o).process(adc);
  double peak = 0;
  for (std::size_t i = 0; i < rd.size(); ++i) peak = std::max(peak, static_cast<double>(std::abs(rd.data()[i])));
  EXPECT_LT(peak, 1e-2);  // 32k samples of 112 amplitude would peak at 3.7e6 without removal
}

TEST(RangeDoppler, WrongShapeIsAClearError) {
  RadarConfig cfg = load_radar_config(test::preset("awr1843-usrr"));
  AdcCube adc(cfg.num_virtual_channels(), cfg.waveform.chirp_loops_per_frame, 256);
  try {
    RangeDopplerProcessor(cfg).process(adc);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("(12, 32, 256)"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("(12, 32, 512)"), std::string::npos) << e.what();
  }
}

TEST(RangeDoppler, ThreadCountDoesNotChangeResults) {
  RadarConfig cfg = load_radar_config(test::preset("paper-16ch"));
  AdcCube adc = test::empty_cube(cfg);
  test::add_noise(adc, cfg, 1.0, 3);
  RangeDopplerOptions one, two;
  one.threads = 1;
  two.threads = 2;
  RangeDopplerCube a = RangeDopplerProcessor(cfg, one).process(adc), b = RangeDopplerProcessor(cfg, two).process(adc);
  EXPECT_TRUE(std::equal(a.data(), a.data() + a.size(), b.data()));
}

TEST(RangeDoppler, ChannelCalibrationUndoesPerChannelErrorsBeforeTdmDisambiguation) {
  // A moving target on a 3-Tx TDM radar (the disambiguation has aliases to choose), recorded through
  // per-channel errors of up to 6 dB and 300 deg; calibrating with their inverses gives the ideal cube.
  const RadarConfig cfg = load_radar_config(test::preset("awr1843-usrr"));
  const std::size_t C = static_cast<std::size_t>(cfg.num_virtual_channels());
  test::PointTarget t;
  t.range_m = 6.0;
  t.velocity_mps = 1.3 * cfg.max_velocity_mps();  // beyond the unambiguous band: an alias
  t.azimuth_rad = 0.3;
  AdcCube ideal = test::empty_cube(cfg);
  test::add_point_target(ideal, cfg, t);
  test::add_noise(ideal, cfg, 1e-6, 5);
  AdcCube faulty = ideal;
  RangeDopplerOptions cal;
  for (std::size_t c = 0; c < C; ++c) {
    const cfloat e = std::polar(static_cast<float>(std::pow(10.0, (0.5 * static_cast<double>(c % 5) - 1.0) * 3.0 / 20.0)),
                                static_cast<float>(0.45 * static_cast<double>(c * c % 12)));
    cfloat* x = faulty.plane(c);
    for (std::size_t i = 0; i < faulty.dim(1) * faulty.dim(2); ++i) x[i] *= e;
    cal.channel_calibration.push_back(cfloat(1, 0) / e);
  }
  const RangeDopplerCube want = RangeDopplerProcessor(cfg).process(ideal);
  const RangeDopplerCube got = RangeDopplerProcessor(cfg, cal).process(faulty);
  double peak = 0, diff = 0;
  for (std::size_t i = 0; i < want.size(); ++i) {
    peak = std::max(peak, static_cast<double>(std::abs(want.data()[i])));
    diff = std::max(diff, static_cast<double>(std::abs(got.data()[i] - want.data()[i])));
  }
  // float32: one complex multiply per sample and one per cell, a few ulps of the peak.
  constexpr double kRelTol = 1e-5;
  EXPECT_LT(diff, kRelTol * peak);
  cal.channel_calibration.pop_back();
  EXPECT_THROW(RangeDopplerProcessor(cfg, cal), Error);
  cal.channel_calibration.push_back(cfloat(0, 0));
  EXPECT_THROW(RangeDopplerProcessor(cfg, cal), Error);
}

TEST(Tdm, AssemblyReordersChirpsIntoVirtualChannels) {
  RadarConfig cfg = load_radar_config(test::preset("awr1843-usrr"));
  const std::size_t ntx = 3, nrx = 4, loops = 32, S = 512;
  Array3<cfloat> raw(loops * ntx, nrx, S);
  for (std::size_t c = 0; c < loops * ntx; ++c)
    for (std::size_t r = 0; r < nrx; ++r)
      for (std::size_t s = 0; s < S; ++s) raw(c, r, s) = cfloat(static_cast<float>(c), static_cast<float>(r * 1000 + s));
  AdcCube v = assemble_tdm(raw, cfg);
  ASSERT_EQ(v.dim(0), 12u);
  for (std::size_t slot = 0; slot < ntx; ++slot)
    for (std::size_t r = 0; r < nrx; ++r)
      for (std::size_t l : {std::size_t{0}, std::size_t{17}, std::size_t{31}}) {
        EXPECT_EQ(v(slot * nrx + r, l, 5).real(), static_cast<float>(l * ntx + slot));
        EXPECT_EQ(v(slot * nrx + r, l, 5).imag(), static_cast<float>(r * 1000 + 5));
      }
  EXPECT_THROW(assemble_tdm(Array3<cfloat>(95, 4, 512), cfg), Error);
}

TEST(Tdm, CompensationAlignsTransmitterPhases) {
  // A fast target at broadside, Doppler on an exact bin: after compensation the channels of every Tx share the
  // phase of the first Tx (same Rx); without it they differ by 2 pi f_D slot T_chirp.
  constexpr double kPhaseTolRad = 0.02;  // float rounding plus the residual intra-chirp range migration
  RadarConfig cfg = load_radar_config(test::preset("awr1843-usrr"));
  // Elevated Tx2 has the same x as Rx but sits higher: at zero elevation its phase still matches.
  test::PointTarget t;
  t.range_m = 10;
  t.velocity_mps = 12 * cfg.velocity_resolution_mps();
  AdcCube adc = test::empty_cube(cfg);
  test::add_point_target(adc, cfg, t);
  // Broadside: geometry adds no phase across channels, so only TDM delays remain.
  RangeDopplerOptions off;
  off.compensate_tdm = false;
  RangeDopplerCube raw = RangeDopplerProcessor(cfg, off).process(adc);
  RangeDopplerCube fixed = RangeDopplerProcessor(cfg).process(adc);
  Peak p = strongest_cell(fixed);
  const double pi = 3.14159265358979323846;
  const double fd = 2 * t.velocity_mps / cfg.wavelength_m();
  for (int slot = 1; slot < 3; ++slot) {
    const double raw_step = std::arg(raw(slot * 4, p.range, p.doppler) * std::conj(raw(0, p.range, p.doppler)));
    const double expected = std::remainder(2 * pi * fd * slot * cfg.chirp_period_s(), 2 * pi);
    EXPECT_NEAR(std::remainder(raw_step - expected, 2 * pi), 0.0, kPhaseTolRad) << slot;
    const double fixed_step = std::arg(fixed(slot * 4, p.range, p.doppler) * std::conj(fixed(0, p.range, p.doppler)));
    EXPECT_NEAR(fixed_step, 0.0, kPhaseTolRad) << slot;
  }
}

}  // namespace
}  // namespace r2s2
